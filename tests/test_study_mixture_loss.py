"""The mixture-loss study (benches/study_mixture_loss.py): a model with experts, its lost R^2
split by the kind each case shows and the kind its head reads."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench_modules import bench_module

NONE, INNER, OUTER, WEAR = 0, 1, 2, 3


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_mixture_loss")


def test_the_cells_add_up_to_the_lost_r2_and_to_every_case(study):
    from antpoint.ml.evaluate import r2

    rng = np.random.default_rng(4)
    y = rng.gamma(2.0, 0.1, 500)
    predicted = y + rng.normal(0.0, 0.05, 500)
    shown = rng.choice([-1, NONE, OUTER], 500)
    read = rng.choice([NONE, INNER, OUTER, WEAR], 500)
    cells = study.loss_by_kind(y, predicted, shown, read)
    assert sum(c["share"] for c in cells) == pytest.approx(1.0 - r2(y, predicted), rel=1e-12)
    assert sum(c["n"] for c in cells) == 500
    assert {c["shown"] for c in cells} == {"unclear", "none", "outer"}


def test_one_misread_case_carries_its_own_error_in_its_own_cell(study):
    y = np.array([0.0, 1.0, 2.0, 3.0, 0.002])
    predicted = y.copy()
    predicted[4] = 0.602  # a healthy axis read as heavy wear
    shown = np.array([OUTER, OUTER, OUTER, OUTER, OUTER])
    read = np.array([OUTER, OUTER, OUTER, OUTER, WEAR])
    cells = {(c["shown"], c["read"]): c for c in study.loss_by_kind(y, predicted, shown, read)}
    ss_tot = np.sum((y - y.mean()) ** 2)
    assert cells[("outer", "outer")]["share"] == 0.0
    assert cells[("outer", "wear")]["n"] == 1
    assert cells[("outer", "wear")]["share"] == pytest.approx(0.36 / ss_tot)
    assert cells[("outer", "wear")]["rmse_arcsec"] == pytest.approx(0.6)
    assert cells[("outer", "wear")]["label_mean_arcsec"] == pytest.approx(0.002)


def test_on_a_model_with_experts_the_study_agrees_with_evaluate(
    study, kind_dataset, tmp_path, capsys
):
    """The mixture's R^2 and the expert's alone on a subset's test split are what ``antpoint
    evaluate --json`` reports as the subset's ``r2`` and ``kind_given.r2``."""
    pytest.importorskip("torch")
    from antpoint.cli.app import main
    from antpoint.ml.checkpoint import load_model, save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    path = save_model(
        train(data, TrainConfig(epochs=2, patience=2, seed=0, threads=1, experts=True)),
        tmp_path / "experts.pt",
    )
    assert main(["evaluate", "--model", str(path), "--dataset", str(kind_dataset), "--json"]) == 0
    reported = json.loads(capsys.readouterr().out)["subsets"]["S2"]
    result = study.subset_study(load_model(path), data.subsets["S2"], everything=False)
    assert result["n"] == reported["n_test"]
    assert result["r2_mixture"] == pytest.approx(reported["r2"], rel=1e-9)
    assert result["r2_own_expert"] == pytest.approx(reported["kind_given"]["r2"], rel=1e-9)
    assert sum(c["share"] for c in result["cells"]) == pytest.approx(1 - result["r2_mixture"])
