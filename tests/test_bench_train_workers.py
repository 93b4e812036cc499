"""The benchmark of train --workers: it times both ways in one run and says whether the two
models are the same; its comparison must see a model that differs."""

import json
import sys

import pytest

from bench_modules import BENCHES, bench_module

BENCH = BENCHES / "bench_train_workers.py"

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def bench():
    yield from bench_module("bench_train_workers")


def test_the_benchmark_times_both_ways_and_finds_them_the_same(
    bench, kind_dataset, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "workers.json"
    argv = [str(BENCH), str(kind_dataset), "--epochs", "2", "--workers", "2", "--json", str(out)]
    monkeypatch.setattr(sys, "argv", argv)
    bench.main()
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result["processes"] == {"in turn": 1, "beside": 2}
    assert result["same_model"] is True and "to the last bit: yes" in printed
    assert result["ratio"] == pytest.approx(
        result["seconds"]["in turn"] / result["seconds"]["beside"]
    )


def test_the_comparison_sees_another_seed(bench, kind_dataset):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    a, b = (train(data, TrainConfig(epochs=1, seed=s, threads=1, experts=True)) for s in (0, 1))
    assert bench.same_model(a, a) and not bench.same_model(a, b)
