"""Train the race network (antpoint.ml.race) with torch: inner against outer, raw windows.

It learns from the spall windows whose kind shows (by the model's kind rule) in the fit parts
of the training data and of any extra datasets given for it (``antpoint train --race-dataset``),
and keeps the weights of the epoch with the lowest cross-entropy on the same validation parts.
The learning rate follows a cosine from ``learning_rate`` to zero over ``epochs``; the windows
are shuffled by a generator seeded from ``seed``, and the weights initialised from it, so two
runs with the same seed on the CPU give the same network.

Why extra data: the network reads 600 raw numbers per window, not 70 features per frame, and
needs many more windows than the GRU to learn which race a spall is on (docs/learning.md: on
one draw of ``paper`` it misreads more windows than the kind head, on eight far fewer).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from antpoint import interrupts
from antpoint.errors import ConfigError
from antpoint.ml.kinds import KINDS
from antpoint.ml.race import CONV_LAYERS, HIDDEN, RACES, race_inputs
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


def conv_stack(n_channels: int) -> tuple[nn.Sequential, int]:
    """The race network's convolutions (``CONV_LAYERS``, each followed by a ReLU) and the
    number of channels they give."""
    layers: list[nn.Module] = []
    c_in = n_channels
    for c_out, kernel, stride in CONV_LAYERS:
        layers += [nn.Conv1d(c_in, c_out, kernel, stride=stride, padding=kernel // 2)]
        layers += [nn.ReLU()]
        c_in = c_out
    return nn.Sequential(*layers), c_in


class RaceNet(nn.Module):
    """The race network of antpoint.ml.race, in torch (the same weight names)."""

    def __init__(self, n_channels: int):
        super().__init__()
        self.features, c_out = conv_stack(n_channels)
        self.head = nn.Sequential(nn.Linear(2 * c_out, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = self.features(x)
        return self.head(torch.cat([z.mean(dim=2), z.amax(dim=2)], dim=1))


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
    optimiser = torch.optim.Adam(net.parameters(), lr=config.learning_rate, foreach=True)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs)
    loss_fn = nn.CrossEntropyLoss()
    shuffler = torch.Generator().manual_seed(config.seed)
    xt, yt = torch.from_numpy(fit_x), torch.from_numpy(fit_y)
    xv, yv = torch.from_numpy(val_x), torch.from_numpy(val_y)
    # A small training set still gets some steps per epoch: at least 16 batches, of 16 or more.
    batch_size = min(config.batch_size, max(16, len(yt) // 16))
    batches = -(-len(yt) // batch_size)
    history: dict[str, list[float]] = {"loss": [], "val_loss": [], "val_accuracy": []}
    best_loss, best_epoch, best_state = float("inf"), 0, None
    started = time.perf_counter()
    for epoch in range(1, config.epochs + 1):
        start = time.perf_counter()
        net.train()
        order = torch.randperm(len(yt), generator=shuffler)
        total = 0.0
        for b, i in enumerate(range(0, len(yt), batch_size), start=1):
            idx = order[i : i + batch_size]
            optimiser.zero_grad()
            loss = loss_fn(net(xt[idx]), yt[idx])
            loss.backward()
            optimiser.step()
            interrupts.check()  # a swallowed Ctrl-C stops here (see antpoint.ml.train)
            total += loss.item() * idx.numel()
            if on_batch is not None:
                on_batch(BatchReport(epoch, config.epochs, b, batches, RACE_NETWORK))
        schedule.step()
        net.eval()
        with torch.no_grad():
            logits = torch.cat([net(xv[i : i + 2048]) for i in range(0, len(yv), 2048)])
            val_loss = float(loss_fn(logits, yv))
            val_acc = float((logits.argmax(dim=1) == yv).float().mean())
        is_best = val_loss < best_loss
        if is_best:
            best_loss, best_epoch = val_loss, epoch
            best_state = copy.deepcopy(net.state_dict())
        history["loss"].append(total / len(yt))
        history["val_loss"].append(val_loss)
        history["val_accuracy"].append(val_acc)
        if on_epoch is not None:
            on_epoch(
                EpochReport(
                    epoch,
                    config.epochs,
                    total / len(yt),
                    val_loss,
                    time.perf_counter() - start,
                    is_best,
                    RACE_NETWORK,
                    val_accuracy=val_acc,
                )
            )
    assert best_state is not None  # the first epoch is always the best so far
    weights = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in best_state.items()}
    record = {
        "epochs": config.epochs,
        "best_epoch": best_epoch,
        "best_val_loss": best_loss,
        "val_accuracy": history["val_accuracy"][best_epoch - 1],
        "batch_size": batch_size,
        "learning_rate": config.learning_rate,
        "schedule": "cosine",
        "seed": config.seed,
        "n_fit": {r: int((fit_y == i).sum()) for i, r in enumerate(RACES)},
        "n_validation": {r: int((val_y == i).sum()) for i, r in enumerate(RACES)},
        "seconds": time.perf_counter() - started,
        "history": history,
    }
    return weights, record
