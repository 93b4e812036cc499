"""The race network: which race a spall is on, read from the raw window (numpy).

The kind head reads ten features per 5 ms frame. Those keep how loud a frame is and how its
samples are spread, but not the waveform of the impact, and the waveform is what tells an
inner spall from an outer one inside a 20 ms window. On the ``paper`` dataset no misread window
is ambiguous: the closest record a spall on the other race gives is at least 8.7 noise units
away (docs/learning.md, "Why the races are confused"). A small convolutional network on the
raw samples can collect that difference, given enough windows to learn it from (on one draw of
``paper`` it misreads more than the kind head, on eight far fewer: docs/learning.md).

A model trained with one (``antpoint train --race``) splits the kind head's spall probability
between the races as the race network reads them:

    p'(inner) = (p(inner) + p(outer)) * q(inner),   p'(outer) = (p(inner) + p(outer)) * q(outer)

with q the race network's probabilities; ``none`` and ``wear`` keep theirs. So whether a window
shows a spall stays the kind head's call, and which race it is becomes the race network's. Every
user of the kind probabilities (the experts' mixture, ``fault``, the evaluation) then reads p'.

The network: four 1-D convolutions (ReLU) over the window's samples, the channels as the
convolutions' input channels, the mean and the maximum of the last one over time, one hidden
layer and two logits. Its input is the window with each channel's mean removed, divided by
its RMS over all channels and samples: the race is in the shape, not the level. In the
checkpoint (docs/model_format.md) it is the extension ``race``: ``{"classes": ["inner",
"outer"], "layers": [...], "training": {...}}`` and its arrays ``race/weights/<torch name>``.
numpy only: prediction never imports torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from antpoint.errors import ModelError
from antpoint.ml.kinds import KINDS, softmax

EXTENSION = "race"
RACES = ("inner", "outer")
#: The convolutions: (output channels, kernel, stride), each padded to keep ``samples / stride``.
CONV_LAYERS: tuple[tuple[int, int, int], ...] = ((32, 7, 1), (64, 7, 2), (64, 5, 2), (64, 5, 1))
HIDDEN = 64
#: A window whose spall probability (inner plus outer) is below this keeps the kind head's
#: split and is not run through the race network: its split would move no probability by as
#: much as this, nor any window's kind (that is none or wear). A healthy 10 s record then runs
#: 69 of its 999 windows through it, not all (benches/bench_predict.py, docs/learning.md).
SKIP_WEIGHT = 1e-3
#: The probability floor of the recombined kind logits (log of zero is not a logit).
_TINY = 1e-300


def layers_header(plan: tuple[tuple[int, int, int], ...] = CONV_LAYERS) -> list[dict]:
    """Convolutions (output channels, kernel, stride) as a checkpoint header lists them."""
    return [{"channels": c, "kernel": k, "stride": s} for c, k, s in plan]


def race_inputs(windows: np.ndarray) -> np.ndarray:
    """Windows (n, samples, channels) -> the race network's input (n, channels, samples),
    float32: each channel's mean removed, divided by the window's RMS (an all-zero window
    stays zero)."""
    x = np.asarray(windows, dtype=np.float64)
    x = x - x.mean(axis=1, keepdims=True)
    rms = np.sqrt((x**2).mean(axis=(1, 2), keepdims=True))
    x = np.divide(x, rms, out=np.zeros_like(x), where=rms > 0)
    return np.ascontiguousarray(np.moveaxis(x, 2, 1), dtype=np.float32)


def _conv1d(x: np.ndarray, w: np.ndarray, b: np.ndarray, stride: int) -> np.ndarray:
    """torch.nn.Conv1d with padding k // 2: x (n, c_in, L), w (c_out, c_in, k)."""
    k = w.shape[2]
    pad = k // 2
    xp = np.pad(x, ((0, 0), (0, 0), (pad, pad)))
    cols = np.lib.stride_tricks.sliding_window_view(xp, k, axis=2)[:, :, ::stride, :]
    n, c_in, length, _ = cols.shape
    # (n, L, c_in * k) @ (c_in * k, c_out): one matrix product, which BLAS does fast.
    flat = cols.transpose(0, 2, 1, 3).reshape(n * length, c_in * k)
    out = flat @ w.reshape(w.shape[0], -1).T + b
    return out.reshape(n, length, -1).transpose(0, 2, 1)


