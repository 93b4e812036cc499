"""The shared guards of issue 16: numeric ranges and threads (antpoint.limits), output paths
(cli.options.check_outputs), strict JSON (antpoint.jsonsafe), size estimates before the core
runs, and the lock that keeps two builds of one dataset file apart."""

from __future__ import annotations

import ast
import fcntl
import json
import os
from pathlib import Path

import pytest

from antpoint.cli.options import IMAGE, check_outputs, echo_json
from antpoint.dataset.build import build_dataset, lock_path, partial_path
from antpoint.errors import ConfigError, DatasetError
from antpoint.jsonsafe import dumps
from antpoint.limits import (
    THREADS_PER_CORE,
    check_number,
    check_threads,
    format_bytes,
    usable_cores,
)
from antpoint.physics.config import load_config, with_updates
from antpoint.physics.simulate import check_size, native_case, simulate
from dataset_fixtures import tiny_spec

# ------------------------------------------------------------------------- numbers, threads


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1e30, 1e30, 201.0, -61.0])
def test_a_noise_level_outside_its_range_is_refused(value):
    with pytest.raises(ConfigError, match="--noise-snr-db"):
        check_number("noise-snr-db", value)


@pytest.mark.parametrize("value", [-1, 2**63, 2**64, 1.5, True])
def test_a_seed_is_a_non_negative_64_bit_integer(value):
    with pytest.raises(ConfigError, match="expected a seed"):
        check_number("seed", value)


@pytest.mark.parametrize(
    ("name", "value"),
    [("threshold-db", float("nan")), ("threshold-db", -1000.0), ("contact-angle-deg", 90.0),
     ("resolution", float("inf")), ("rpm", 0.0), ("tolerance", 0.0)],
)  # fmt: skip
def test_the_envelope_options_have_their_ranges_here_too(name, value):
    with pytest.raises(ConfigError, match=f"--{name}"):
        check_number(name, value)


def test_values_in_range_pass_unchanged():
    assert check_number("seed", 2**63 - 1) == 2**63 - 1
    assert check_number("noise-snr-db", -60.0) == -60.0
    assert check_number("hours", None) is None  # an option not given


def test_threads_are_bounded_by_the_cores():
    most = THREADS_PER_CORE * (os.cpu_count() or 1)
    assert check_threads(most) == most
    assert check_threads(None) is None
    for bad in (0, -1, most + 1, 10**6):
        with pytest.raises(ConfigError, match="--threads"):
            check_threads(bad)


def _cgroups(tmp_path, own: str, files: dict[str, str]) -> tuple[Path, Path]:
    """A fake cgroup tree under tmp_path (each file's path relative to its root) and a
    /proc/self/cgroup that names ``own``."""
    root = tmp_path / "cgroup"
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    self_cgroup = tmp_path / "self_cgroup"
    self_cgroup.write_text(own)
    return root, self_cgroup


