"""More noise on training windows, drawn afresh each epoch (``train --augment-snr``).

A dataset draws each case's relative SNR once (``paper-robust``: uniform over 0-60 dB), so the
loud end of the range, where the axis error is hardest to read, holds few cases: 5 % of them
lie below 3 dB. Independent white noises add in power, so a window stored at SNR s becomes a
window of the same case at any SNR t < s by adding white noise of variance
P (10^(-t/10) - 10^(-s/10)) per channel, P the channel's clean power. That is the record a
build at SNR t would have stored, with another draw of noise: the label stays the case's own.

The clean power is not stored; it follows from the window's variance v, the case's SNR and its
absolute floor f (antpoint.physics.simulate.add_noise): v = P (1 + 10^(-s/10)) + f^2 (f in
m/s^2). A case without relative noise (s not given) has P = v - f^2.

Each epoch a share of the fit windows is drawn, each with its own target SNR, uniform over the
range; a window already at or below its target keeps its noise. The validation, calibration
and test windows are never touched: early stopping and every figure read the stored records.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from antpoint.errors import ConfigError
from antpoint.signal.units import STANDARD_GRAVITY

if TYPE_CHECKING:
    import torch

#: Windows re-noised per block: bounds the float64 copy (8192 windows of 200 samples and three
#: channels: 39 MB) whatever the training set's size.
BLOCK = 8192


@dataclass(frozen=True)
class NoiseAugment:
    """Which SNR range the re-noised windows are drawn to, and which share of the fit windows
    is re-noised each epoch. A quarter by default: on the three-draw recipe (seed 6) half gained
    S1 / S2 / S3 0.057 / 0.030 / 0.098 at SNR 0 dB and trained in 967 s; a quarter gained
    0.049 / 0.015 / 0.077 in 709 s, inside the 15 minutes (docs/learning.md)."""

    snr_db: tuple[float, float]
    share: float = 0.25

    def check(self) -> None:
        lo, hi = self.snr_db
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise ConfigError(
                f"--augment-snr {lo:g},{hi:g}: give the lowest and highest SNR in dB, lowest first"
            )
        if not 0.0 < self.share <= 1.0:
            raise ConfigError(f"--augment-share {self.share:g}: give a share in (0, 1]")

    def to_dict(self) -> dict:
        return {"snr_db": list(self.snr_db), "share": self.share}


def clean_power(windows: np.ndarray, snr_db: np.ndarray, floor_g: np.ndarray) -> np.ndarray:
    """(n, 1, channels) each window's clean power per channel, from its noisy variance, its
    case's relative SNR (NaN: none) and absolute floor (g; 0: none)."""
    variance = windows.astype(np.float64).var(axis=1, keepdims=True)
    floor2 = (np.asarray(floor_g, dtype=np.float64) * STANDARD_GRAVITY)[:, None, None] ** 2
    relative = _relative_share(snr_db)[:, None, None]
    return np.maximum(variance - floor2, 0.0) / (1.0 + relative)


def renoised(
    windows: np.ndarray,
    snr_db: np.ndarray,
    floor_g: np.ndarray,
    target_db: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """``windows`` (n, samples, channels) with white noise added to bring each to its
    ``target_db`` (n,) relative SNR; a window at or below its target comes back as it was."""
    power = clean_power(windows, snr_db, floor_g)
    wanted = 10.0 ** (-np.asarray(target_db, dtype=np.float64) / 10.0)
    added = power * np.maximum(wanted - _relative_share(snr_db), 0.0)[:, None, None]
    noise = rng.standard_normal(windows.shape) * np.sqrt(added)
    return (windows + noise).astype(windows.dtype)


def epoch_blocks(
    windows: np.ndarray,
    snr_db: np.ndarray,
    floor_g: np.ndarray,
    augment: NoiseAugment,
    rng: np.random.Generator,
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """One epoch's re-noised windows, a block of :data:`BLOCK` at a time: the indices drawn
    (those whose SNR lies above their drawn target) and their new windows, so that the caller
    turns each block into its inputs without holding every new window at once. All the draws
    are made before the first block: the epoch's windows do not depend on how it is read."""
    n = windows.shape[0]
    lo, hi = augment.snr_db
    target = np.asarray(rng.uniform(lo, hi, n))
    drawn = rng.random(n) < augment.share
    stored = np.where(np.isnan(snr_db), np.inf, snr_db)
    index = np.flatnonzero(drawn & (stored > target))
    seeds = rng.integers(0, 2**63, size=-(-index.size // BLOCK))
    for seed, j in zip(seeds, range(0, index.size, BLOCK), strict=True):
        i = index[j : j + BLOCK]
        block_rng = np.random.default_rng(seed)
        yield i, renoised(windows[i], snr_db[i], floor_g[i], target[i], block_rng)


def epoch_inputs(
    inputs: Sequence[torch.Tensor],
    windows: np.ndarray,
    noise: tuple[np.ndarray, np.ndarray],
    augment: NoiseAugment,
    seed: int,
    epoch: int,
    make: Callable[[np.ndarray], Sequence[np.ndarray]],
) -> tuple[torch.Tensor, ...]:
    """A network's fit inputs for one epoch: copies of ``inputs`` (the stored windows'), with
    the rows of the windows drawn for more noise made again from their new windows by
    ``make`` (windows -> one array per input). ``noise`` is the windows' relative SNR (dB;
    NaN: none) and absolute floor (g); the draw follows from ``seed`` and ``epoch`` alone."""
    import torch  # training only: predict and the CLI's parsing of --augment-snr load no torch

    out = tuple(t.clone() for t in inputs)
    rng = np.random.default_rng([seed, epoch])
    for index, new in epoch_blocks(windows, *noise, augment, rng):
        rows = torch.from_numpy(index)
        for tensor, values in zip(out, make(new), strict=True):
            tensor[rows] = torch.from_numpy(np.ascontiguousarray(values, dtype=np.float32))
    return out


def _relative_share(snr_db: np.ndarray) -> np.ndarray:
    """10^(-s/10): the relative noise's power over the clean power (0 where s is NaN)."""
    s = np.asarray(snr_db, dtype=np.float64)
    return np.where(np.isnan(s), 0.0, 10.0 ** (-np.where(np.isnan(s), 0.0, s) / 10.0))
