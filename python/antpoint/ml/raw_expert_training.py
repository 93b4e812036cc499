"""Train a raw-window expert (antpoint.ml.raw_expert) with torch: a kind's axis error from the
window's samples.

It learns from the windows of its kind's subsets' fit part, as the GRU's expert for the kind
would, regressing the standardised targets (MSE), and keeps the weights of the epoch with the
lowest MSE on their validation part: Adam, the learning rate on a cosine to zero by the last
batch, batches of 128 (antpoint.ml.conv_training), so two runs with the same seed on the CPU
give the same network.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from antpoint.errors import ConfigError
from antpoint.ml.conv_training import EpochPlan, conv_stack, fit_epochs, pooled
from antpoint.ml.noise_augment import NoiseAugment, epoch_inputs
from antpoint.ml.race import CONV_LAYERS, HIDDEN, race_inputs
from antpoint.ml.raw_expert import RawExpert, level_inputs
from antpoint.ml.reports import BatchReport, EpochReport


@dataclass(frozen=True)
class RawExpertConfig:
    #: 20, as the GRU experts train: on the paper-robust recipe's outer windows 10 epochs
    #: read S2 to R² 0.962 (another seed; 0.957 at SNR 10 dB), 20 to 0.978 (0.969), and
    #: half the convolutions' channels for 20 epochs to 0.965 (docs/learning.md).
    epochs: int = 20
    #: The convolutions, as antpoint.ml.race.CONV_LAYERS.
    layers: tuple[tuple[int, int, int], ...] = CONV_LAYERS
    batch_size: int = 128
    learning_rate: float = 1e-3
    seed: int = 0
    #: More noise on a share of the fit windows each epoch (antpoint.ml.noise_augment).
    augment: NoiseAugment | None = None

    def check(self) -> None:
        if self.epochs < 1:
            raise ConfigError(f"--raw-expert-epochs: need at least 1, got {self.epochs}")
        if self.augment is not None:
            self.augment.check()


class RawExpertNet(nn.Module):
    """The raw-window expert of antpoint.ml.raw_expert, in torch (the same weight names)."""

    def __init__(
        self,
        n_channels: int,
        n_targets: int,
        layers: tuple[tuple[int, int, int], ...] = CONV_LAYERS,
    ):
        super().__init__()
        self.features, c_out = conv_stack(n_channels, layers)
        self.head = nn.Sequential(
            nn.Linear(2 * c_out + 2 * n_channels, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, n_targets)
        )

    def forward(self, x: torch.Tensor, level: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([pooled(self.features, x), level], dim=1))


def fit_raw_expert(
    fit: tuple[np.ndarray, np.ndarray],
    val: tuple[np.ndarray, np.ndarray],
    config: RawExpertConfig,
    name: str,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
    fit_noise: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[RawExpert, dict, float]:
    """Train on ``fit`` (windows (n, samples, channels), targets (n, targets)), keep the best
    epoch on ``val``; return the expert (numpy, without its interval), the training's record and
    its seconds.
    ``name`` is the network's in the progress reports. With ``config.augment``, ``fit_noise``
    gives the fit windows' relative SNR (dB; NaN: none) and absolute floor (g)."""
    config.check()
    if config.augment is not None and fit_noise is None:
        raise ConfigError(f"{name}: more noise needs the fit windows' own noise levels")
    (fit_x, fit_y), (val_x, val_y) = fit, val
    if len(fit_y) < 2 or len(val_y) < 1:
        raise ConfigError(
            f"{name}: {len(fit_y)} fit and {len(val_y)} validation windows are too few to train "
            "a raw-window expert on"
        )
    level = level_inputs(fit_x)
    level_mean, level_sd = level.mean(axis=0), level.std(axis=0)
    level_sd = np.where(level_sd > 1e-9, level_sd, 1.0)
    fit_y = np.asarray(fit_y, dtype=np.float64)
    target_mean, target_sd = fit_y.mean(axis=0), fit_y.std(axis=0)
    target_sd = np.where(target_sd > 1e-12, target_sd, 1.0)

    def tensors(x: np.ndarray, y: np.ndarray) -> tuple[tuple[torch.Tensor, ...], torch.Tensor]:
        lv = ((level_inputs(x) - level_mean) / level_sd).astype(np.float32)
        scaled = ((np.asarray(y, dtype=np.float64) - target_mean) / target_sd).astype(np.float32)
        return (torch.from_numpy(race_inputs(x)), torch.from_numpy(lv)), torch.from_numpy(scaled)

    fit_in, fit_t = tensors(fit_x, fit_y)
    inputs_of_epoch = None
    if config.augment is not None:
        assert fit_noise is not None  # refused above
        augment, noise = config.augment, fit_noise

        def inputs_of_epoch(epoch: int) -> tuple[torch.Tensor, ...]:
            return epoch_inputs(
                fit_in,
                fit_x,
                noise,
                augment,
                config.seed,
                epoch,
                lambda w: (race_inputs(w), (level_inputs(w) - level_mean) / level_sd),
            )

    torch.manual_seed(config.seed)
    net = RawExpertNet(fit_x.shape[2], fit_y.shape[1], config.layers)
    plan = EpochPlan(
        config.epochs, config.batch_size, config.learning_rate, config.seed, per_batch=True
    )
    fitted = fit_epochs(
        net,
        (fit_in, fit_t),
        tensors(val_x, val_y),
        nn.MSELoss(),
        plan,
        name,
        on_epoch=on_epoch,
        on_batch=on_batch,
        epoch_inputs=inputs_of_epoch,
    )
    expert = RawExpert(
        fitted.weights,
        tuple(stride for _, _, stride in config.layers),
        level_mean,
        level_sd,
        target_mean,
        target_sd,
    )
    record = {
        "epochs_max": config.epochs,
        "epochs_run": config.epochs,
        "best_epoch": fitted.best_epoch,
        "best_val_loss": fitted.best_val_loss,
        "n_fit": int(len(fit_y)),
        "batch_size": fitted.batch_size,
        "learning_rate": config.learning_rate,
        "schedule": "cosine",
        "seed": config.seed,
        "augment": None if config.augment is None else config.augment.to_dict(),
        "history": fitted.history,
    }
    return expert, record, fitted.seconds
