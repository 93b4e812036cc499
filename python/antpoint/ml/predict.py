"""Axis error and pointing error of a vibration record, from a trained model.

The record is resampled to the model's sample rate (``scipy.signal.resample_poly``, which
low-pass filters before decimating), cut into windows of the model's length (half-overlapping
by default), and every window is predicted. The axis error is reported as the median over the
windows with the 5th and 95th percentiles as its spread; the azimuth and elevation pointing
errors at the requested elevations follow from the median through :mod:`antpoint.physics.pointing`.

Out-of-distribution check. A model only knows the inputs it was trained on. A window is
flagged when its RMS (per channel) lies outside the training windows' RMS range widened by
:data:`RMS_TOLERANCE`, or when any standardised input lies beyond the training extremes by
more than a margin: :data:`Z_MARGIN_OF_SPAN` of the training span of that input, and at least
:data:`Z_MARGIN` standard deviations. (A fixed margin in standard deviations alone flags
ordinary windows of heavy-tailed features such as the kurtosis, whose training extremes sit far
out on one side only.) The record counts as out of distribution when more than
:data:`OOD_FRACTION` of its windows are flagged; the predictions are still made, but the result
carries a warning that says how many windows were flagged and why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from antpoint.errors import ConfigError, InputFileError
from antpoint.limits import MAX_UPSAMPLING, RECORD_FS_MAX_HZ, RECORD_FS_MIN_HZ
from antpoint.ml.inputs import build_inputs, window_rms
from antpoint.ml.predictor import Model
from antpoint.physics.pointing import (
    delta_a_exact_arcsec,
    delta_a_first_order_arcsec,
    delta_e_arcsec,
)

DEFAULT_ELEVATIONS_DEG = (10.0, 30.0, 60.0)
# A window RMS this factor outside the training range is not a level the model has seen.
RMS_TOLERANCE = 1.25
# Margin beyond the training extremes of each standardised input: a quarter of the training
# span, at least one standard deviation. On the synthetic test set of the tests this flags no
# held-out window, and most windows of the same signals at 3x the level or of white noise.
Z_MARGIN_OF_SPAN = 0.25
Z_MARGIN = 1.0
# Share of flagged windows above which the whole record is out of distribution: a long record
# may hold a few odd windows (a knock, a dropout) without the rest being unlike the training.
OOD_FRACTION = 0.05
# The largest denominator tried for the resampling ratio; beyond it the ratio is approximated.
_MAX_DENOMINATOR = 1000


@dataclass
class Prediction:
    source: str
    fs_in: float
    fs_model: float
    n_samples: int  # after resampling
    window_samples: int
    hop: int
    per_window: np.ndarray  # (windows, targets), arcsec
    targets: tuple[str, ...]
    axis_target: str
    rows: list[dict]
    flagged: np.ndarray  # (windows,) bool
    warnings: list[str] = field(default_factory=list)
    #: The record's shaft speed and where it came from ("--rpm", "file"), None when unknown.
    speed_rpm: float | None = None
    speed_source: str | None = None
    #: False when the speed was not checked against the model's, or lay outside it (with
    #: --allow-extrapolation): the answer is then not the model's to vouch for.
    speed_in_range: bool | None = None
    #: The fault's kind (and a spall's width) from the kind heads (:func:`record_fault`), or
    #: None for a model without them.
    fault: dict | None = None

    @property
    def axis_error(self) -> np.ndarray:
        return self.per_window[:, self.targets.index(self.axis_target)]

    def summary(self) -> dict[str, float]:
        a = self.axis_error
        return {
            "median": float(np.median(a)),
            "p05": float(np.percentile(a, 5)),
            "p95": float(np.percentile(a, 95)),
        }

    def as_dict(self) -> dict:
        per_target = {
            t: {
                "median": float(np.median(self.per_window[:, j])),
                "p05": float(np.percentile(self.per_window[:, j], 5)),
                "p95": float(np.percentile(self.per_window[:, j], 95)),
            }
            for j, t in enumerate(self.targets)
        }
        return {
            "source": self.source,
            "axis_error_arcsec": self.summary(),
            "axis_error_target": self.axis_target,
            "targets": per_target,
            "rows": self.rows,
            "windows": int(self.per_window.shape[0]),
            "window_samples": self.window_samples,
            "hop_samples": self.hop,
            "fs_in_hz": self.fs_in,
            "fs_model_hz": self.fs_model,
            "out_of_distribution_windows": int(self.flagged.sum()),
            "in_distribution": self.in_distribution,
            "speed_rpm": self.speed_rpm,
            "speed_source": self.speed_source,
            "speed_checked": self.speed_in_range is not None,
            "speed_in_range": self.speed_in_range,
            **({} if self.fault is None else {"fault": self.fault}),
            "warnings": list(self.warnings),
        }

    @property
    def in_distribution(self) -> bool:
        return not bool(self.flagged.mean() > OOD_FRACTION) and self.speed_in_range is not False


def resample(x: np.ndarray, fs_in: float, fs_out: float) -> tuple[np.ndarray, float, str | None]:
    """Resample the first axis from ``fs_in`` to ``fs_out``; return (y, fs achieved, warning)."""
    from scipy.signal import resample_poly

    if math.isclose(fs_in, fs_out, rel_tol=1e-9):
        return x, fs_out, None
    ratio = Fraction(fs_out / fs_in).limit_denominator(_MAX_DENOMINATOR)
    if ratio.numerator == 0:
        raise ConfigError(
            f"sample rate {fs_in:g} Hz is too far above the model's {fs_out:g} Hz to resample"
        )
    achieved = fs_in * ratio.numerator / ratio.denominator
    y = resample_poly(x, ratio.numerator, ratio.denominator, axis=0)
    warning = None
    if abs(achieved / fs_out - 1.0) > 1e-4:
        warning = (
            f"resampled {fs_in:g} Hz by {ratio} to {achieved:.6g} Hz, not exactly the "
            f"model's {fs_out:g} Hz"
        )
    return y, achieved, warning


#: A record's speed may lie this fraction outside the speeds the model was trained at: the cage
#: slip alone moves the fault lines 1-2 %.
SPEED_MARGIN = 0.02


def check_speed(
    model: Model, speed_rpm: float | None, source: str, allow_extrapolation: bool = False
) -> tuple[bool | None, str | None]:
    """The record's speed against the speeds the model learnt (its checkpoint's
    ``machine.speed_rpm_range``, widened by :data:`SPEED_MARGIN`).

    Returns (in range: True/False, or None when it could not be checked; a warning or None).
    Raises ConfigError for a speed outside the range unless ``allow_extrapolation``.
    """
    machine = getattr(model, "machine", None) or {}
    known = machine.get("speed_rpm_range")
    if speed_rpm is None:
        return None, (
            "the record's shaft speed was not checked against the model's "
            f"{_range_text(known)}: give it with --rpm"
        )
    if not known:
        return None, "the model does not record the shaft speeds it learnt: speed not checked"
    low, high = known
    if low * (1 - SPEED_MARGIN) <= speed_rpm <= high * (1 + SPEED_MARGIN):
        return True, None
    text = (
        f"{source}: a shaft speed of {speed_rpm:g} r/min lies outside the "
        f"{_range_text(known)} the model was trained at (with a {SPEED_MARGIN:.0%} margin)"
    )
    if not allow_extrapolation:
        raise ConfigError(text + "; pass --allow-extrapolation to predict anyway")
    return False, text + ": the prediction is an extrapolation"


def _range_text(known) -> str:
    if not known:
        return "speed"
    low, high = known
    return f"{low:g} r/min" if low == high else f"{low:g}-{high:g} r/min"


def check_record_rate(fs: float, fs_model: float, source: str, origin: str) -> None:
    """Refuse a sample rate that no vibration record has, or one that the model's rate would
    need more than MAX_UPSAMPLING times to reach (the model would read interpolation)."""
    if not RECORD_FS_MIN_HZ <= fs <= RECORD_FS_MAX_HZ:
        hint = ""
        if math.isclose(fs, 1.0) and "column" in origin:
            hint = (
                "; a time column that counts samples (0, 1, 2, ...) reads as 1 Hz: give the "
                "time in seconds, or leave the column out and pass --fs"
            )
        raise InputFileError(
            f"{source}: a sample rate of {fs:g} Hz ({origin}) is not that of a vibration "
            f"record, expected {RECORD_FS_MIN_HZ:g} to {RECORD_FS_MAX_HZ:g} Hz{hint}"
        )
    if fs_model / fs > MAX_UPSAMPLING:
        raise InputFileError(
            f"{source}: its sample rate of {fs:g} Hz ({origin}) is {fs_model / fs:.3g} times "
            f"below the model's {fs_model:g} Hz; it would be upsampled more than "
            f"{MAX_UPSAMPLING:g} times, and the model would read interpolated samples"
        )


def cut_windows(x: np.ndarray, window: int, hop: int) -> np.ndarray:
    """(samples, channels) -> (windows, window, channels); a tail shorter than a hop is dropped."""
    count = 1 + (x.shape[0] - window) // hop
    starts = np.arange(count) * hop
    return np.stack([x[s : s + window] for s in starts])


def predict_record(
    model: Model,
    signal: np.ndarray,
    fs: float,
    *,
    elevations_deg: Sequence[float] | np.ndarray = DEFAULT_ELEVATIONS_DEG,
    hop: int | None = None,
    source: str = "signal",
    fs_origin: str = "as given",
    speed_rpm: float | None = None,
    speed_source: str | None = None,
    allow_extrapolation: bool = False,
) -> Prediction:
    """Predict the axis error of a record and the pointing error it causes.

    Parameters
    ----------
    model : Model (a Predictor from a checkpoint, or a freshly trained model)
    signal : array (samples,) or (samples, channels)
        The record, channels in ``model.spec.channels`` order.
    fs : float
        Its sample rate (Hz).
    elevations_deg : list of float
        Elevations at which to give the azimuth and elevation errors.
    hop : int, optional
        Window step in samples at the model's rate; default half a window.
    source : str
        A description for messages.
    fs_origin : str
        How the sample rate was found (``"given by --fs"``), for messages.
    speed_rpm, speed_source : float and str, optional
        The record's shaft speed and where it came from (``"--rpm"``, ``"file"``): checked
        against the speeds the model learnt (:func:`check_speed`).
    allow_extrapolation : bool
        Predict at a speed outside the model's (the result then says it is out of
        distribution) instead of refusing.

    Raises
    ------
    InputFileError
        Non-finite samples, the wrong number of channels, a record shorter than one window, a
        sample rate outside RECORD_FS_MIN_HZ..RECORD_FS_MAX_HZ or more than MAX_UPSAMPLING
        times below the model's, or values so large that the features overflow.
    ConfigError
        Bad elevations or hop.
    """
    spec = model.spec
    x = np.asarray(signal, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] != len(spec.channels):
        raise InputFileError(
            f"{source}: the model reads {len(spec.channels)} channel(s) "
            f"({', '.join(spec.channels)}), got an array of shape {np.shape(signal)}"
        )
    if not np.isfinite(x).all():
        raise InputFileError(f"{source}: NaN/Inf values in the record; clean it first")
    if not (math.isfinite(fs) and fs > 0):
        raise ConfigError(f"{source}: the sample rate must be positive, got {fs}")
    check_record_rate(fs, model.spec.fs, source, fs_origin)
    speed_in_range, speed_warning = check_speed(model, speed_rpm, source, allow_extrapolation)
    elevations = np.asarray(list(elevations_deg), dtype=float)
    if elevations.size == 0:
        raise ConfigError("--elevation-deg: give at least one elevation")
    window = spec.window_samples
    hop = window // 2 if hop is None else int(hop)
    if hop < 1:
        raise ConfigError(f"hop: need at least 1 sample, got {hop}")

    warnings: list[str] = [] if speed_warning is None else [speed_warning]
    y, fs_done, w = resample(x, fs, spec.fs)
    if w:
        warnings.append(w)
    if y.shape[0] < window:
        raise InputFileError(
            f"{source}: {x.shape[0]} samples at {fs:g} Hz ({x.shape[0] / fs * 1e3:.3g} ms) are "
            f"{y.shape[0]} at the model's {spec.fs:g} Hz, shorter than one window of {window} "
            f"samples ({window / spec.fs * 1e3:.3g} ms)"
        )
    if fs < spec.fs:
        warnings.append(
            f"the record's sample rate {fs:g} Hz is below the model's {spec.fs:g} Hz: it holds "
            f"nothing above {fs / 2:g} Hz, where the model was trained with content"
        )
    windows = cut_windows(y, window, hop)
    with np.errstate(over="ignore", invalid="ignore"):
        inputs = build_inputs(windows, spec)
    if not (np.isfinite(y).all() and np.isfinite(inputs).all()):
        raise InputFileError(
            f"{source}: values up to {np.abs(x).max():.3g} are too large for the features "
            "(they overflow); is the record in m/s^2?"
        )
    per_window = model.predict_inputs(inputs)
    if not np.isfinite(per_window).all():
        raise InputFileError(f"{source}: the model's prediction is not a finite number")
    flagged, reasons = out_of_distribution(model, windows, inputs)
    if flagged.mean() > OOD_FRACTION:
        msg = (
            f"{int(flagged.sum())} of {flagged.size} window(s) lie outside the training "
            f"distribution ({'; '.join(reasons)}): the prediction is an extrapolation"
        )
        warnings.append(msg)

    axis_target = "total_arcsec" if "total_arcsec" in model.targets else model.targets[0]
    median = float(np.median(per_window[:, model.targets.index(axis_target)]))
    rows = pointing_rows(median, elevations)
    prediction = Prediction(
        source,
        float(fs),
        spec.fs,
        int(y.shape[0]),
        window,
        hop,
        per_window,
        tuple(model.targets),
        axis_target,
        rows,
        flagged,
        warnings,
        speed_rpm,
        speed_source if speed_rpm is not None else None,
        speed_in_range,
    )
    prediction.fault = record_fault(model, inputs)
    return prediction


def record_fault(model: Model, inputs: np.ndarray) -> dict | None:
    """The record's fault from the kind and width heads (antpoint.ml.kinds.record_fault):
    ``kind``, its ``probability`` (the mean over the windows), every kind's, and
    ``defect_width_mm`` for a spall; None for a model without the heads."""
    from antpoint.ml.kinds import fault_outputs
    from antpoint.ml.kinds import record_fault as of_windows

    outputs = fault_outputs(model, inputs)
    return None if outputs is None else of_windows(outputs)


def out_of_distribution(
    model: Model, windows: np.ndarray, inputs: np.ndarray
) -> tuple[np.ndarray, list[str]]:
    """Flag windows outside the training ranges; return (flags, reasons in words)."""
    norm = model.norm
    rms = window_rms(windows)  # (windows, channels)
    low = rms < norm.rms_min / RMS_TOLERANCE
    high = rms > norm.rms_max * RMS_TOLERANCE
    z = norm.standardise(inputs)  # (windows, frames, inputs)
    margin = np.maximum(Z_MARGIN, Z_MARGIN_OF_SPAN * (norm.z_max - norm.z_min))
    beyond = (z < norm.z_min - margin) | (z > norm.z_max + margin)
    z_flag = beyond.any(axis=(1, 2))
    flagged = low.any(axis=1) | high.any(axis=1) | z_flag
    reasons = []
    if low.any() or high.any():
        reasons.append(
            f"window RMS {rms.min():.3g}..{rms.max():.3g} against "
            f"{norm.rms_min.min():.3g}..{norm.rms_max.max():.3g} in training"
        )
    if z_flag.any():
        names = _input_names(model)
        worst = np.argsort(-beyond.sum(axis=(0, 1)))[:3]
        shown = ", ".join(names[i] for i in worst if beyond[..., i].any())
        reasons.append(f"inputs beyond the training range: {shown}")
    return flagged, reasons


def _input_names(model: Model) -> list[str]:
    from antpoint.signal.features import FEATURE_NAMES

    spec = model.spec
    per = (
        FEATURE_NAMES
        if spec.kind == "features"
        else [f"sample_{i}" for i in range(spec.frame_length)]
    )
    if len(spec.channels) == 1:
        return list(per)
    return [f"{c}:{n}" for c in spec.channels for n in per]


def pointing_rows(axis_error_arcsec: float, elevations_deg: np.ndarray) -> list[dict]:
    """dA (exact and first order) and dE at each elevation, for one axis error."""
    # A prediction may come out slightly negative near zero; the pointing error of an axis
    # error depends on its size, so the rows use |delta| (the sign is an artefact of regression).
    delta = abs(axis_error_arcsec)
    exact = delta_a_exact_arcsec(delta, elevations_deg)
    first = delta_a_first_order_arcsec(delta, elevations_deg)
    de = delta_e_arcsec(delta, elevations_deg)
    return [
        {
            "elevation_deg": float(e),
            "delta_a_arcsec": float(a),
            "delta_a_first_order_arcsec": float(f),
            "delta_e_arcsec": float(d),
        }
        for e, a, f, d in zip(elevations_deg, exact, first, de)
    ]
