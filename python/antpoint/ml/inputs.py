"""Signals -> the sequences the GRU reads, and the statistics that standardise them.

A window of ``window_samples`` samples per channel is cut into frames (``frame_length``,
``hop``, as :mod:`antpoint.signal.features`); each frame becomes one time step. With
``kind="features"`` (the paper's way) a step holds the ten features of every channel (the set
``feature_set``: ``ap10-v1``, or ``ap10-v2`` with the DC factor); with ``kind="raw"`` it holds
the frame's raw samples of every channel. Either way the network sees (n_windows, n_frames,
n_inputs).

Everything here is numpy: the same code prepares training data, evaluation data and a record
to predict, so the three cannot drift apart.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from antpoint.errors import ConfigError, ModelError
from antpoint.signal.features import (
    DEFAULT_FRAME_LENGTH,
    DEFAULT_HOP,
    FEATURE_NAMES,
    FEATURE_SET,
    FEATURE_SETS,
    N_FEATURES,
    check_finite,
    extract_features,
    feature_names,
    frame_signals,
    n_frames,
)

INPUT_KINDS = ("features", "raw")
_RMS = FEATURE_NAMES.index("rms")
#: The smallest frame RMS log_rms tells apart (m/s^2): an all-zero frame reads as this.
LOG_RMS_FLOOR = 1e-9


@dataclass(frozen=True)
class InputSpec:
    """How a model's input is made from a window of signal; stored in the checkpoint."""

    kind: str
    fs: float
    window_samples: int
    channels: tuple[str, ...]
    frame_length: int = DEFAULT_FRAME_LENGTH
    hop: int = DEFAULT_HOP
    feature_set: str = FEATURE_SET
    #: With ``kind="features"``: the frame RMS enters as log10(rms / 1 m/s^2) instead of the RMS
    #: itself. Vibration levels span four decades (a healthy antenna 1e-3 m/s^2, a spall up to
    #: 50); standardised linearly, every weak record sits at nearly the same input.
    log_rms: bool = False

    def __post_init__(self) -> None:
        if self.kind not in INPUT_KINDS:
            raise ConfigError(f"input kind {self.kind!r}: expected one of {', '.join(INPUT_KINDS)}")
        if not self.channels:
            raise ConfigError("input: need at least one channel")
        if isinstance(self.fs, bool) or not isinstance(self.fs, (int, float)):
            raise ConfigError(f"input: the sample rate must be a number, got {self.fs!r}")
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise ConfigError(f"input: the sample rate must be positive and finite, got {self.fs}")
        for name in ("window_samples", "frame_length", "hop"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"input: {name} must be a positive integer, got {value!r}")
        n_frames(self.window_samples, self.frame_length, self.hop)  # raises on a bad framing
        feature_names(self.feature_set)  # raises on a set this antpoint does not compute

    @property
    def n_frames(self) -> int:
        return n_frames(self.window_samples, self.frame_length, self.hop)

    @property
    def n_inputs(self) -> int:
        per_channel = N_FEATURES if self.kind == "features" else self.frame_length
        return per_channel * len(self.channels)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> InputSpec:
        d = dict(d)
        d["channels"] = tuple(d["channels"])
        if d.get("kind") == "features" and d.get("feature_set") not in FEATURE_SETS:
            raise ModelError(
                f"the model was trained on feature set {d.get('feature_set')!r}; this antpoint "
                f"computes {', '.join(FEATURE_SETS)}: retrain the model"
            )
        return cls(**d)


#: Windows per block when building inputs. The features' temporaries of one block (a few MB)
#: stay in the cache; those of 36,000 windows at once (2.5 GB) are page faults, eight times
#: slower for the same numbers (benches/bench_features.py).
BLOCK_WINDOWS = 256


def build_inputs(signals: np.ndarray, spec: InputSpec) -> np.ndarray:
    """Windows (n, window_samples, channels) -> sequences (n, n_frames, n_inputs), float32.

    Built ``BLOCK_WINDOWS`` windows at a time: each window's sequence depends on that window
    alone, so the blocks give the very numbers of one pass, in a fraction of its time and
    memory."""
    x = np.asarray(signals)
    if x.ndim != 3 or x.shape[1] != spec.window_samples or x.shape[2] != len(spec.channels):
        raise ConfigError(
            f"inputs: expected windows of shape (n, {spec.window_samples}, {len(spec.channels)}), "
            f"got {x.shape}"
        )
    if spec.kind == "features":
        # Here, so that the error gives the index in the whole batch, not in a block.
        check_finite(np.moveaxis(x, 2, 1))
    out = np.empty((x.shape[0], spec.n_frames, spec.n_inputs), dtype=np.float32)
    for i in range(0, x.shape[0], BLOCK_WINDOWS):
        out[i : i + BLOCK_WINDOWS] = _block_inputs(x[i : i + BLOCK_WINDOWS], spec)
    return out


