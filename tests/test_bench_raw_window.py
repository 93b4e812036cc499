"""The raw window study (benches/study_raw_window.py): a network on the window's samples, its
head given the level the normalisation removes, against the GRU's expert with the kind given."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

from bench_modules import bench_module

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_raw_window")


def test_the_study_trains_the_products_raw_window_expert(study):
    x = np.random.default_rng(0).normal(size=(200, 200, 3))
    y = x[:, :, 0].std(axis=1)
    expert = study.train(x, y, epochs=1, seed=3, log=lambda m: None)
    again = study.train(x, y, epochs=1, seed=3, log=lambda m: None)
    np.testing.assert_array_equal(expert.read(x[:10]), again.read(x[:10]))
    assert expert.read(x[:10]).shape == (10, 1)


@pytest.fixture(scope="module")
def expert_checkpoint(kind_dataset, tmp_path_factory):
    """A checkpoint with experts, trained briefly on the kind dataset."""
    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    config = TrainConfig(epochs=2, patience=2, seed=0, threads=1, experts=True)
    path = tmp_path_factory.mktemp("raw") / "experts.pt"
    return save_model(train(load_dataset(kind_dataset), config), path)


def test_the_study_scores_the_raw_network_beside_the_expert_and_the_mixture(
    study, kind_dataset, expert_checkpoint, tmp_path, monkeypatch
):
    from antpoint.ml.checkpoint import load_model

    model_path = expert_checkpoint
    shutil.copy(kind_dataset, tmp_path / "shift_seed_s0.25.h5")  # one shifted dataset
    out = tmp_path / "raw.json"
    argv = ["study", "--train", str(kind_dataset), "--model", str(model_path), "--workdir",
            str(tmp_path), "--subsets", "S3", "--epochs", "1", "--threads", "1",
            "--mixture", "--json", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    study.main()
    r = json.loads(out.read_text())
    row = r["subsets"]["S3"]["shifts"]["seed"]
    assert set(row) == {"raw", "expert", "mixture", "cases"}
    # The expert's and the mixture's scores are those of the checkpoint itself.
    from antpoint.ml.inputs import build_inputs

    model = load_model(model_path)
    x, y = study.windows_of(tmp_path / "shift_seed_s0.25.h5", ("S3",), None)
    given = model.experts.given("wear", build_inputs(x, model.spec))[:, 0]
    assert row["expert"] == study.scores(given, y)
    assert row["cases"] == len(y)
    # The mixture as the model gives it, and with the raw wear network as its wear expert.
    mixed = r["mixture"]["seed"]["S3"]
    assert mixed["now"] == study.scores(model.predict_windows(x)[:, 0], y)
    assert mixed["raw"] != mixed["now"]
    assert set(r["mixture"]) == {"own", "seed"}


class _Shifted:
    """A stand-in wear expert: the model's own wear expert's answer, 1 arcsec higher."""

    def __init__(self, expert):
        self.expert = expert

    def predict(self, inputs, windows=None):
        return self.expert.predict(inputs, windows) + 1.0


def test_a_raw_network_replaces_its_kinds_expert_in_the_models_own_mixture(
    study, kind_dataset, expert_checkpoint
):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.kinds import KIND_HEAD, KINDS
    from antpoint.ml.predictor import head_outputs
    from antpoint.ml.temperature import tempered

    model = load_model(expert_checkpoint)
    x, _ = study.windows_of(kind_dataset, ("S1", "S2", "S3"), None)
    inputs = build_inputs(x, model.spec)
    # Each kind's own expert in its place: the model as it is.
    same = study.with_raw_experts(model, dict(model.experts.experts))
    np.testing.assert_array_equal(same.predict_windows(x), model.predict_windows(x))
    # A wear answer 1 arcsec higher moves each window by its tempered wear probability.
    higher = study.with_raw_experts(model, {"wear": _Shifted(model.experts.experts["wear"])})
    p = tempered(head_outputs(model, inputs, x)[KIND_HEAD], model.experts.temperature)
    moved = higher.predict_windows(x)[:, 0] - model.predict_windows(x)[:, 0]
    p_wear = p[:, KINDS.index("wear")]
    np.testing.assert_allclose(moved, np.where(p_wear >= 1e-6, p_wear, 0.0), atol=1e-9)
    assert (
        load_model(expert_checkpoint).experts.experts["wear"] is not higher.experts.experts["wear"]
    )
