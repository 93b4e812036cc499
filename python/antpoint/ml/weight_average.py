"""An exponential moving average of a network's weights, validated and kept in their place.

Adam's iterate wanders around the minimum it has found, by a step that the learning rate
sets. The average of the iterates over the last epoch or two lies nearer the middle of that
minimum's basin, which generalises better to data the network has not seen (Polyak and
Juditsky 1992; Izmailov et al. 2018, "stochastic weight averaging"; Cha et al. 2021, SWAD, for
shifted domains). Training goes on from the raw weights; only the validation, the early stopping
and the weights kept read the average.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

from antpoint.errors import ConfigError


def check_horizon(epochs: float) -> None:
    """``epochs``: the average's horizon in epochs, 0 for none."""
    if not (epochs >= 0 and epochs < float("inf")):
        raise ConfigError(f"--average-epochs: must be zero or positive, got {epochs}")


class WeightAverage:
    """The exponential moving average of ``net``'s parameters over about ``steps`` steps.

    Early in training the horizon is shorter (``(1 + n) / (10 + n)`` after n steps, as
    TensorFlow's ExponentialMovingAverage does), so that the first epoch's average is not
    mostly the random initial weights.
    """

    def __init__(self, net: torch.nn.Module, steps: float):
        if not steps >= 1:
            raise ConfigError(f"weight average: a horizon of at least one step, got {steps}")
        self._params: list[torch.Tensor] = list(net.parameters())
        self._average = [p.detach().clone() for p in self._params]
        self._decay = 1.0 - 1.0 / steps
        self._n = 0

    def update(self) -> None:
        """Take the network's weights after an optimiser step into the average."""
        self._n += 1
        decay = min(self._decay, (1.0 + self._n) / (10.0 + self._n))
        with torch.no_grad():
            # One call over every tensor (as torch.optim.swa_utils does): the same numbers as
            # a lerp_ per tensor, without a Python loop on each optimiser step.
            torch._foreach_lerp_(self._average, self._params, 1.0 - decay)

    @contextlib.contextmanager
    def swapped_in(self) -> Iterator[None]:
        """The network holds the averaged weights inside the block and its own after it."""
        with torch.no_grad():
            own = [p.detach().clone() for p in self._params]
            for p, a in zip(self._params, self._average, strict=True):
                p.copy_(a)
        try:
            yield
        finally:
            with torch.no_grad():
                for p, o in zip(self._params, own, strict=True):
                    p.copy_(o)
