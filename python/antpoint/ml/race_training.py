"""Train the race network (antpoint.ml.race) with torch: inner against outer, raw windows.

It learns from the spall windows whose kind shows (by the model's kind rule) in the fit parts
of the training data and of any extra datasets given for it (``antpoint train --race-dataset``),
and keeps the weights of the epoch with the lowest cross-entropy on the same validation parts.
It trains as the raw-window experts do (antpoint.ml.conv_training): Adam, a cosine from
``learning_rate`` to zero over ``epochs``, the windows shuffled and the weights initialised
from ``seed``, so two runs with the same seed on the CPU give the same network.

Why extra data: the network reads 600 raw numbers per window, not 70 features per frame, and
needs many more windows than the GRU to learn which race a spall is on (docs/learning.md: on
one draw of ``paper`` it misreads more windows than the kind head, on eight far fewer).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from antpoint.errors import ConfigError
from antpoint.ml.conv_training import EpochPlan, conv_stack, fit_epochs, pooled
from antpoint.ml.kinds import KINDS
from antpoint.ml.race import HIDDEN, RACES, race_inputs
from antpoint.ml.reports import BatchReport, EpochReport


@dataclass(frozen=True)
class RaceConfig:
    epochs: int = 20
    batch_size: int = 128
    learning_rate: float = 1e-3
    seed: int = 0

    def check(self) -> None:
        if self.epochs < 1:
            raise ConfigError(f"--race-epochs: need at least 1, got {self.epochs}")


class RaceNet(nn.Module):
    """The race network of antpoint.ml.race, in torch (the same weight names)."""

    def __init__(self, n_channels: int):
        super().__init__()
        self.features, c_out = conv_stack(n_channels)
        self.head = nn.Sequential(nn.Linear(2 * c_out, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(pooled(self.features, x))


def spall_windows(parts: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The windows (n, samples, channels) whose kind is a spall that shows, and their races
    (0 inner, 1 outer), from pooled parts (antpoint.ml.train: ``x`` windows, ``kind`` index
    into KINDS)."""
    xs, ys = [], []
    for part in parts:
        for label, race in enumerate(RACES):
            chosen = part["kind"] == KINDS.index(race)
            xs.append(part["x"][chosen])
            ys.append(np.full(int(chosen.sum()), label, dtype=np.int64))
    return np.concatenate(xs), np.concatenate(ys)


#: The name the race network's progress reports carry.
RACE_NETWORK = "race network"


def fit_race_network(
    fit: tuple[np.ndarray, np.ndarray],
    val: tuple[np.ndarray, np.ndarray],
    config: RaceConfig,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
) -> tuple[dict[str, np.ndarray], dict]:
    """Train on ``fit`` (windows (n, samples, channels), races), keep the best epoch on
    ``val``; return the weights (numpy, by torch name) and the training's record for the
    checkpoint."""
    config.check()
    (fit_x, fit_y), (val_x, val_y) = (race_inputs(fit[0]), fit[1]), (race_inputs(val[0]), val[1])
    for name, y in (("fit", fit_y), ("validation", val_y)):
        missing = [r for i, r in enumerate(RACES) if not (y == i).any()]
        if missing:
            raise ConfigError(
                f"--race: the {name} part holds no {' and no '.join(missing)} spall that shows; "
                "the race network needs both races (train on S1 and S2, or add --race-dataset)"
            )
    torch.manual_seed(config.seed)
    net = RaceNet(fit_x.shape[1])
    plan = EpochPlan(config.epochs, config.batch_size, config.learning_rate, config.seed)
    fitted = fit_epochs(
        net,
        ((torch.from_numpy(fit_x),), torch.from_numpy(fit_y)),
        ((torch.from_numpy(val_x),), torch.from_numpy(val_y)),
        nn.CrossEntropyLoss(),
        plan,
        RACE_NETWORK,
        classifies=True,
        on_epoch=on_epoch,
        on_batch=on_batch,
    )
    record = {
        "epochs": config.epochs,
        "best_epoch": fitted.best_epoch,
        "best_val_loss": fitted.best_val_loss,
        "val_accuracy": fitted.history["val_accuracy"][fitted.best_epoch - 1],
        "batch_size": fitted.batch_size,
        "learning_rate": config.learning_rate,
        "schedule": "cosine",
        "seed": config.seed,
        "n_fit": {r: int((fit_y == i).sum()) for i, r in enumerate(RACES)},
        "n_validation": {r: int((val_y == i).sum()) for i, r in enumerate(RACES)},
        "seconds": fitted.seconds,
        "history": fitted.history,
    }
    return fitted.weights, record
