"""The training-cases study: a share of one file's training split, or that split pooled with
other draws, every model scored on the first file's untouched test split."""

import json
import sys

import numpy as np
import pytest

from antpoint.ml.data import load_dataset
from bench_modules import BENCHES, bench_module
from ml_fixtures import write_dataset

BENCH = BENCHES / "study_training_cases.py"


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_training_cases")


def test_a_share_of_the_training_split_leaves_the_test_split_alone(study, tmp_path):
    data = load_dataset(write_dataset(tmp_path / "a.h5"))
    half = study.share_of_training(data, 0.5)
    for name, sub in half.subsets.items():
        whole = data.subsets[name]
        assert sub.train.size == round(0.5 * whole.train.size)
        assert np.isin(sub.train, whole.train).all() and np.unique(sub.train).size == sub.train.size
        np.testing.assert_array_equal(sub.test, whole.test)


def test_the_study_scores_every_run_on_the_first_files_test_split(study, tmp_path, monkeypatch):
    pytest.importorskip("torch")
    a = write_dataset(tmp_path / "a.h5", seed=0)
    b = write_dataset(tmp_path / "b.h5", n_cases={"S1": 60, "S2": 60}, seed=1)
    out = tmp_path / "rows.json"
    argv = [str(BENCH), str(a), "--extra", str(b), "--fractions", "0.5,1", "--epochs", "2",
            "--threads", "1", "--json", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    study.main()
    rows = json.loads(out.read_text())["rows"]
    data = load_dataset(a)
    whole = sum(s.train.size for s in data.subsets.values())
    more = sum(s.train.size for s in load_dataset(b).subsets.values())
    half = sum(round(s.train.size / 2) for s in data.subsets.values())
    assert [r["cases"] for r in rows] == [half, whole, whole + more]
    for row in rows:  # every model on a.h5's test split, none on b.h5's
        assert {n: m["n_test"] for n, m in row["subsets"].items()} == {
            n: s.test.size for n, s in data.subsets.items()
        }
