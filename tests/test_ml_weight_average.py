"""The weights' moving average (train --average-epochs): an exponential average of the
optimiser's iterates, validated and kept in their place, that never steers the training."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")

import torch  # noqa: E402

from antpoint.errors import ConfigError  # noqa: E402
from antpoint.ml.data import load_dataset  # noqa: E402
from antpoint.ml.train import TrainConfig, train  # noqa: E402
from antpoint.ml.weight_average import WeightAverage  # noqa: E402
from ml_fixtures import validation_mse  # noqa: E402


def _one_weight(value: float = 0.0) -> torch.nn.Module:
    net = torch.nn.Linear(1, 1, bias=False)
    with torch.no_grad():
        net.weight.fill_(value)
    return net


def test_an_average_of_a_ramp_lags_it_by_the_horizon_less_one():
    # Analytic: an EMA with decay d = 1 - 1/h of w_n = n settles to n - d / (1 - d) = n - (h - 1).
    net, horizon = _one_weight(), 50.0
    average = WeightAverage(net, horizon)
    for n in range(1, 2001):
        with torch.no_grad():
            net.weight.fill_(float(n))
        average.update()
    with average.swapped_in():
        assert net.weight.item() == pytest.approx(2000 - (horizon - 1), abs=1e-2)  # float32


def test_early_steps_average_over_a_shorter_horizon():
    # After one step the warm-up decay is 2/11: the average is 9/11 of the way to the new
    # weight, not 1/h of it, so the random start does not linger for h steps.
    net = _one_weight(0.0)
    average = WeightAverage(net, 1000.0)
    with torch.no_grad():
        net.weight.fill_(11.0)
    average.update()
    with average.swapped_in():
        assert net.weight.item() == pytest.approx(9.0)


def test_the_network_gets_its_own_weights_back_after_the_block_even_on_an_error():
    net = _one_weight(1.0)
    average = WeightAverage(net, 10.0)
    with torch.no_grad():
        net.weight.fill_(5.0)
    with pytest.raises(RuntimeError), average.swapped_in():
        assert net.weight.item() == pytest.approx(1.0)
        raise RuntimeError("inside")
    assert net.weight.item() == 5.0


def test_a_horizon_below_one_step_or_negative_epochs_are_refused():
    with pytest.raises(ConfigError, match="at least one step"):
        WeightAverage(_one_weight(), 0.5)
    with pytest.raises(ConfigError, match="--average-epochs"):
        TrainConfig(average_epochs=-1.0).check()
    with pytest.raises(ConfigError, match="--average-epochs"):
        TrainConfig(average_epochs=float("nan")).check()


def test_the_average_is_validated_and_kept_but_never_steers_the_training(synthetic_dataset):
    data = load_dataset(synthetic_dataset, "all", channels=("left_outer_y",))
    # A constant learning rate and no early stopping: nothing that reads the validation loss
    # may act on the iterate, so the two runs must take the same steps.
    common = dict(epochs=8, patience=8, seed=0, threads=1, lr_factor=1.0)
    plain = train(data, TrainConfig(**common))
    averaged = train(data, TrainConfig(**common, average_epochs=2.0))
    assert averaged.history["loss"] == plain.history["loss"]
    assert averaged.history["val_loss"] != plain.history["val_loss"]
    # The weights kept are the validated average of the best epoch, not the iterate.
    best = min(averaged.history["val_loss"])
    assert validation_mse(averaged, data) == pytest.approx(best, rel=1e-4)
    assert averaged.meta["training"]["average_epochs"] == 2.0
    assert plain.meta["training"]["average_epochs"] == 0.0
