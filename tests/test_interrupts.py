"""Ctrl-C and SIGTERM stop a command at once, with one line on stderr, exit status 130 (143
after SIGTERM), and no file: neither the output nor a hidden temporary (issue 16)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from antpoint.cli.app import main

FAST = ["simulate", "--duration", "0.01", "--settle", "0.005"]


def _signal_this_process(signum: int, swallow: bool) -> None:
    """Send ``signum`` to this process and let its handler run; with ``swallow``, catch the
    KeyboardInterrupt there and carry on, as a library might."""
    try:
        os.kill(os.getpid(), signum)
        time.sleep(0.05)  # the handler runs here
    except KeyboardInterrupt:
        if not swallow:
            raise


def _signal_during_the_write(monkeypatch, signum: int, swallow: bool = False) -> None:
    """Send ``signum`` to this process while the simulation file is being written; with
    ``swallow``, the write catches the exception and carries on (as a library might)."""
    real = h5py.Group.create_dataset

    def create_dataset(self, name, *args, **kwargs):
        if name == "displacement":
            _signal_this_process(signum, swallow)
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", create_dataset)


@pytest.mark.parametrize(
    ("signum", "status", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
@pytest.mark.parametrize("swallow", [False, True], ids=["raised", "swallowed"])
def test_a_signal_during_the_write_leaves_no_file(
    capsys, tmp_path, monkeypatch, signum, status, word, swallow
):
    _signal_during_the_write(monkeypatch, signum, swallow)
    code = main([*FAST, "--out", str(tmp_path / "run.h5")])
    err = capsys.readouterr().err
    assert code == status
    assert err.strip() == word
    assert list(tmp_path.iterdir()) == []  # no run.h5, no .run.h5.*.tmp


def test_the_handlers_are_put_back_after_a_command(capsys):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["pointing", "--axis-error-arcsec", "1", "--json"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def _start(args: list[str], cwd: Path, group: bool = False) -> subprocess.Popen:
    """``antpoint ARGS`` started, its stderr piped; with ``group``, in a process group of its
    own, as a terminal's foreground job is (Ctrl-C there reaches the whole group)."""
    return subprocess.Popen(
        [sys.executable, "-m", "antpoint", *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
        start_new_session=group,
    )


def _run_and_signal(args: list[str], cwd: Path, signum: int, after_s: float, limit_s: float):
    """Start ``antpoint ARGS``, send ``signum`` after ``after_s``; return (status, stderr,
    seconds from the signal to the end). A process still running ``limit_s`` later is killed
    and the test fails."""
    proc = _start(args, cwd)
    time.sleep(after_s)
    assert proc.poll() is None, "the command ended before the signal: make it longer"
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"still running {limit_s} s after the signal")
    return proc.returncode, err, time.monotonic() - sent


@pytest.mark.parametrize(
    ("signum", "status", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
def test_a_long_python_computation_stops_at_once(tmp_path, signum, status, word):
    """wear re-solving the loads 400 times per operating time computes in Python for minutes
    before it draws its plot."""
    args = ["wear", "--preset", "rig", "--increments", "400", "--plot", "wear.png"]
    code, err, seconds = _run_and_signal(args, tmp_path, signum, after_s=3.0, limit_s=10.0)
    assert code == status, err
    assert err.strip() == word
    assert seconds < 2.0
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_stops_a_long_simulation_within_a_second(tmp_path):
    """About 3e8 RK4 steps (minutes): the core must notice the interrupt while it runs."""
    args = ["simulate", "--preset", "rig", "--duration", "1", "--settle", "300", "--step", "1e-6",
            "--out", "run.h5"]  # fmt: skip
    code, err, seconds = _run_and_signal(args, tmp_path, signal.SIGINT, after_s=2.0, limit_s=5.0)
    assert code == 130
    assert err.strip() == "interrupted"
    assert seconds < 1.0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "when",
    [
        # The workers have just started; the parent's first steps lazily import numpy.random,
        # whose extension swallowed the KeyboardInterrupt in about one try in four until the
        # training loop checked for a swallowed interrupt.
        "beside the main network",
        " epoch ",  # an expert has trained an epoch in its worker
    ],
    ids=["while-the-workers-start", "while-they-train"],
)
def test_ctrl_c_stops_a_training_and_its_workers_with_no_traceback(tmp_path, kind_dataset, when):
    """Ctrl-C at a terminal reaches the whole process group: the workers that train the
    experts (train --workers) must leave the parent to answer it, and end with it."""
    args = ["train", "--dataset", str(kind_dataset), "--out", "m.pt", "--experts", "--workers",
            "2", "--threads", "1", "--epochs", "100000", "--patience", "100000"]  # fmt: skip
    proc = _start(args, tmp_path, group=True)
    assert proc.stderr is not None
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("expert for") and when in line:
            break
    assert proc.poll() is None, "".join(lines)
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, rest = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("still running 10 s after Ctrl-C")
    err = "".join(lines) + rest
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert time.monotonic() - sent < 5.0
    assert list(tmp_path.iterdir()) == []
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:  # the workers end with the parent
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a worker outlived the interrupted training")


def _swallow_ctrl_c_in_a_step(monkeypatch, armed) -> list[int]:
    """From the moment ``armed()`` is true, count the training steps (backward passes), and
    in the first one send this process SIGINT and swallow the KeyboardInterrupt there, as a C
    extension may (numpy's lazy import of numpy.random did, in a training's first steps)."""
    import torch

    steps: list[int] = []
    real = torch.Tensor.backward

    def backward(self, *args, **kwargs):
        if armed():
            steps.append(len(steps) + 1)
            if len(steps) == 1:
                _signal_this_process(signal.SIGINT, swallow=True)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(torch.Tensor, "backward", backward)
    return steps


@pytest.mark.parametrize("network", ["main", "race"])
def test_a_swallowed_ctrl_c_stops_a_training_in_the_step_it_arrived_in(
    capsys, tmp_path, monkeypatch, kind_dataset, network
):
    """A KeyboardInterrupt that a library swallowed must not let a training run on to its
    last epoch (before, it did, and only the atomic writer's check said "interrupted")."""
    from antpoint.ml import train as training

    racing: list[bool] = []
    if network == "race":  # its own loop, after the main network's
        real_fit_race = training.fit_race

        def fit_race(*args, **kwargs):
            racing.append(True)
            return real_fit_race(*args, **kwargs)

        monkeypatch.setattr(training, "fit_race", fit_race)
    steps = _swallow_ctrl_c_in_a_step(monkeypatch, lambda: network == "main" or bool(racing))
    out = tmp_path / "m.pt"
    args = ["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "30",
            "--patience", "30", "--threads", "1"]  # fmt: skip
    if network == "race":  # in this process: a worker would not run the patched code
        args += ["--race", "--workers", "1"]
    assert main(args) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "interrupted"
    assert steps == [1]  # no step after the one the signal arrived in
    assert not out.exists()


def test_a_swallowed_ctrl_c_stops_the_wait_for_the_workers():
    """The parent waiting for its workers' results notices a Ctrl-C that was swallowed."""
    import worker_tasks
    from antpoint import interrupts
    from antpoint.ml.parallel import Lanes, Task

    with interrupts.handling_signals():
        with Lanes([[Task("sleeper", worker_tasks.sleeps, (20.0,))]]) as lanes:
            _signal_this_process(signal.SIGINT, swallow=True)
            waited = time.monotonic()
            with pytest.raises(KeyboardInterrupt):
                lanes.results()
        assert time.monotonic() - waited < 1.0
