"""The README's commands work as written.

Every ``antpoint`` line of the README's bash blocks either runs here, in order, in a fresh
directory, and exits 0 (a ``--json`` line printing strict JSON), or is listed in NOT_RUN with the
reason it is not run. A NOT_RUN entry that the README no longer has fails, so the list cannot go
stale; a new README line that is in neither fails too, until it runs or says why not.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cwru_data import cwru_dir

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"

#: The README's lines that this test does not run, and why.
NOT_RUN = {
    "antpoint dataset build --spec paper --out paper.h5": (
        "the full 32,000-case build: benches/bench_dataset.py measures it (docs/speed.md)"
    ),
    "antpoint dataset build --spec paper-robust --out robust.h5": (
        "the full 68,000-case robust build: benches/bench_generalisation.py runs it"
    ),
    "antpoint train --dataset robust.h5 --out robust.pt --log-rms --stop-on mse --experts": (
        "9-12 minutes on the full robust build above (docs/learning.md); "
        "tests/test_ml_experts.py trains with --experts on the command line"
    ),
    "antpoint dataset build --spec paper-robust --seed 7 --out robust_s7.h5": (
        "a second full robust draw: benches/bench_generalisation.py --draws 2 builds one"
    ),
    "antpoint train --dataset robust.h5 --dataset robust_s7.h5 --epochs 30 --out robust2.pt "
    "--threads 1 --log-rms --stop-on mse --experts": (
        "fifteen minutes on the two full robust draws above; tests/test_ml_pooled_datasets.py "
        "trains on repeated --dataset on the command line"
    ),
    "antpoint dataset build --spec paper-robust --seed 8 --out robust_s8.h5": (
        "a third full robust draw: benches/bench_generalisation.py --draws 3 builds one"
    ),
    "antpoint train --dataset robust.h5 --dataset robust_s7.h5 --dataset robust_s8.h5 --epochs 20 "
    "--features ap10-v2 --average-epochs 2 --out robust3.pt --threads 1 --log-rms --stop-on mse "
    "--experts --wear-expert-healthy --raw-experts outer --augment-snr 0,10": (
        "12 minutes on the three full robust draws above (docs/learning.md); "
        "tests/test_ml_cli.py trains with --features ap10-v2 and with --average-epochs on the "
        "command line, tests/test_ml_experts.py the wear expert with --wear-expert-healthy, "
        "tests/test_ml_raw_expert.py --raw-experts, tests/test_ml_noise_augment.py "
        "--augment-snr"
    ),
    "antpoint train --dataset robust.h5 --dataset robust_s7.h5 --dataset robust_s8.h5 --epochs 20 "
    "--features ap10-v2 --average-epochs 2 --out robust4.pt --threads 1 --log-rms --stop-on mse "
    "--experts --wear-expert-healthy --raw-experts wear,outer --workers 3": (
        "13-16 minutes on the three full robust draws above (docs/learning.md); "
        "tests/test_ml_raw_expert.py trains with --raw-experts on the command line"
    ),
    "antpoint predict --model robust.pt run.h5 --rpm 300 --kind outer --json": (
        "needs the robust model above; tests/test_ml_experts.py predicts --kind with experts on "
        "the command line"
    ),
    "antpoint dataset build --spec paper --out big.h5 --executor dask "
    "--scheduler tcp://HOST:8786": (
        "needs a Dask scheduler at a placeholder address; tests/test_dataset_dask.py builds on "
        "a local cluster"
    ),
    "cat record.csv | antpoint predict --model model.pt - --units g --rpm 300 --json": (
        "a pipe from the user's own CSV; tests/test_units_csv.py reads a record in g from stdin"
    ),
    "antpoint envelope OuterRaceFault_1.mat --channel bearing.gs --bearing mfpt --json": (
        "the MFPT data is not shipped; tests/test_readers_mat.py reads a struct file of that layout"
    ),
}


def readme_commands() -> list[tuple[int, str]]:
    """(block index, command) for every antpoint line of the README's bash blocks, with
    backslash continuations joined and comments dropped."""
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.S)
    out = []
    for b, block in enumerate(blocks):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip() if not line.lstrip().startswith("#") else ""
            if "antpoint " in line and not line.startswith("./scripts/"):
                out.append((b, " ".join(line.split())))
    return out


def test_every_readme_line_is_run_or_says_why_not():
    lines = {c for _, c in readme_commands()}
    stale = [c for c in NOT_RUN if c not in lines]
    assert not stale, f"NOT_RUN names lines the README no longer has: {stale}"
    assert len(lines) > len(NOT_RUN) + 10  # the tour itself is there


def test_the_first_lines_are_the_two_commands():
    first = re.search(r"```bash\n(.*?)```", README.read_text(), flags=re.S)
    assert first is not None
    commands = [line.split("#")[0].strip() for line in first.group(1).splitlines()]
    assert commands == ["./scripts/demo.sh", "./scripts/test.sh"]
    for c in commands:
        assert os.access(REPO / c, os.X_OK)


def _not_json(constant: str) -> None:
    pytest.fail(f"strict JSON holds no {constant}")


def _antpoint() -> list[str]:
    found = shutil.which("antpoint")
    return [found] if found else [sys.executable, "-m", "antpoint"]


@pytest.mark.slow
def test_readme_commands_run_in_order(tmp_path: Path):
    work = tmp_path / "work"
    work.mkdir()
    shutil.copytree(REPO / "docs" / "examples", work / "docs" / "examples")
    try:  # the README's ../shared/data/cwru path, seen from the working directory
        (tmp_path / "shared" / "data").mkdir(parents=True)
        (tmp_path / "shared" / "data" / "cwru").symlink_to(cwru_dir())
        have_cwru = True
    except pytest.skip.Exception:
        have_cwru = False
    ran = 0
    for _, command in readme_commands():
        if command in NOT_RUN:
            continue
        if "../shared/data/cwru" in command and not have_cwru:
            continue  # the CWRU records are not on this machine (cwru_data says where it looked)
        argv = shlex.split(command)
        assert argv[0] == "antpoint", command
        proc = subprocess.run(
            _antpoint() + argv[1:], cwd=work, capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, f"{command}\n{proc.stderr[-2000:]}"
        if "--json" in argv:
            json.loads(proc.stdout, parse_constant=_not_json)
        ran += 1
    assert ran >= 15
    for made in ("run.h5", "run.png", "small.h5", "model.pt", "eval.png", "report.html"):
        assert (work / made).stat().st_size > 0, made
