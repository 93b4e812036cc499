"""Calibrated 90 % prediction intervals (split conformal) and the end-of-training hook.

Method (``extensions.calibration`` of the checkpoint)
-----------------------------------------------------
A calibration part is carved from each subset's training split before training
(:func:`antpoint.ml.data.carve_calibration`), apart from the early-stopping validation part:
the network never fits it and early stopping never looks at it. After training, the model
predicts its n cases and the absolute residuals |y - y_hat| of the axis error give the interval

    [y_hat - q, y_hat + q],   q = the ceil((n + 1) 0.9)-th smallest residual

split-conformal prediction (Vovk et al. 2005; Lei et al. 2018, "Distribution-free predictive
inference for regression", JASA 113), which covers a new case of the same distribution with
probability at least 0.9 (and at most 0.9 + 1/(n + 1)), whatever the model.

The residuals are not alike over the cases: an inner-race case is predicted with another error
than a worn bearing's, a case near zero error closer than a large one. So the quantile is
*localized* (Guan 2023, "Localized conformal prediction", Biometrika 110): a window takes the
quantile of the residuals of the :data:`K_LOCAL` calibration windows nearest to it in the
standardised feature summary the out-of-distribution detector uses (:mod:`antpoint.ml.ood`),
the ceil((K + 1) 0.9)-th smallest of them. That gives each kind of window its own width; the
guarantee is then approximate, and ``antpoint evaluate`` measures it per subset
(``coverage_90``). Where a window's features are not at hand, the quantile of its bin of
predicted value is used (:data:`N_BINS` Mondrian bins, each with at least :data:`MIN_PER_BIN`
cases).

A record's interval is its median prediction plus and minus the median of its windows'
quantiles: calibrated for one window, the unit the model was calibrated on. Intervals and
predictions of a magnitude (a target whose training labels are all >= 0, such as the total
axis error) are clipped at zero: a negative axis error is never reported.

:func:`after_training` is what :func:`antpoint.ml.train.train` calls once it has the network:
it fits the calibration and the out-of-distribution detector (:mod:`antpoint.ml.ood`) and
stores both in the model's extensions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

CALIBRATION_VERSION = 1
LEVEL = 0.9
#: Calibration windows whose residuals set a window's localized quantile.
K_LOCAL = 100
N_BINS = 4
#: Cases per bin below which the bins are merged (the interval would be the extremes).
MIN_PER_BIN = 100


@dataclass
class Calibration:
    """Residual bounds of one target: localized (the calibration windows' standardised feature
    summaries and residuals) and per bin of predicted value (symmetric: low = -high)."""

    target: str
    level: float
    edges: np.ndarray  # (bins + 1,) predicted-value bin edges; outer ones -inf, +inf
    low: np.ndarray  # (bins,) residual quantile added to the prediction for the lower bound
    high: np.ndarray
    n: np.ndarray  # (bins,) calibration cases per bin
    clip_at_zero: bool
    #: Localized: the summaries' mean and scale, the calibration windows' standardised
    #: summaries (float32) and absolute residuals. None: the bins only.
    feature_mean: np.ndarray | None = None
    feature_scale: np.ndarray | None = None
    reference: np.ndarray | None = None
    residual: np.ndarray | None = None

    ARRAYS = ("feature_mean", "feature_scale", "reference", "residual")

    @property
    def localized(self) -> bool:
        return self.reference is not None and self.residual is not None

    def local_quantiles(self, features: np.ndarray) -> np.ndarray | None:
        """Each window's localized residual quantile, from its frame features (n, frames,
        channels, 10); None without the localized arrays."""
        if not self.localized:
            return None
        from antpoint.ml.ood import _distances2, summaries

        assert self.reference is not None and self.residual is not None
        joint, _, _ = summaries(features)
        z = ((joint - self.feature_mean) / self.feature_scale).astype(np.float32)
        k_near = min(K_LOCAL, self.residual.size)
        rank = math.ceil((k_near + 1) * self.level)
        out = np.empty(z.shape[0])
        for s in range(0, z.shape[0], 1024):
            d2 = _distances2(z[s : s + 1024], self.reference)
            if k_near < self.residual.size:
                near = np.argpartition(d2, k_near - 1, axis=1)[:, :k_near]
            else:
                near = np.broadcast_to(np.arange(k_near), (d2.shape[0], k_near))
            r = np.sort(self.residual[near], axis=1)
            out[s : s + 1024] = r[:, rank - 1] if rank <= k_near else math.inf
        return out

    def interval(
        self, predicted: np.ndarray | float, quantile: np.ndarray | float | None = None
    ) -> np.ndarray:
        """(..., 2) [low, high] for predicted values (arcsec): the prediction plus and minus
        ``quantile`` (localized), or its bin's bounds."""
        p = np.asarray(predicted, dtype=float)
        if quantile is not None:
            q = np.asarray(quantile, dtype=float)
            out = np.stack(np.broadcast_arrays(p - q, p + q), axis=-1)
        else:
            b = np.clip(np.searchsorted(self.edges, p, side="right") - 1, 0, len(self.low) - 1)
            out = np.stack([p + self.low[b], p + self.high[b]], axis=-1)
        if self.clip_at_zero:
            out = np.maximum(out, 0.0)
        return out

    def to_extension(
        self, prefix: str = "calibration"
    ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Its header and its arrays, named under ``prefix`` (``extensions.calibration`` and
        ``arrays/calibration/``; an expert's own under ``experts/<kind>/calibration/``)."""
        header = {
            "version": CALIBRATION_VERSION,
            "method": (
                f"localized split conformal: the {K_LOCAL} calibration windows nearest in "
                "feature space; Mondrian bins of the predicted value where features are missing"
            ),
            "target": self.target,
            "level": self.level,
            "k_local": K_LOCAL if self.localized else None,
            "edges": [float(e) for e in self.edges],
            "residual_low": [float(v) for v in self.low],
            "residual_high": [float(v) for v in self.high],
            "n_per_bin": [int(v) for v in self.n],
            "n_calibration": int(self.n.sum()),
            "clip_at_zero": self.clip_at_zero,
        }
        arrays = {
            f"{prefix}/{k}": np.asarray(getattr(self, k))
            for k in self.ARRAYS
            if getattr(self, k) is not None
        }
        return header, arrays

    @classmethod
    def from_model(cls, model: Any) -> Calibration | None:
        """The model's calibration (of its mixture, where it has experts), or None."""
        ext = (getattr(model, "extensions", None) or {}).get("calibration")
        return cls.from_section(ext, getattr(model, "arrays", None) or {})

    @classmethod
    def from_section(
        cls, ext: dict[str, Any] | None, arrays: dict[str, np.ndarray], prefix: str = "calibration"
    ) -> Calibration | None:
        """A calibration from its header and the arrays named under ``prefix``; None where it
        is missing, of another version or inconsistent."""
        if not ext or ext.get("version") != CALIBRATION_VERSION:
            return None
        try:
            edges = np.array([float(e) if e is not None else math.nan for e in ext["edges"]])
            edges[0], edges[-1] = -math.inf, math.inf  # stored as null (JSON has no infinity)
            low = np.asarray(ext["residual_low"], dtype=float)
            high = np.asarray(ext["residual_high"], dtype=float)
            n = np.asarray(ext["n_per_bin"], dtype=int)
            if not (len(edges) == len(low) + 1 == len(high) + 1 == len(n) + 1):
                return None
            if not (np.isfinite(low).all() and np.isfinite(high).all()):
                return None
            local = {k: arrays.get(f"{prefix}/{k}") for k in cls.ARRAYS}
            if any(v is None for v in local.values()):
                local = dict.fromkeys(cls.ARRAYS)
            return cls(
                str(ext["target"]),
                float(ext["level"]),
                edges,
                low,
                high,
                n,
                bool(ext["clip_at_zero"]),
                **{k: None if v is None else np.asarray(v) for k, v in local.items()},
            )
        except (KeyError, TypeError, ValueError):
            return None


def _conformal_quantile(r: np.ndarray, level: float) -> float:
    """The split-conformal quantile of the absolute residuals: the ceil((n + 1) level)-th
    smallest (infinite when there are too few)."""
    k = math.ceil((r.size + 1) * level)
    return float(np.sort(np.abs(r))[k - 1]) if k <= r.size else math.inf


def fit_calibration(
    predicted: np.ndarray,
    truth: np.ndarray,
    target: str,
    clip_at_zero: bool,
    level: float = LEVEL,
    features: np.ndarray | None = None,
) -> Calibration | None:
    """Split-conformal intervals from calibration predictions (localized where the windows'
    frame ``features`` are given); None with fewer cases than a finite interval needs
    (level / (1 - level), 9 at 90 %)."""
    p = np.asarray(predicted, dtype=float)
    r = np.asarray(truth, dtype=float) - p
    if not math.isfinite(_conformal_quantile(r, level)):
        return None
    bins = max(1, min(N_BINS, r.size // MIN_PER_BIN))
    inner = np.quantile(p, np.linspace(0, 1, bins + 1)[1:-1]) if bins > 1 else np.array([])
    edges = np.concatenate([[-math.inf], inner, [math.inf]])
    which = np.clip(np.searchsorted(edges, p, side="right") - 1, 0, bins - 1)
    q = np.array([_conformal_quantile(r[which == b], level) for b in range(bins)])
    n = np.array([int((which == b).sum()) for b in range(bins)])
    if not np.isfinite(q).all():  # a bin came out too small: one bin
        edges, q, n = (
            np.array([-math.inf, math.inf]),
            np.array([_conformal_quantile(r, level)]),
            np.array([r.size]),
        )
    cal = Calibration(target, level, edges, -q, q, n, clip_at_zero)
    if features is not None and r.size > K_LOCAL:
        from antpoint.ml.ood import summaries

        joint, _, _ = summaries(features)
        mean, scale = joint.mean(axis=0), joint.std(axis=0)
        scale = np.where(scale > 1e-9, scale, 1.0)
        cal.feature_mean, cal.feature_scale = mean, scale
        cal.reference = ((joint - mean) / scale).astype(np.float32)
        cal.residual = np.abs(r)
    return cal


def coverage(
    calibration: Calibration,
    predicted: np.ndarray,
    truth: np.ndarray,
    features: np.ndarray | None = None,
) -> float:
    """The share of cases whose true value lies inside their interval (localized where the
    cases' frame features are given)."""
    q = None if features is None else calibration.local_quantiles(features)
    iv = calibration.interval(predicted, q)
    t = np.asarray(truth, dtype=float)
    return float(np.mean((t >= iv[..., 0]) & (t <= iv[..., 1]))) if t.size else math.nan


def non_negative_targets(model: Any) -> np.ndarray:
    """(targets,) bool: the targets whose training labels were all >= 0 (magnitudes)."""
    return np.asarray(model.norm.y_min, dtype=float) >= 0.0


def axis_target(model: Any) -> str:
    return axis_target_of(model.targets)


def axis_target_of(targets: Sequence[str]) -> str:
    """The target an interval is fitted for: the total axis error, or else the first."""
    return "total_arcsec" if "total_arcsec" in targets else targets[0]


def fit_intervals(
    model: Any, calibration_windows: np.ndarray, calibration_labels: np.ndarray
) -> None:
    """Fit the calibrated intervals on the calibration part (windows, labels) from the model's
    own predictions, and store them in its extensions (``extensions.calibration``); again
    whenever the predictions change (per-kind experts attached: antpoint.ml.experts)."""
    cal = calibrate(model, calibration_windows, calibration_labels)
    if cal is not None:
        header, cal_arrays = cal.to_extension()
        model.extensions["calibration"] = header
        model.arrays.update(cal_arrays)


def calibrate(
    model: Any, calibration_windows: np.ndarray, calibration_labels: np.ndarray
) -> Calibration | None:
    """The calibrated interval of ``model``'s own predictions (a model, or one of its experts)
    on the calibration part; None where the part is empty or too small."""
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import model_features

    if not calibration_windows.shape[0]:
        return None
    inputs = build_inputs(calibration_windows, model.spec)
    return calibrate_predictions(
        model.predict_inputs(inputs, windows=calibration_windows),
        calibration_labels,
        model.targets,
        non_negative_targets(model),
        model_features(model, calibration_windows, inputs),
    )


def calibrate_predictions(
    predicted: np.ndarray,
    labels: np.ndarray,
    targets: Sequence[str],
    non_negative: np.ndarray,
    features: np.ndarray,
) -> Calibration | None:
    """The calibrated interval of a network's predictions (n, targets) of the calibration
    part's ``labels`` (n, targets), localized by the windows' frame ``features``; the axis
    target's predictions clipped at zero where its training labels were all >= 0
    (``non_negative``, per target). None where the part is empty or too small."""
    if not len(labels):
        return None
    name = axis_target_of(targets)
    j = list(targets).index(name)
    clip = bool(non_negative[j])
    p = np.maximum(predicted[:, j], 0.0) if clip else predicted[:, j]
    return fit_calibration(p, labels[:, j], name, clip, features=features)


def after_training(
    model: Any,
    fit_windows: np.ndarray,
    heldout_windows: np.ndarray,
    calibration_windows: np.ndarray,
    calibration_labels: np.ndarray,
    seed: int = 0,
) -> None:
    """Fit the calibrated intervals and the out-of-distribution detector of a trained model,
    and store them in its extensions (the checkpoint's ``extensions.calibration``, ``.ood``).

    ``fit_windows`` are the windows the network was fitted on (the detector's reference),
    ``heldout_windows`` the training-split windows it was not fitted on (validation and
    calibration: the detector's thresholds), ``calibration_*`` the calibration part.
    """
    from antpoint.errors import AntpointError
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import fit_detector, model_features, spectral_flatness
    from antpoint.ml.spectral_check import shaft_line_reference

    spec = model.spec
    extensions = model.extensions
    fit_intervals(model, calibration_windows, calibration_labels)
    if fit_windows.shape[0] and heldout_windows.shape[0]:
        ref = model_features(model, fit_windows, build_inputs(fit_windows, spec))
        held = model_features(model, heldout_windows, build_inputs(heldout_windows, spec))
        flatness = spectral_flatness(heldout_windows)
        header, arrays = fit_detector(ref, held, seed, flatness).to_extension()
        machine = (getattr(model, "meta", None) or {}).get("machine") or {}
        try:
            header["shaft_line"] = shaft_line_reference(machine, spec.channels, spec.fs)
        except AntpointError:  # a machine the simulator refuses: no reference, no such test
            header["shaft_line"] = None
        extensions["ood"] = header
        model.arrays.update(arrays)