def _block_inputs(windows: np.ndarray, spec: InputSpec) -> np.ndarray:
    per_channel = np.moveaxis(np.asarray(windows, dtype=float), 2, 1)  # (n, channels, samples)
    if spec.kind == "features":
        steps = frame_inputs(
            extract_features(per_channel, spec.fs, spec.frame_length, spec.hop, spec.feature_set),
            spec,
        )
    else:
        steps = frame_signals(per_channel, spec.frame_length, spec.hop)
    # (n, channels, frames, k) -> (n, frames, channels * k): channel-major within a step.
    steps = np.moveaxis(steps, 1, 2)
    return steps.reshape(steps.shape[0], steps.shape[1], -1).astype(np.float32)


def frame_inputs(features: np.ndarray, spec: InputSpec) -> np.ndarray:
    """The network's per-frame inputs from the ten features of each frame (..., 10): the
    features themselves, with the RMS as its logarithm where ``spec.log_rms``."""
    if spec.log_rms:
        features[..., _RMS] = np.log10(np.maximum(features[..., _RMS], LOG_RMS_FLOOR))
    return features


def window_rms(signals: np.ndarray) -> np.ndarray:
    """RMS about the mean of each window and channel: (n, samples, channels) -> (n, channels)."""
    return np.std(np.asarray(signals, dtype=float), axis=1)


@dataclass
class Normalisation:
    """Training-set statistics: input standardisation, target min-max, and the ranges seen.

    ``z_min``/``z_max`` are the extremes of the standardised inputs over the training windows
    and ``rms_min``/``rms_max`` those of the window RMS per channel: a record outside them is
    outside what the model has learnt from (see :mod:`antpoint.ml.predict`).
    """

    x_mean: np.ndarray  # (n_inputs,)
    x_std: np.ndarray
    z_min: np.ndarray
    z_max: np.ndarray
    rms_min: np.ndarray  # (channels,)
    rms_max: np.ndarray
    y_min: np.ndarray  # (targets,)
    y_max: np.ndarray

    @classmethod
    def fit(cls, inputs: np.ndarray, signals: np.ndarray, labels: np.ndarray) -> Normalisation:
        flat = inputs.reshape(-1, inputs.shape[-1]).astype(float)
        mean = flat.mean(axis=0)
        std = flat.std(axis=0)
        # A constant input carries nothing; dividing by 1 keeps it at 0 instead of NaN.
        std = np.where(std > 1e-12 * np.maximum(1.0, np.abs(mean)), std, 1.0)
        z = (flat - mean) / std
        rms = window_rms(signals)
        y_min, y_max = labels.min(axis=0), labels.max(axis=0)
        if np.any(y_max <= y_min):
            raise ConfigError(
                "targets: every training label has the same value; nothing to learn "
                "(check the dataset's parameter ranges)"
            )
        return cls(
            mean,
            std,
            z.min(axis=0),
            z.max(axis=0),
            rms.min(axis=0),
            rms.max(axis=0),
            y_min.astype(float),
            y_max.astype(float),
        )

    def standardise(self, inputs: np.ndarray) -> np.ndarray:
        return ((inputs - self.x_mean) / self.x_std).astype(np.float32)

    def scale_targets(self, labels: np.ndarray) -> np.ndarray:
        """Min-max to [0, 1] over the training labels (the paper's regression range)."""
        return ((labels - self.y_min) / (self.y_max - self.y_min)).astype(np.float32)

    def unscale_targets(self, scaled: np.ndarray) -> np.ndarray:
        return np.asarray(scaled, dtype=float) * (self.y_max - self.y_min) + self.y_min

    def arrays(self) -> dict[str, np.ndarray]:
        """The statistics by name, as float64 arrays (how a checkpoint stores them)."""
        return {k: np.asarray(v, dtype=float) for k, v in vars(self).items()}

    @classmethod
    def from_arrays(cls, d: dict[str, np.ndarray]) -> Normalisation:
        missing = [k for k in cls.__dataclass_fields__ if k not in d]
        if missing:
            raise ModelError(f"the normalisation lacks {', '.join(missing)}")
        out = cls(**{k: np.asarray(d[k], dtype=float) for k in cls.__dataclass_fields__})
        if not all(np.isfinite(v).all() for v in vars(out).values()):
            raise ModelError("the normalisation holds NaN or Inf")
        return out
