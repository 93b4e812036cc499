"""Training: a falling loss, determinism, best-validation weights, input options, devices."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

import torch  # noqa: E402

from antpoint.errors import ConfigError, DatasetError  # noqa: E402
from antpoint.ml.data import carve_validation, load_dataset  # noqa: E402
from antpoint.ml.inputs import build_inputs  # noqa: E402
from antpoint.ml.train import TrainConfig, resolve_device, train  # noqa: E402
from ml_fixtures import CHANNELS, validation_mse  # noqa: E402


def test_loss_falls_and_the_best_weights_are_kept(trained_model):
    model, _, data = trained_model
    loss, val = model.history["loss"], model.history["val_loss"]
    assert len(loss) == len(val) == len(model.history["seconds"]) >= 10
    # A learnable label: the training loss drops by far more than noise would explain.
    assert min(loss[-3:]) < loss[0] / 10
    assert min(val) < val[0] / 10
    # The kept weights are those of the best validation epoch: recompute its loss.
    assert validation_mse(model, data) == pytest.approx(min(val), rel=1e-4)
    assert model.meta["training"]["best_epoch"] == int(np.argmin(val)) + 1


def test_same_seed_same_model_other_seed_other_model(synthetic_dataset):
    data = load_dataset(synthetic_dataset, "S2")
    cfg = TrainConfig(epochs=3, seed=5, threads=1)
    a, b = train(data, cfg), train(data, cfg)
    c = train(data, TrainConfig(epochs=3, seed=6, threads=1))
    assert a.history["loss"] == b.history["loss"] and a.history["val_loss"] == b.history["val_loss"]
    for k, v in a.net.state_dict().items():
        assert torch.equal(v, b.net.state_dict()[k])
    assert a.history["loss"] != c.history["loss"]


def test_early_stopping_stops_after_patience(synthetic_dataset):
    data = load_dataset(synthetic_dataset, "S2")
    reports = []
    model = train(
        data, TrainConfig(epochs=40, patience=1, seed=0, threads=1), on_epoch=reports.append
    )
    run = model.meta["training"]["epochs_run"]
    assert len(reports) == run < 40
    # It stopped because the last epoch did not improve on the one before.
    assert not reports[-1].best and reports[-2].best
    assert all(r.seconds > 0 and r.epochs == 40 for r in reports)


def test_raw_frames_and_several_channels_and_targets(synthetic_dataset):
    data = load_dataset(
        synthetic_dataset, "S1", channels=CHANNELS[:2], targets=("tilt_arcsec", "total_arcsec")
    )
    model = train(data, TrainConfig(epochs=2, seed=0, threads=1, input_kind="raw"))
    assert model.spec.kind == "raw" and model.spec.n_inputs == 2 * model.spec.frame_length
    x = data.subsets["S1"].signals[:5]
    assert build_inputs(x, model.spec).shape == (5, model.spec.n_frames, model.spec.n_inputs)
    pred = model.predict_windows(x)
    assert pred.shape == (5, 2) and np.isfinite(pred).all()


def test_validation_part_is_deterministic_and_disjoint():
    train_idx = np.arange(3, 103)
    fit, val = carve_validation(train_idx, 0.15, seed=1)
    fit2, val2 = carve_validation(train_idx, 0.15, seed=1)
    assert np.array_equal(val, val2) and np.array_equal(fit, fit2)
    assert val.size == 15 and np.intersect1d(fit, val).size == 0
    assert np.array_equal(np.union1d(fit, val), train_idx)
    assert not np.array_equal(val, carve_validation(train_idx, 0.15, seed=2)[1])
    with pytest.raises(DatasetError):
        carve_validation(train_idx[:1])


def test_bad_settings_are_config_errors(synthetic_dataset):
    data = load_dataset(synthetic_dataset, "S2")
    for cfg in (
        TrainConfig(epochs=0),
        TrainConfig(patience=0),
        TrainConfig(device="tpu"),
        TrainConfig(input_kind="wavelets"),
    ):
        with pytest.raises(ConfigError):
            train(data, cfg)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_a_clear_error():
    with pytest.raises(ConfigError, match="no CUDA device"):
        resolve_device("cuda")
    assert resolve_device("auto").type == "cpu"


def test_by_default_the_model_learns_from_every_channel_of_the_dataset(synthetic_dataset):
    from ml_fixtures import CHANNELS

    assert load_dataset(synthetic_dataset, "S1").channels == CHANNELS


def test_the_papers_constant_learning_rate_stays_constant(synthetic_dataset):
    """lr_factor 1 (the paper's training) keeps the rate whatever the validation loss does."""
    data = load_dataset(synthetic_dataset, "S2")
    constant = train(data, TrainConfig(epochs=6, patience=6, lr_factor=1.0, lr_patience=1))
    assert constant.history["learning_rate"] == [1e-3] * len(constant.history["loss"])


def test_the_weights_do_not_depend_on_how_the_updates_loop_over_the_tensors(
    synthetic_dataset, monkeypatch
):
    """Adam's update and the moving average run as one call over every tensor (foreach), for
    speed; a loop over the tensors, one at a time, must give the very same weights."""
    import antpoint.ml.weight_average as weight_average

    data = load_dataset(synthetic_dataset, "S2")
    config = TrainConfig(epochs=3, seed=2, threads=1, average_epochs=1.0)
    at_once = train(data, config)

    real_adam = torch.optim.Adam

    def adam_one_by_one(params, **options):
        return real_adam(params, **{**options, "foreach": False})

    def lerp_one_by_one(averages, params, weight):
        for a, p in zip(averages, params, strict=True):
            a.lerp_(p, weight)

    monkeypatch.setattr(torch.optim, "Adam", adam_one_by_one)
    monkeypatch.setattr(weight_average.torch, "_foreach_lerp_", lerp_one_by_one)
    one_by_one = train(data, config)
    assert at_once.history["loss"] == one_by_one.history["loss"]
    for name, weight in at_once.net.state_dict().items():
        assert torch.equal(weight, one_by_one.net.state_dict()[name]), name