@pytest.fixture
def sixty_four_cpus(monkeypatch):
    """A process allowed to run on 64 CPUs, as in a container on a large host."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(64)), raising=False)


@pytest.mark.parametrize(
    "own, files, cores",
    [
        # cgroup v2: the quota of the process's own group, rounded up
        ("0::/job\n", {"job/cpu.max": "150000 100000\n"}, 2),
        # v2: the tightest quota over the group and the groups above it
        ("0::/a/b\n", {"a/cpu.max": "100000 100000", "a/b/cpu.max": "400000 100000"}, 1),
        ("0::/a/b\n", {"a/cpu.max": "max 100000", "a/b/cpu.max": "max 100000"}, 64),
        # v1: cfs_quota_us over cfs_period_us of the cpu controller; -1 is none
        (
            "4:memory:/x\n2:cpu,cpuacct:/\n",
            {"cpu,cpuacct/cpu.cfs_quota_us": "250000", "cpu,cpuacct/cpu.cfs_period_us": "100000"},
            3,
        ),
        ("1:cpu:/\n", {"cpu/cpu.cfs_quota_us": "-1", "cpu/cpu.cfs_period_us": "100000"}, 64),
        # nothing to read: the affinity alone
        ("0::/job\n", {}, 64),
        ("garbage", {"cpu.max": "nonsense"}, 64),
    ],
    ids=["v2", "v2-nested", "v2-none", "v1", "v1-none", "no-files", "unreadable"],
)
def test_the_cores_a_process_may_use_count_its_cgroup_quota(
    sixty_four_cpus, tmp_path, own, files, cores
):
    root, self_cgroup = _cgroups(tmp_path, own, files)
    assert usable_cores(root, self_cgroup) == cores


def test_the_cores_a_process_may_use_are_at_most_those_it_may_run_on(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    root, self_cgroup = _cgroups(tmp_path, "0::/\n", {"cpu.max": "800000 100000"})
    assert usable_cores(root, self_cgroup) == 2
    assert usable_cores(root, tmp_path / "no such file") == 2


def test_sizes_are_written_in_decimal_units():
    assert format_bytes(9.6e14) == "960 TB"
    assert format_bytes(2.4e10) == "24 GB"
    assert format_bytes(3.2e6) == "3.2 MB"


# ------------------------------------------------------------------------- sizes


def test_a_simulation_that_does_not_fit_is_refused_before_the_core_runs():
    cfg = with_updates(load_config("antenna"), simulation={"duration": 1e9})
    with pytest.raises(ConfigError, match=r"would need [0-9.]+ PB of memory; this machine has"):
        simulate(cfg)


def test_a_simulation_of_too_many_steps_is_refused():
    cfg = with_updates(load_config("antenna"), simulation={"settle": 1e6})
    with pytest.raises(ConfigError, match="RK4 steps"):
        check_size([native_case(cfg)])


# ------------------------------------------------------------------------- outputs


def test_two_outputs_that_are_one_file_are_refused(tmp_path):
    plot = tmp_path / "a.png"
    with pytest.raises(ConfigError, match="--b .*is also --a"):
        check_outputs([("--a", plot, IMAGE), ("--b", plot, IMAGE)])


def test_an_output_that_is_an_input_by_another_name_is_refused(tmp_path):
    real = tmp_path / "data.h5"
    real.write_text("x")
    link = tmp_path / "link.h5"
    link.symlink_to(real)
    with pytest.raises(ConfigError, match="is the input --dataset"):
        check_outputs([("--out", link, (".h5",))], [("--dataset", real)], force=True)


def test_an_existing_output_that_is_no_regular_file_is_refused_even_with_force(tmp_path):
    fifo = tmp_path / "pipe.png"  # renaming onto it would replace a device or a pipe
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match="not a regular file"):
        check_outputs([("--plot", fifo, IMAGE)], force=True)


# ------------------------------------------------------------------------- JSON


def test_json_output_has_no_nan_and_says_why(capsys):
    echo_json({"r2": float("nan"), "rows": [{"x": float("-inf")}], "n": 3})
    captured = capsys.readouterr()
    data = json.loads(captured.out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert data["r2"] is None and data["rows"][0]["x"] is None and data["n"] == 3
    assert data["null_reasons"] == {"r2": "NaN (not a number)", "rows[0].x": "-Infinity"}
    assert "r2: NaN" in captured.err and captured.err.startswith("warning:")


def test_a_json_list_keeps_its_shape():
    text, nulls = dumps([1.0, float("nan")])
    assert json.loads(text) == [1.0, None] and nulls == ["[1]: NaN (not a number)"]


def test_no_command_prints_json_but_through_the_strict_helper():
    """json.dumps allows NaN by default: the commands print with cli.options.echo_json."""
    cli = Path(__file__).resolve().parents[1] / "python" / "antpoint" / "cli"
    offenders = []
    for path in sorted(cli.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr == "dumps":
                offenders.append(f"{path.name}:{node.lineno}")
    assert offenders == []


# ------------------------------------------------------------------------- the build lock


def test_a_second_build_of_the_same_file_fails_at_once(tmp_path):
    out = tmp_path / "d.h5"
    seen: list[str] = []

    def second_build(p):
        if p.computed and not seen:  # the first build is running: its lock is held
            with pytest.raises(DatasetError, match="another build of this file is running") as e:
                build_dataset(tiny_spec(), out, chunk=4, force=True)
            seen.append(str(e.value))
            assert partial_path(out).exists()  # the second build did not delete it

    report = build_dataset(tiny_spec(), out, chunk=4, progress=second_build)
    assert seen and str(os.getpid()) in seen[0]
    assert report.computed == tiny_spec().total_cases and out.exists()
    assert not lock_path(out).exists()  # removed at the end


def test_a_lock_held_by_another_process_is_refused_and_a_stale_file_is_not(tmp_path):
    out = tmp_path / "d.h5"
    lock = lock_path(out)
    lock.write_text("12345\n")  # left by a killed build: no process holds it
    with open(lock, "r+") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as another build would
        with pytest.raises(DatasetError, match="process 12345"):
            build_dataset(tiny_spec(), out)
        assert not out.exists() and not partial_path(out).exists()
    # Unlocked, the stale file is taken over.
    build_dataset(tiny_spec(), out, chunk=32)
    assert out.exists() and not lock.exists()
