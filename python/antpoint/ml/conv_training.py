"""What the two networks on the raw window share in training (torch): the race network
(antpoint.ml.race_training) and the raw-window experts (antpoint.ml.raw_expert_training).

Both are the convolutions of antpoint.ml.race (``CONV_LAYERS``) with a small head, trained the
same way: Adam, the learning rate on a cosine from its start to zero over the epochs, the
windows shuffled by a generator seeded from the seed, and the weights of the epoch with the
lowest validation loss kept. Two runs with the same seed on the CPU give the same network.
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
from antpoint.ml.race import CONV_LAYERS
from antpoint.ml.reports import BatchReport, EpochReport


def conv_stack(
    n_channels: int, plan: tuple[tuple[int, int, int], ...] = CONV_LAYERS
) -> tuple[nn.Sequential, int]:
    """The convolutions of ``plan`` ((output channels, kernel, stride) each, padded to keep
    ``samples / stride``; the race network's ``CONV_LAYERS`` by default), each followed by a
    ReLU, and the number of channels they give."""
    layers: list[nn.Module] = []
    c_in = n_channels
    for c_out, kernel, stride in plan:
        layers += [nn.Conv1d(c_in, c_out, kernel, stride=stride, padding=kernel // 2)]
        layers += [nn.ReLU()]
        c_in = c_out
    return nn.Sequential(*layers), c_in


def pooled(features: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """The convolutions' last output, by its mean and its maximum over time: (n, 2 c_out)."""
    z = features(x)
    return torch.cat([z.mean(dim=2), z.amax(dim=2)], dim=1)


@dataclass(frozen=True)
class EpochPlan:
    """How a network on the raw window trains (the caller checks the numbers)."""

    epochs: int
    batch_size: int
    learning_rate: float
    seed: int
    #: The cosine steps after every batch, not every epoch: it then ends at zero on the last
    #: step, which counts when there are few epochs (the raw-window experts').
    per_batch: bool = False


@dataclass
class Fitted:
    """A finished training: the kept weights (numpy, by torch name) and how it went."""

    weights: dict[str, np.ndarray]
    best_epoch: int
    best_val_loss: float
    batch_size: int
    seconds: float
    history: dict[str, list[float]]


def fit_epochs(
    net: nn.Module,
    fit: tuple[tuple[torch.Tensor, ...], torch.Tensor],
    val: tuple[tuple[torch.Tensor, ...], torch.Tensor],
    loss_fn: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    plan: EpochPlan,
    name: str,
    classifies: bool = False,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
    epoch_inputs: Callable[[int], tuple[torch.Tensor, ...]] | None = None,
) -> Fitted:
    """Train ``net`` (built just after ``torch.manual_seed(plan.seed)``) on ``fit`` (its
    inputs, the targets), keep the epoch with the lowest ``loss_fn`` on ``val``. A network
    that ``classifies`` also records its validation accuracy (the argmax of its outputs).
    ``epoch_inputs``, where given, makes each epoch's fit inputs (from its number, 1 first)
    in place of ``fit``'s: the same rows, the same targets."""
    (fit_in, fit_y), (val_in, val_y) = fit, val
    n = len(fit_y)
    # A small training set still gets some steps per epoch: at least 16 batches, of 16 or more.
    batch_size = min(plan.batch_size, max(16, n // 16))
    batches = -(-n // batch_size)
    optimiser = torch.optim.Adam(net.parameters(), lr=plan.learning_rate, foreach=True)
    steps = plan.epochs * batches if plan.per_batch else plan.epochs
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, steps)
    shuffler = torch.Generator().manual_seed(plan.seed)
    history: dict[str, list[float]] = {"loss": [], "val_loss": []}
    if classifies:
        history["val_accuracy"] = []
    best_loss, best_epoch, best_state = float("inf"), 0, None
    started = time.perf_counter()
    for epoch in range(1, plan.epochs + 1):
        start = time.perf_counter()
        net.train()
        order = torch.randperm(n, generator=shuffler)
        inputs = fit_in if epoch_inputs is None else epoch_inputs(epoch)
        total = 0.0
        for b, i in enumerate(range(0, n, batch_size), start=1):
            idx = order[i : i + batch_size]
            optimiser.zero_grad()
            loss = loss_fn(net(*(t[idx] for t in inputs)), fit_y[idx])
            loss.backward()
            optimiser.step()
            if plan.per_batch:
                schedule.step()
            interrupts.check()  # a swallowed Ctrl-C stops here (see antpoint.ml.train)
            total += loss.item() * idx.numel()
            if on_batch is not None:
                on_batch(BatchReport(epoch, plan.epochs, b, batches, name))
        if not plan.per_batch:
            schedule.step()
        net.eval()
        with torch.no_grad():
            out = torch.cat(
                [net(*(t[i : i + 2048] for t in val_in)) for i in range(0, len(val_y), 2048)]
            )
            val_loss = float(loss_fn(out, val_y))
            accuracy = float((out.argmax(dim=1) == val_y).float().mean()) if classifies else None
        is_best = val_loss < best_loss
        if is_best:
            best_loss, best_epoch = val_loss, epoch
            best_state = copy.deepcopy(net.state_dict())
        history["loss"].append(total / n)
        history["val_loss"].append(val_loss)
        if accuracy is not None:
            history["val_accuracy"].append(accuracy)
        if on_epoch is not None:
            on_epoch(
                EpochReport(
                    epoch,
                    plan.epochs,
                    total / n,
                    val_loss,
                    time.perf_counter() - start,
                    is_best,
                    name,
                    val_accuracy=accuracy,
                )
            )
    assert best_state is not None  # the first epoch is always the best so far
    weights = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in best_state.items()}
    return Fitted(
        weights, best_epoch, best_loss, batch_size, time.perf_counter() - started, history
    )
