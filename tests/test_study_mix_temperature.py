"""The temperature study (benches/study_mix_temperature.py): a checkpoint trained without the
mixture's temperature, given the one ``train`` fits now, is the model ``train`` gives now."""

from __future__ import annotations

import numpy as np
import pytest

from bench_modules import bench_module

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_mix_temperature")


def test_an_untempered_checkpoint_gets_the_temperature_and_the_mixture_train_gives(
    study, kind_dataset, tmp_path
):
    from antpoint.ml.checkpoint import load_model, save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    config = TrainConfig(epochs=3, patience=3, seed=0, threads=1, experts=True)
    now = load_model(save_model(train(data, config), tmp_path / "now.pt"))
    before = save_model(
        train(data, TrainConfig(**{**config.__dict__, "temper_mix": False})),
        tmp_path / "before.pt",
    )
    assert load_model(before).experts.temperature == 1.0

    model, fit, _ = study.tempered_model(before)
    assert fit is not None
    assert model.experts.temperature == pytest.approx(now.experts.temperature, rel=1e-6)
    assert model.experts.temperature != pytest.approx(1.0, abs=1e-3)
    windows = np.concatenate([s.signals[s.test] for s in data.subsets.values()])
    inputs = build_inputs(windows, now.spec)
    np.testing.assert_allclose(model.predict_inputs(inputs), now.predict_inputs(inputs), rtol=1e-5)
    # It scores each fault subset as the benchmark does: the mixture's R² on every case.
    from antpoint.ml.evaluate import r2

    scores = study.subset_r2(model, data, everything=True)
    assert set(scores) == {"S1", "S2", "S3"}
    for name, value in scores.items():
        sub = data.subsets[name]
        every = np.sort(np.concatenate([sub.train, sub.test]))
        predicted = model.predict_windows(sub.signals[every])[:, 0]
        assert value == pytest.approx(r2(sub.labels[every, 0], predicted), rel=1e-12)
