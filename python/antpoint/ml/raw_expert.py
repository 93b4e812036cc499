"""Raw-window experts: a fault kind's axis-error network that reads the window's samples.

The GRU's experts (antpoint.ml.experts) read ten features per 5 ms frame. For wear under noise
that loses most of what the window holds: at SNR 0 dB an ideal reading of one 20 ms window is
bounded at R² 0.994 and a fit of the simulator reaches 0.958, where the features' expert reads
0.73, and the information lies in the waveform between 200 Hz and 2.5 kHz, which the frame
means keep little of (docs/learning.md, "How much one window holds at SNR 0 dB";
benches/study_information_bound.py). A network on the samples reads more of it
(``antpoint train --raw-experts wear,outer``).

The network: the race network's four convolutions (antpoint.ml.race) over the window, each
channel's mean removed and divided by the window's RMS; their last output pooled by its mean and
its maximum over time; then one hidden layer (ReLU) and one output per target. What that
normalisation removes goes to the head beside the pooled features, as the level inputs: each
channel's log RMS (of the window less its mean) and its mean over the window's RMS, standardised
by their means and deviations over the fit part. The targets are standardised the same way.

In the checkpoint (docs/model_format.md) a raw-window expert is an entry of the experts section
with ``"network": "raw_window"`` and ``"layers": [{"channels", "kernel", "stride"}, ...]``, and
its arrays ``experts/<kind>/weights/<torch name>`` and ``experts/<kind>/normalisation/`` with
``level_mean``, ``level_sd``, ``target_mean`` and ``target_sd``. numpy only: prediction never
imports torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from antpoint.errors import ModelError
from antpoint.ml.calibration import Calibration
from antpoint.ml.race import conv_pooled, race_inputs

#: The ``network`` of a raw-window expert's entry in the experts section.
NETWORK = "raw_window"
#: Its statistics under ``experts/<kind>/normalisation/``.
STATISTICS = ("level_mean", "level_sd", "target_mean", "target_sd")


def level_inputs(windows: np.ndarray) -> np.ndarray:
    """Windows (n, samples, channels) -> (n, 2 channels): what race_inputs removes, each
    channel's log RMS (of the window less its mean) and then its mean over the window's RMS."""
    x = np.asarray(windows, dtype=np.float64)
    mean = x.mean(axis=1)
    z = x - mean[:, None, :]
    rms_c = np.sqrt((z**2).mean(axis=1))
    rms = np.sqrt((z**2).mean(axis=(1, 2)))[:, None]
    tiny = np.finfo(float).tiny
    return np.concatenate([np.log(rms_c + tiny), mean / (rms + tiny)], axis=1)


@dataclass(frozen=True)
class RawExpert:
    """One kind's raw-window network: its weights (by PyTorch name), the convolutions'
    strides, its standardisations, and its own interval (as antpoint.ml.experts.Expert)."""

    weights: dict[str, np.ndarray]
    strides: tuple[int, ...]
    level_mean: np.ndarray
    level_sd: np.ndarray
    target_mean: np.ndarray
    target_sd: np.ndarray
    calibration: Calibration | None = None
    fitted_interval: bool = False

    @property
    def n_channels(self) -> int:
        return int(self.weights["features.0.weight"].shape[1])

    @property
    def n_targets(self) -> int:
        return int(self.weights["head.2.weight"].shape[0])

    def standardised(self, windows: np.ndarray) -> np.ndarray:
        """(n, targets): the network's output for windows (n, samples, channels), standardised."""
        pooled = conv_pooled(self.weights, self.strides, race_inputs(windows))
        level = ((level_inputs(windows) - self.level_mean) / self.level_sd).astype(np.float32)
        z = np.concatenate([pooled, level], axis=1)
        h = np.maximum(z @ self.weights["head.0.weight"].T + self.weights["head.0.bias"], 0.0)
        return h @ self.weights["head.2.weight"].T + self.weights["head.2.bias"]

    def predict(self, inputs: np.ndarray, windows: np.ndarray | None = None) -> np.ndarray:
        """As antpoint.ml.experts.Expert.predict: the axis error (n, targets), arcsec, of the
        signal ``windows`` (n, samples, channels) the ``inputs`` were built from (those, the
        features the GRU's experts read, are not read here)."""
        if windows is None or len(windows) != len(inputs):
            raise ModelError("a raw-window expert reads the signal windows: pass them")
        return self.read(windows)

    def read(self, windows: np.ndarray, batch_size: int = 1024) -> np.ndarray:
        """The axis error (n, targets), arcsec, of the windows (n, samples, channels)."""
        out = np.empty((len(windows), self.n_targets))
        for i in range(0, len(windows), batch_size):
            out[i : i + batch_size] = self.standardised(windows[i : i + batch_size])
        return out * self.target_sd + self.target_mean

    def normalisation_arrays(self) -> dict[str, np.ndarray]:
        """Its statistics, by their names under ``experts/<kind>/normalisation/``."""
        values = (self.level_mean, self.level_sd, self.target_mean, self.target_sd)
        return dict(zip(STATISTICS, values, strict=True))

    @classmethod
    def from_entry(
        cls,
        info: dict[str, Any],
        weights: dict[str, np.ndarray],
        statistics: dict[str, np.ndarray],
        calibration: Calibration | None,
        spec: Any,
        n_targets: int,
    ) -> RawExpert:
        """A raw-window expert from its entry in the experts section and its arrays, checked
        against the model's input ``spec`` (its channels and window) and its targets.

        Raises ModelError where they are missing or do not fit."""
        try:
            strides = tuple(int(layer["stride"]) for layer in info["layers"])
            stats = [np.asarray(statistics[k], dtype=np.float64) for k in STATISTICS]
            expert = cls(
                {k: np.asarray(v, dtype=np.float32) for k, v in weights.items()},
                strides,
                level_mean=stats[0],
                level_sd=stats[1],
                target_mean=stats[2],
                target_sd=stats[3],
                calibration=calibration,
                fitted_interval="calibration" in info,
            )
            n_channels = expert.n_channels
            if n_channels == len(spec.channels):
                expert.standardised(np.zeros((1, spec.window_samples, n_channels)))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelError(f"incomplete ({exc})") from None
        if n_channels != len(spec.channels):
            raise ModelError(f"it reads {n_channels} channels, the model {len(spec.channels)}")
        if expert.n_targets != n_targets or any(s.shape != (n_targets,) for s in stats[2:]):
            raise ModelError("it does not predict the model's targets")
        if stats[0].shape != (2 * n_channels,) or stats[1].shape != (2 * n_channels,):
            raise ModelError("its level statistics do not fit its channels")
        return expert