def conv_pooled(weights: dict[str, np.ndarray], strides: tuple[int, ...], x: np.ndarray):
    """The convolutions (``features.<i>`` by PyTorch name, each followed by a ReLU) over the
    inputs (n, channels, samples), their last output pooled by its mean and its maximum over
    time: (n, 2 c_out). The race network's and the raw-window experts' (antpoint.ml.raw_expert)."""
    z = np.asarray(x, dtype=np.float32)
    for i, stride in enumerate(strides):
        w, b = weights[f"features.{2 * i}.weight"], weights[f"features.{2 * i}.bias"]
        z = np.maximum(_conv1d(z, w, b, stride), 0.0)
    return np.concatenate([z.mean(axis=2), z.max(axis=2)], axis=1)


@dataclass(frozen=True)
class RaceNetwork:
    """The race network's weights (by PyTorch name) and its forward pass in numpy."""

    weights: dict[str, np.ndarray]
    strides: tuple[int, ...]

    @property
    def n_channels(self) -> int:
        return int(self.weights["features.0.weight"].shape[1])

    def logits(self, x: np.ndarray) -> np.ndarray:
        """The race inputs (n, channels, samples) -> logits (n, 2), inner then outer."""
        pooled = conv_pooled(self.weights, self.strides, x)
        h = np.maximum(pooled @ self.weights["head.0.weight"].T + self.weights["head.0.bias"], 0)
        return h @ self.weights["head.2.weight"].T + self.weights["head.2.bias"]

    def probabilities(self, windows: np.ndarray, batch_size: int = 1024) -> np.ndarray:
        """Windows (n, samples, channels) -> q (n, 2): inner, outer."""
        out = np.empty((len(windows), len(RACES)))
        for i in range(0, len(windows), batch_size):
            out[i : i + batch_size] = softmax(self.logits(race_inputs(windows[i : i + batch_size])))
        return out

    def split(self, kind_logits: np.ndarray, windows: np.ndarray) -> np.ndarray:
        """The kind logits (n, kinds) with the spall probability split between the races as
        this network reads ``windows`` (n, samples, channels); see the module's docstring."""
        p = softmax(kind_logits)
        inner, outer = KINDS.index("inner"), KINDS.index("outer")
        spall = p[:, inner] + p[:, outer]
        used = spall >= SKIP_WEIGHT
        if used.any():
            q = self.probabilities(windows[used])
            p[used, inner] = spall[used] * q[:, 0]
            p[used, outer] = spall[used] * q[:, 1]
        return np.log(np.maximum(p, _TINY))

    @staticmethod
    def arrays_of(weights: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The network's checkpoint arrays, by their names under ``arrays/``."""
        return {f"{EXTENSION}/weights/{k}": np.asarray(v) for k, v in weights.items()}

    @classmethod
    def from_model(cls, model: Any) -> RaceNetwork | None:
        """A model's race network from its extensions and arrays, or None where it has none.

        Raises ModelError where the header names one whose arrays are missing or do not fit
        the model's channels, or where the model has no kind head whose spalls it could split.
        """
        section = (getattr(model, "extensions", None) or {}).get(EXTENSION)
        if not section:
            return None
        if tuple(section.get("classes", ())) != RACES:
            raise ModelError(f"the race network's classes are {section.get('classes')!r}")
        heads = model.fault_heads
        if heads is None or tuple(heads.classes) != KINDS:
            raise ModelError("the model has a race network but no kind head to split")
        prefix = f"{EXTENSION}/weights/"
        weights = {
            k[len(prefix) :]: np.asarray(v, dtype=np.float32)
            for k, v in model.arrays.items()
            if k.startswith(prefix)
        }
        try:
            strides = tuple(int(layer["stride"]) for layer in section["layers"])
            net = cls(weights, strides)
            n_channels = net.n_channels
            net.logits(np.zeros((1, n_channels, model.spec.window_samples), np.float32))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelError(f"the race network is incomplete ({exc})") from None
        if n_channels != len(model.spec.channels):
            raise ModelError(
                f"the race network reads {n_channels} channels, the model "
                f"{len(model.spec.channels)}"
            )
        return net
