"""The experts trained in worker processes beside the main network (train --workers,
antpoint.ml.parallel): the same weights as trained in turn, their progress relayed under their
own names, failures reported, and no worker left behind."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("torch")

import antpoint.ml.train as train_module  # noqa: E402
import worker_tasks  # noqa: E402
from antpoint.cli.app import main  # noqa: E402
from antpoint.errors import AntpointError, ConfigError  # noqa: E402
from antpoint.ml.parallel import Lanes, Task, WorkerFailed, balanced  # noqa: E402
from antpoint.ml.train import (  # noqa: E402
    RACE_NETWORK,
    TrainConfig,
    auto_workers,
    expert_name,
    short_name,
    train,
    with_worker_threads,
)
from bench_modules import bench_module  # noqa: E402

EPOCHS = 4
GROUPS = {"inner": ["S1"], "outer": ["S2"], "wear": ["S3"]}


@pytest.fixture(scope="module")
def bench():
    """benches/bench_train_workers.py, whose comparison of two models the tests share."""
    yield from bench_module("bench_train_workers")


@pytest.fixture(scope="module")
def trained_both_ways(kind_dataset):
    """{workers: (model, epoch reports, batch reports, stage lines)} for 1, 2 and 4 workers."""
    from antpoint.ml.data import load_dataset

    data = load_dataset(kind_dataset)
    runs = {}
    for workers in (1, 2, 4):
        epochs, batches, stages = [], [], []
        config = TrainConfig(
            epochs=EPOCHS, patience=EPOCHS, seed=0, threads=1, experts=True, workers=workers
        )
        model = train(data, config, epochs.append, batches.append, stages.append)
        runs[workers] = (model, epochs, batches, stages)
    return runs


@pytest.fixture(scope="module")
def race_both_ways(tmp_path_factory):
    """{(experts, workers): (model, stage lines)}: a race network, alone and with the experts,
    trained in turn and beside the main network (the kind dataset made four times larger, so
    that the race network has windows enough to be attached)."""
    from antpoint.ml.data import load_dataset
    from ml_fixtures import write_kind_dataset

    where = tmp_path_factory.mktemp("race-workers")
    data = load_dataset(write_kind_dataset(where / "kinds600.h5", n=600))
    runs = {}
    for experts, workers in ((False, 1), (False, 2), (True, 1), (True, 3)):
        stages: list[str] = []
        config = TrainConfig(epochs=2, patience=2, seed=0, threads=1, race=True, race_epochs=10,
                             experts=experts, workers=workers)  # fmt: skip
        runs[experts, workers] = (train(data, config, on_stage=stages.append), stages)
    return runs


@pytest.mark.parametrize("experts", [False, True], ids=["alone", "with-the-experts"])
def test_a_race_network_trained_beside_the_main_network_is_the_one_trained_in_turn(
    race_both_ways, experts, bench
):
    in_turn, _ = race_both_ways[experts, 1]
    beside, stages = race_both_ways[experts, 3 if experts else 2]
    assert in_turn.meta["training"]["race"]["attached"]
    assert bench.same_model(in_turn, beside)
    assert RACE_NETWORK in stages[0] and "beside the main network" in stages[0]
    done = [line for line in stages if line.startswith(f"{RACE_NETWORK}: done")]
    assert len(done) == 1 and "10 epochs" in done[0] and "validation accuracy" in done[0]


@pytest.mark.parametrize("workers", [2, 4])
def test_experts_trained_beside_the_main_network_are_those_trained_in_turn(
    trained_both_ways, workers, bench
):
    # Every weight, array (in the same order), extension and loss; the wall-clock times aside.
    in_turn, beside = trained_both_ways[1][0], trained_both_ways[workers][0]
    assert set(beside.extensions["experts"]["kinds"]) == set(GROUPS)
    assert bench.same_model(in_turn, beside)


def test_each_network_reports_its_progress_under_its_own_name_and_lane(trained_both_ways):
    model, epochs, batches, stages = trained_both_ways[2]
    main_epochs = [r for r in epochs if r.network == ""]
    assert [r.epoch for r in main_epochs] == list(range(1, EPOCHS + 1))
    assert {r.lane for r in main_epochs} == {0}
    for kind in GROUPS:
        name = expert_name(kind)
        mine = [r for r in epochs if r.network == name]
        assert [r.epoch for r in mine] == list(range(1, EPOCHS + 1))
        assert {r.lane for r in mine} == {1}  # two workers: the main process and one lane
        # Throttled, but each epoch's last batch always arrives: the bar ends full; then
        # the network's last report once more, marked done, and nothing after it.
        mine_batches = [r for r in batches if r.network == name]
        ends = {r.epoch for r in mine_batches if r.batch == r.batches and not r.done}
        assert ends == set(range(1, EPOCHS + 1))
        assert [r.done for r in mine_batches].index(True) == len(mine_batches) - 1
        done = [line for line in stages if line.startswith(f"{name} ") and "done" in line]
        assert len(done) == 1 and f"{EPOCHS} epochs" in done[0]
    assert "beside the main network" in stages[0]
    # In turn, the expert's reports carry its name too, from this process.
    in_turn = trained_both_ways[1][1]
    assert {(r.network, r.lane) for r in in_turn} == {("", 0)} | {
        (expert_name(k), 0) for k in GROUPS
    }


def test_a_progress_bar_names_its_network_short_enough_for_80_columns():
    # "expert for outer: epoch 146/150" left the step count cut off at 80 columns.
    assert [short_name(expert_name(k)) for k in ("inner", "outer", "wear")] == [
        "inner",
        "outer",
        "wear",
    ]
    assert short_name(RACE_NETWORK) == "race"
    assert short_name("") == ""


def test_a_worker_killed_mid_training_stops_the_main_network_within_a_few_steps(kind_dataset):
    """The main network does not train on towards a model it cannot finish: a worker killed
    from outside (as the kernel kills for memory) ends the training in one line."""
    import multiprocessing

    from antpoint.ml.data import load_dataset

    data = load_dataset(kind_dataset)
    config = TrainConfig(epochs=500, patience=500, seed=0, threads=1, experts=True, workers=2)
    main_epochs = []

    def on_epoch(report):
        if report.network == "":
            main_epochs.append(report.epoch)
            if report.epoch == 1:
                for worker in multiprocessing.active_children():
                    worker.kill()

    with pytest.raises(WorkerFailed, match="ended with status -9 before it finished .*memory"):
        train(data, config, on_epoch=on_epoch)
    assert 1 <= len(main_epochs) < 100  # of 500: stopped within a second or so, not at the end
    assert multiprocessing.active_children() == []


def test_the_experts_are_shared_out_by_their_cases():
    sizes = {"inner": 11_200, "outer": 11_200, "wear": 22_400}
    assert balanced(sizes, 1) == [["wear", "inner", "outer"]]
    assert balanced(sizes, 2) == [["wear"], ["inner", "outer"]]
    assert balanced(sizes, 3) == [["wear"], ["inner"], ["outer"]]
    assert balanced(sizes, 8) == [["wear"], ["inner"], ["outer"]]  # no empty lanes


def test_by_default_each_network_gets_a_process_while_the_cores_last(monkeypatch):
    # The cores this process may use (antpoint.limits.usable_cores), not the host's.
    monkeypatch.setattr(train_module, "usable_cores", lambda: 2)
    assert auto_workers(None, 3) == 2  # two cores: the main network and one worker
    assert auto_workers(2, 3) == 1  # two threads each fill the two cores
    assert auto_workers(None, 0) == 1  # no experts: nothing to train beside
    monkeypatch.setattr(train_module, "usable_cores", lambda: 16)
    assert auto_workers(None, 3) == 4
    assert auto_workers(8, 3) == 2


def test_the_workers_share_out_the_cores_unless_threads_are_given(monkeypatch):
    monkeypatch.setattr(train_module, "usable_cores", lambda: 16)
    config = TrainConfig(experts=True, workers=4)
    assert with_worker_threads(config, GROUPS).threads == 4
    assert with_worker_threads(TrainConfig(experts=True, workers=4, threads=2), GROUPS).threads == 2
    assert with_worker_threads(TrainConfig(experts=True), GROUPS).threads is None  # in turn


def test_workers_without_experts_or_race_are_refused_in_one_line(kind_dataset, tmp_path, capsys):
    with pytest.raises(ConfigError, match="only the experts and the race network train beside"):
        TrainConfig(workers=2).check()
    TrainConfig(workers=2, race=True).check()  # the race network alone can train beside
    code = main(["train", "--dataset", str(kind_dataset), "--out", str(tmp_path / "m.pt"),
                 "--workers", "2"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "--workers 2" in err
    assert list(tmp_path.iterdir()) == []


def test_lanes_hand_back_every_result_by_name_and_relay_the_reports():
    epochs, stages = [], []
    squares = worker_tasks.squares
    tasks = [[Task("three", squares, (3,)), Task("two", squares, (2,))],
             [Task("four", squares, (4,))]]  # fmt: skip
    lanes = Lanes(
        tasks,
        on_epoch=epochs.append,
        on_stage=stages.append,
        describe=lambda name, result: f"{name}: {len(result)}",
    )
    with lanes:
        results = lanes.results()
    assert results == {"three": [0, 1, 4, 9], "two": [0, 1, 4], "four": [0, 1, 4, 9, 16]}
    assert sorted((r.network, r.lane, r.epoch) for r in epochs) == sorted(
        [("three", 1, e) for e in (1, 2, 3)]
        + [("two", 1, e) for e in (1, 2)]
        + [("four", 2, e) for e in (1, 2, 3, 4)]
    )
    assert sorted(stages) == ["four: 5", "three: 4", "two: 3"]


def test_a_worker_that_raises_hands_back_its_traceback():
    # A bug in what the worker runs: the whole traceback, as it would be without workers.
    with Lanes([[Task("the planted one", worker_tasks.fails, ())]]) as lanes:
        with pytest.raises(RuntimeError, match="(?s)the planted one failed.*ValueError: planted"):
            lanes.results()


def test_a_worker_that_dies_without_a_word_is_noticed_in_one_line():
    # Killed from outside (for memory, say): the machine's doing, an AntpointError, one line.
    ended = "^the worker process training doomed ended with status 3"
    with Lanes([[Task("doomed", worker_tasks.dies, ())]]) as lanes:
        with pytest.raises(WorkerFailed, match=ended) as caught:
            lanes.results()
    assert isinstance(caught.value, AntpointError) and "\n" not in str(caught.value)


def test_a_task_of_many_megabytes_reaches_its_worker_whole():
    blob = bytes(range(256)) * 40_000  # 10 MB, far more than a pipe holds at once
    with Lanes([[Task("big", worker_tasks.length, (blob,))]]) as lanes:
        assert lanes.results() == {"big": len(blob)}


def test_a_worker_that_cannot_start_is_one_line_not_a_hang(tmp_path):
    """A script without the ``__main__`` guard: each spawned worker runs the script again and
    fails before it reads its task. The parent must not wait for it to read (a task of many
    megabytes fills the pipe); it reports the worker's exit instead."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(Path(worker_tasks.__file__).parent)!r})\n"
        "import worker_tasks\n"
        "from antpoint.ml.parallel import Lanes, Task\n"
        "with Lanes([[Task('big', worker_tasks.length, (b'x' * 10_000_000,))]]) as lanes:\n"
        "    lanes.results()\n"
    )
    try:
        run = subprocess.run(
            [sys.executable, str(script)], capture_output=True, text=True, timeout=60
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the parent hung on a worker that never started")
    assert run.returncode == 1
    assert "WorkerFailed: the worker process training big ended with status 1" in run.stderr


def test_a_task_that_cannot_be_sent_is_the_error_not_a_dead_worker(capfd):
    # A bug (an argument that cannot be pickled) says what failed; the worker, left without
    # tasks, ends without a traceback of its own.
    lanes = Lanes([[Task("unsendable", worker_tasks.squares, (lambda: 3,))]])
    with pytest.raises(RuntimeError, match="sending unsendable to its worker process failed"):
        with lanes:
            lanes.results()
    assert "Traceback" not in capfd.readouterr().err


def test_leaving_the_block_ends_the_workers_at_once():
    started: list = []
    lanes = Lanes([[Task("sleeper", worker_tasks.sleeps, (600.0,))]], on_epoch=started.append)
    with pytest.raises(RuntimeError, match="the caller's own failure"):
        with lanes:
            pids = lanes.pids
            deadline = time.monotonic() + 60
            while not started and time.monotonic() < deadline:
                time.sleep(0.05)
            assert started, "the worker never started"
            left = time.monotonic()
            raise RuntimeError("the caller's own failure")
    assert time.monotonic() - left < 3.0
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
