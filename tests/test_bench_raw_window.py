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


def test_the_level_inputs_carry_the_level_and_the_mean_that_the_waveform_loses(study):
    from antpoint.ml.race import race_inputs

    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 200, 3)) + np.array([0.5, -1.0, 0.0])
    louder = 10.0 * x
    np.testing.assert_allclose(race_inputs(louder), race_inputs(x), rtol=1e-5, atol=1e-6)
    a, b = study.level_inputs(x), study.level_inputs(louder)
    np.testing.assert_allclose(b[:, :3] - a[:, :3], np.log(10.0), rtol=1e-9)  # the log RMS
    np.testing.assert_allclose(b[:, 3:], a[:, 3:], rtol=1e-9)  # the mean over the RMS
    z = x - x.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(a[:, 0], np.log(z[:, :, 0].std(axis=1)), rtol=1e-9)
    assert np.all(np.isfinite(study.level_inputs(np.zeros((1, 200, 3)))))  # a silent window


def _noise_by_level(n: int, seed: int):
    """Windows of white noise whose label is their log level: what race_inputs removes."""
    rng = np.random.default_rng(seed)
    level = rng.uniform(-1.0, 1.0, n)
    return rng.normal(size=(n, 200, 3)) * np.exp(level)[:, None, None], level


def test_the_network_learns_what_only_the_level_inputs_tell_it(study):
    x, y = _noise_by_level(1500, 0)
    reader = study.train(x, y, epochs=12, seed=0, log=lambda m: None)
    xt, yt = _noise_by_level(300, 1)
    assert study.scores(reader.predict(xt), yt)["r2"] > 0.9


def test_a_training_is_the_same_for_the_same_seed(study):
    x, y = _noise_by_level(300, 2)
    a, b = (study.train(x, y, epochs=1, seed=3, log=lambda m: None) for _ in range(2))
    np.testing.assert_array_equal(a.predict(x[:20]), b.predict(x[:20]))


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


def test_a_raw_answer_replaces_its_kinds_expert_in_the_mixture(
    study, kind_dataset, expert_checkpoint
):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.inputs import build_inputs

    model = load_model(expert_checkpoint)
    x, _ = study.windows_of(kind_dataset, ("S1", "S2", "S3"), None)
    inputs = build_inputs(x, model.spec)
    # Each expert's own answer given in its place: the model's mixture.
    own = {k: e.predict(inputs)[:, 0] for k, e in model.experts.experts.items()}
    np.testing.assert_allclose(study.mixture(model, x, own), model.predict_windows(x)[:, 0])
    # A wear answer 1 arcsec higher moves each window by its tempered wear probability.
    from antpoint.ml.kinds import KIND_HEAD, KINDS
    from antpoint.ml.predictor import head_outputs
    from antpoint.ml.temperature import tempered

    p_wear = tempered(head_outputs(model, inputs, x)[KIND_HEAD], model.experts.temperature)[
        :, KINDS.index("wear")
    ]
    moved = study.mixture(model, x, {"wear": own["wear"] + 1.0}) - study.mixture(model, x, {})
    np.testing.assert_allclose(moved, p_wear, atol=1e-9)
