"""Evaluation on the stored test split, the baseline on the same split, and dataset errors."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("sklearn")

from antpoint.errors import DatasetError  # noqa: E402
from antpoint.ml.data import load_dataset  # noqa: E402
from antpoint.ml.evaluate import r2, rmse  # noqa: E402
from ml_fixtures import write_dataset  # noqa: E402


def test_metrics_match_their_definitions():
    from sklearn.metrics import mean_squared_error, r2_score

    rng = np.random.default_rng(1)
    y, p = rng.normal(size=50), rng.normal(size=50)
    assert rmse(y, p) == pytest.approx(np.sqrt(mean_squared_error(y, p)))
    assert r2(y, p) == pytest.approx(r2_score(y, p))
    assert r2(y, y) == 1.0


def test_gru_learns_the_synthetic_label_and_is_scored_on_the_stored_split(
    synthetic_dataset, model_evaluation
):
    result = model_evaluation
    with h5py.File(synthetic_dataset, "r") as f:
        for name, r in result.subsets.items():
            test = f[f"{name}/split/test"][()]
            assert np.array_equal(r.test_idx, test)
            assert np.array_equal(r.y_true[:, 0], f[f"{name}/labels/total_arcsec"][()][test])
            # The baseline is fitted on the very training split the GRU learnt from.
            assert np.array_equal(r.baseline_train_idx, f[f"{name}/split/train"][()])
            m = r.metrics()
            # The label is a smooth function of level and impulsiveness: both models find it.
            assert m["r2"] > 0.9, m
            assert m["baseline"]["r2"] > 0.5, m
            assert m["rmse_arcsec"] == pytest.approx(rmse(r.y_true[:, 0], r.y_pred[:, 0]))


def test_failed_cases_never_reach_a_split(synthetic_dataset):
    data = load_dataset(synthetic_dataset, "all")
    with h5py.File(synthetic_dataset, "r") as f:
        for name, s in data.subsets.items():
            failed = np.flatnonzero(f[f"{name}/status"][()] != 0)
            assert failed.size == 2
            assert np.intersect1d(np.union1d(s.train, s.test), failed).size == 0


def _edit(path, fn):
    with h5py.File(path, "r+") as f:
        fn(f)
    return path


@pytest.mark.parametrize(
    "case,match",
    [
        ("not-a-dataset", "not an antpoint dataset"),
        ("future-version", "format version 7"),
        ("incomplete", "not complete"),
        ("unknown-subset", "no subset 'S9'"),
        ("unknown-channel", "no channel 'rotor_z'"),
        ("unknown-label", "no label 'twist_arcsec'"),
        ("failed-case-in-split", "status is not 0"),
    ],
)
def test_dataset_problems_are_clear_errors(tmp_path, case, match):
    p = write_dataset(tmp_path / "d.h5", {"S1": 30}, n_failed=1)
    kwargs = {}
    if case == "not-a-dataset":
        _edit(p, lambda f: f.attrs.__setitem__("format", "something-else"))
    elif case == "future-version":
        _edit(p, lambda f: f.attrs.__setitem__("format_version", 7))
    elif case == "incomplete":
        _edit(p, lambda f: f["S1"].attrs.__setitem__("complete", False))
    elif case == "unknown-subset":
        kwargs["subsets"] = "S9"
    elif case == "unknown-channel":
        kwargs["channels"] = ["rotor_z"]
    elif case == "unknown-label":
        kwargs["targets"] = ["twist_arcsec"]
    elif case == "failed-case-in-split":

        def put_failed_in_train(f):
            failed = int(np.flatnonzero(f["S1/status"][()] != 0)[0])
            train = np.sort(np.append(f["S1/split/train"][()], failed))
            del f["S1/split/train"]
            f["S1/split/train"] = train

        _edit(p, put_failed_in_train)
    with pytest.raises(DatasetError, match=match):
        load_dataset(p, **kwargs)


def test_a_missing_or_non_hdf5_dataset_file(tmp_path):
    with pytest.raises(DatasetError, match="no such dataset file"):
        load_dataset(tmp_path / "none.h5")
    (tmp_path / "x.h5").write_text("no")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        load_dataset(tmp_path / "x.h5")


def test_r2_of_flat_labels_is_shown_as_not_applicable():
    """A healthy subset's axis errors differ by thousandths of an arcsecond: R^2 against their
    spread is a huge negative number that says nothing, so the table shows n/a (the JSON keeps
    the number and the spread beside it)."""
    from antpoint.ml.evaluate import FLAT_LABELS_ARCSEC, r2_text

    assert r2_text(-24571.8, 0.0007) == "n/a"
    assert r2_text(0.98321, 0.2) == "0.9832"
    assert r2_text(0.5, FLAT_LABELS_ARCSEC) == "0.5000"
    assert r2_text(0.5, None) == "0.5000"
