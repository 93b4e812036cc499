"""The temperature that calibrates the kind head's probabilities for the experts' mixture.

A model with experts predicts y = sum over kinds k of p_k * (expert or pooled)_k
(antpoint.ml.experts). That sum is the axis error expected given the window only where p is the
probability of each kind given the window. A head trained by cross-entropy until its regression
stops improving is overconfident (docs/learning.md, "The mixture's temperature", measures how
much on the robust spec). So training fits one
temperature on the validation part (kind labels known, the network never fitted those cases)
by the log-likelihood, the standard temperature scaling, and the mixture weighs its experts by
softmax(logits / T). The calibration part stays untouched for the intervals, which are fitted
on the tempered mixture afterwards.

Only the mixture reads T. The kind a window or a record is given, and ``fault.probability``,
stay the head's own (tempering does not change a window's most probable kind; it would change
a record's, the argmax of its windows' mean probability, and every record figure with it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from antpoint.ml.kinds import softmax

#: The temperatures searched (a head this far from calibrated is broken, not overconfident).
BOUNDS = (0.25, 8.0)
#: Fewer labelled windows than this fit no temperature (T stays 1).
MIN_WINDOWS = 20


@dataclass(frozen=True)
class TemperatureFit:
    """The fitted temperature and the mean log loss (nats) it was chosen by."""

    temperature: float
    n: int
    log_loss_before: float
    log_loss_after: float

    def to_dict(self) -> dict[str, float | int]:
        return asdict(self)


def log_loss(logits: np.ndarray, kinds: np.ndarray, temperature: float = 1.0) -> float:
    """The mean negative log-probability of each window's kind, from logits (n, kinds)."""
    z = np.asarray(logits, dtype=float) / temperature
    z = z - z.max(axis=1, keepdims=True)
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    return float(-np.mean(log_p[np.arange(kinds.size), kinds]))


def fit_temperature(logits: np.ndarray, kinds: np.ndarray) -> TemperatureFit | None:
    """The temperature that minimises the log loss of the windows whose kind is known
    (``kinds`` >= 0: indices into KINDS; -1 ambiguous), or None where fewer than MIN_WINDOWS
    are known or they are all of one kind (a single kind leaves the scale of the logits open)."""
    known = np.asarray(kinds) >= 0
    z, k = np.asarray(logits, dtype=float)[known], np.asarray(kinds)[known]
    if k.size < MIN_WINDOWS or np.unique(k).size < 2:
        return None
    # Imported here, not at the top: `predict` imports this module for `tempered` alone, and
    # scipy.optimize took 0.31-0.46 s of every prediction's start (docs/trust.md, "Fast").
    from scipy.optimize import minimize_scalar

    # Searched in log T: the loss is smooth there and the bounds are symmetric about T = 1.
    found = minimize_scalar(
        lambda s: log_loss(z, k, float(np.exp(s))),
        bounds=tuple(np.log(BOUNDS)),
        method="bounded",
        options={"xatol": 1e-4},
    )
    t = float(np.exp(found.x))
    return TemperatureFit(t, int(k.size), log_loss(z, k), log_loss(z, k, t))


def tempered(logits: np.ndarray, temperature: float) -> np.ndarray:
    """The kind probabilities (n, kinds) of logits divided by ``temperature``."""
    return softmax(np.asarray(logits, dtype=float) / temperature)
