"""Axis error and pointing error of a vibration record, from a trained model.

The record is resampled to the model's sample rate (``scipy.signal.resample_poly``, which
low-pass filters before decimating), cut into windows of the model's length (half-overlapping
by default), and every window is predicted. The axis error is reported as the median over the
windows with the 5th and 95th percentiles as its spread; the azimuth and elevation pointing
errors at the requested elevations follow from the median through :mod:`antpoint.physics.pointing`.

Is the record one the model can answer for? :mod:`antpoint.ml.ood`: every window is checked
by the detector the checkpoint carries (a distance to the training windows, a level test and a
test for windows buried in noise, thresholds with a measured false-alarm rate), the record is
out of distribution when more than a quarter of its windows are flagged by the first two or
more than 90 % are buried, and a record long enough to resolve its machine's lines (five shaft
turns) must show them in its envelope spectrum (:mod:`antpoint.ml.spectral_check`). The
predictions are still made; the
result says why they are an extrapolation. A checkpoint without the detector falls back to the
old box check on the training ranges, and says so.

The axis error is a magnitude: a prediction below zero is reported as zero. The 90 % interval
around the median comes from the checkpoint's split-conformal calibration
(:mod:`antpoint.ml.calibration`); it is calibrated for one window, the unit the model was
calibrated on, and given around the record's median.

A long record is predicted in blocks of :data:`BLOCK_WINDOWS` windows, so that the features of
all its windows never exist at once (60 s at 48 kHz stays within a few hundred MB).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

from antpoint.errors import ConfigError, InputFileError
from antpoint.limits import MAX_UPSAMPLING, RECORD_FS_MAX_HZ, RECORD_FS_MIN_HZ
from antpoint.ml.calibration import Calibration, axis_target, non_negative_targets
from antpoint.ml.inputs import InputSpec, build_inputs, frame_inputs
from antpoint.ml.ood import (
    NOISE_RECORD_FRACTION,
    RECORD_FRACTION,
    WindowVerdict,
    check_windows,
    describe,
    level_blind,
    model_features,
    noise_warning,
    record_out_of_distribution,
)
from antpoint.ml.predictor import Model, predict_with_heads
from antpoint.ml.spectral_check import (
    SPEED_MARGIN,
    SpectralVerdict,
    spectral_check,
    spectral_minimum_s,
)
from antpoint.physics.pointing import (
    delta_a_exact_arcsec,
    delta_a_first_order_arcsec,
    delta_e_arcsec,
)
from antpoint.signal.features import extract_features
from antpoint.signal.units import MODEL_UNIT, UNIT_FACTORS, to_model_units

if TYPE_CHECKING:
    from antpoint.ml.kinds import FaultOutputs

DEFAULT_ELEVATIONS_DEG = (10.0, 30.0, 60.0)
#: The box check of checkpoints without a detector: the old record rule (5 % of the windows).
BOX_RECORD_FRACTION = 0.05
#: A trained speed range wider than this ratio (a domain-randomised spec's) makes the spectral
#: check without --rpm loose: CWRU 105 passes the `paper-robust` model's (docs/trust.md).
WIDE_SPEED_RATIO = 1.1
#: Windows featurised, checked and predicted at a time.
BLOCK_WINDOWS = 2048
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
    per_window: np.ndarray  # (windows, targets), arcsec; magnitudes clipped at zero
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
    #: The unit the record was given in and where that came from (antpoint.signal.units).
    units: str = MODEL_UNIT
    units_source: str = "default"
    #: The window detector's verdict, the spectral check's (None: not run) and why not.
    window_verdict: WindowVerdict | None = None
    spectral: SpectralVerdict | None = None
    spectral_skipped: str | None = None
    #: The calibrated interval of the axis error's median, None without a calibration.
    interval: tuple[float, float] | None = None
    calibration: dict | None = None
    window_false_alarm: float | None = None
    #: The fault's kind (and a spall's width) from the kind heads (:func:`record_fault`), or
    #: None for a model without them.
    fault: dict | None = None
    #: The noise test's window false-alarm rate (None without the test).
    noise_false_alarm: float | None = None

    @property
    def axis_error(self) -> np.ndarray:
        return self.per_window[:, self.targets.index(self.axis_target)]

    def summary(self) -> dict[str, object]:
        a = self.axis_error
        return {
            "median": float(np.median(a)),
            "p05": float(np.percentile(a, 5)),
            "p95": float(np.percentile(a, 95)),
            "interval_90": None if self.interval is None else list(self.interval),
        }

    @property
    def record_flagged(self) -> bool:
        """The window detector's record rule (more than a quarter of the windows)."""
        if self.window_verdict is not None and self.window_verdict.method == "box":
            return bool(self.flagged.mean() > BOX_RECORD_FRACTION)
        noise = None if self.window_verdict is None else self.window_verdict.noise
        return record_out_of_distribution(self.flagged, noise)

    @property
    def in_distribution(self) -> bool:
        spectral_ok = self.spectral is None or self.spectral.consistent
        return not self.record_flagged and spectral_ok and self.speed_in_range is not False

    def reasons(self) -> list[str]:
        """Why the record is out of distribution, in words (empty when it is not)."""
        out = []
        if self.record_flagged and self.window_verdict is not None:
            out.extend(describe(self.window_verdict))
        if self.spectral is not None and not self.spectral.consistent and self.spectral.reason:
            out.append(self.spectral.reason)
        if self.speed_in_range is False:
            out.append("the shaft speed lies outside the speeds the model was trained at")
        return out

    def as_dict(self) -> dict:
        per_target = {
            t: {
                "median": float(np.median(self.per_window[:, j])),
                "p05": float(np.percentile(self.per_window[:, j], 5)),
                "p95": float(np.percentile(self.per_window[:, j], 95)),
            }
            for j, t in enumerate(self.targets)
        }
        verdict = self.window_verdict
        detector = {
            "method": verdict.method if verdict is not None else None,
            "window_false_alarm": self.window_false_alarm,
            "record_rule": (
                f"more than {BOX_RECORD_FRACTION:.0%} of the windows flagged"
                if verdict is not None and verdict.method == "box"
                else f"more than {RECORD_FRACTION * 100:g} % of the windows flagged"
                + (
                    ""
                    if verdict is None or verdict.noise is None
                    else f", or more than {NOISE_RECORD_FRACTION * 100:g} % buried in noise"
                )
            ),
            "windows_unlike_training": _count(verdict.unlike if verdict else None),
            "windows_at_unseen_level": _count(verdict.level if verdict else None),
            "windows_buried_in_noise": _count(verdict.noise if verdict else None),
            "noise_false_alarm": self.noise_false_alarm,
            "spectral_check": (
                {"run": True, **self.spectral.as_dict()}
                if self.spectral is not None
                else {"run": False, "reason": self.spectral_skipped}
            ),
        }
        return {
            "source": self.source,
            "units": self.units,
            "units_source": self.units_source,
            "units_factor_to_m_s2": UNIT_FACTORS[self.units],
            "axis_error_arcsec": self.summary(),
            "axis_error_target": self.axis_target,
            "calibration": self.calibration,
            "targets": per_target,
            "rows": self.rows,
            "windows": int(self.per_window.shape[0]),
            "window_samples": self.window_samples,
            "hop_samples": self.hop,
            "fs_in_hz": self.fs_in,
            "fs_model_hz": self.fs_model,
            "out_of_distribution_windows": int(self.flagged.sum()),
            "in_distribution": self.in_distribution,
            "out_of_distribution_reasons": self.reasons(),
            "out_of_distribution": detector,
            "speed_rpm": self.speed_rpm,
            "speed_source": self.speed_source,
            "speed_checked": self.speed_in_range is not None,
            "speed_in_range": self.speed_in_range,
            **({} if self.fault is None else {"fault": self.fault}),
            "warnings": list(self.warnings),
        }


def _count(flags: np.ndarray | None) -> int | None:
    return None if flags is None else int(flags.sum())


def resample(x: np.ndarray, fs_in: float, fs_out: float) -> tuple[np.ndarray, float, str | None]:
    """Resample the first axis from ``fs_in`` to ``fs_out``; return (y, fs achieved, warning).
    scipy is imported only when the rates differ (it costs a second to import)."""
    if math.isclose(fs_in, fs_out, rel_tol=1e-9):
        return x, fs_out, None
    from scipy.signal import resample_poly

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


def check_speed(
    model: Model, speed_rpm: float | None, source: str, allow_extrapolation: bool = False
) -> tuple[bool | None, str | None]:
    """The record's speed against the speeds the model learnt (its checkpoint's
    ``machine.speed_rpm_range``, widened by :data:`SPEED_MARGIN`).

    Returns (in range: True/False, or None when it could not be checked; a warning or None).
    Raises ConfigError for a speed outside the range unless ``allow_extrapolation``.
    """
    machine = model_machine(model)
    known = machine.get("speed_rpm_range")
    if speed_rpm is None:
        low, high = known if known else (0.0, 0.0)
        wide = low > 0 and high / low > WIDE_SPEED_RATIO
        return None, (
            "the record's shaft speed was not checked against the model's "
            f"{_range_text(known)}: give it with --rpm"
            + (
                " (over so wide a range of speeds the spectral check alone may take another "
                "machine's lines for this one's: docs/trust.md)"
                if wide
                else ""
            )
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


def model_machine(model: Model) -> dict:
    """The machine a model learnt: a checkpoint's header, or a freshly trained model's meta."""
    machine = getattr(model, "machine", None)
    if machine is None:
        machine = (getattr(model, "meta", None) or {}).get("machine")
    return dict(machine or {})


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


def n_windows(n_samples: int, window: int, hop: int) -> int:
    return 1 + (n_samples - window) // hop


def cut_windows(
    x: np.ndarray, window: int, hop: int, start: int = 0, stop: int | None = None
) -> np.ndarray:
    """(samples, channels) -> (windows, window, channels); a tail shorter than a hop is dropped.
    ``start``/``stop`` pick windows start..stop-1 (all by default)."""
    count = n_windows(x.shape[0], window, hop)
    stop = count if stop is None else min(stop, count)
    view = np.lib.stride_tricks.sliding_window_view(x, window, axis=0)[::hop]
    return np.ascontiguousarray(np.moveaxis(view[start:stop], -1, 1))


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
    units: str = MODEL_UNIT,
    units_source: str = "default",
    kind: str | None = None,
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
    units, units_source : str
        The unit of ``signal`` (``"m/s2"`` or ``"g"``, :mod:`antpoint.signal.units`) and where
        it came from; a record in g is converted to the model's m/s^2.
    kind : str, optional
        The fault's kind where the user knows it (``inner``, ``outer`` or ``wear``): the axis
        error and its interval are then that kind's expert's alone (a model trained with
        experts), whatever the kind head reads; :func:`check_kind`.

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
    check_kind(model, kind)
    speed_in_range, speed_warning = check_speed(model, speed_rpm, source, allow_extrapolation)
    elevations = np.asarray(list(elevations_deg), dtype=float)
    if elevations.size == 0:
        raise ConfigError("--elevation-deg: give at least one elevation")
    window = spec.window_samples
    hop = window // 2 if hop is None else int(hop)
    if hop < 1:
        raise ConfigError(f"hop: need at least 1 sample, got {hop}")

    if units not in UNIT_FACTORS:
        raise ConfigError(f"units {units!r}: expected one of {', '.join(UNIT_FACTORS)}")
    warnings: list[str] = [] if speed_warning is None else [speed_warning]
    x = to_model_units(x, units)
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
    cal = Calibration.from_model(model)
    expert = None
    if kind is not None:  # the expert's own interval (check_kind: the model has it)
        experts = model.experts
        assert experts is not None
        expert = experts.experts[kind]
        cal = expert.calibration
    per_window, verdict, quantiles, faults = _predict_blocks(
        model, y, window, hop, source, x, cal, kind
    )
    clip = non_negative_targets(model)
    per_window = np.where(clip, np.maximum(per_window, 0.0), per_window)

    machine = model_machine(model)
    ood = getattr(model, "extensions", {}).get("ood") or {}
    spectral = spectral_check(y, spec.fs, machine, speed_rpm, ood.get("shaft_line"))
    skipped = None
    if spectral is None:
        minimum = spectral_minimum_s(machine, speed_rpm)
        skipped = (
            "the model does not record its machine's bearing and speeds"
            if minimum is None
            else f"the record ({y.shape[0] / spec.fs:.3g} s) is shorter than the {minimum:.3g} s "
            f"(five shaft turns) that resolve its machine's lines"
        )
    if verdict.method != "box" and level_blind(model):
        warnings.append(
            "the model's out-of-distribution level test cannot see the level (a --log-rms "
            "model trained before antpoint fixed that test): a record in the wrong unit may "
            "pass it; retrain the model, or give --units"
        )
    if verdict.method == "box":
        warnings.append(
            "the model carries no out-of-distribution detector (a checkpoint from before it): "
            "the record was checked against the training ranges of RMS and features only, whose "
            "false-alarm rate was never measured; retrain the model for the measured detector"
        )

    target = axis_target(model)
    j = model.targets.index(target)
    median = float(np.median(per_window[:, j]))
    interval = None
    cal_info = None
    if cal is not None and cal.target == target:
        q = None if quantiles is None else float(np.median(quantiles))
        low, high = cal.interval(median, q)
        interval = (float(low), float(high))
        cal_info = {
            "method": "localized split conformal" if q is not None else "split conformal",
            "level": cal.level,
            "n_calibration": int(cal.n.sum()),
            "half_width_arcsec": None if q is None else q,
            "calibrated_for": f"one window of {window} samples; the record's interval is its "
            "median plus and minus the median of its windows' half-widths"
            + ("" if kind is None else f"; the {kind} expert's, on its subsets' cases"),
        }
    elif expert is not None:
        why = (
            "its subsets held too few calibration cases for a 90 % interval"
            if expert.fitted_interval
            else "a checkpoint from before it; retrain the model for it"
        )
        warnings.append(
            f"the {kind} expert carries no calibrated interval of its own ({why}): "
            "interval_90 is null"
        )
    elif ood:  # trained with the calibration step, which found too few cases to calibrate
        warnings.append(
            "the model carries no calibrated interval: its training set held too few "
            "calibration cases for a 90 % interval; interval_90 is null (train on a larger "
            "dataset for it)"
        )
    else:
        warnings.append(
            "the model carries no calibrated interval (a checkpoint from before it): "
            "interval_90 is null; retrain the model for it"
        )
    rows = pointing_rows(median, elevations, interval)
    result = Prediction(
        source,
        float(fs),
        spec.fs,
        int(y.shape[0]),
        window,
        hop,
        per_window,
        tuple(model.targets),
        target,
        rows,
        verdict.flagged,
        warnings,
        speed_rpm,
        speed_source if speed_rpm is not None else None,
        speed_in_range,
        units,
        units_source,
        verdict,
        spectral,
        skipped,
        interval,
        cal_info,
        ood.get("window_false_alarm"),
        noise_false_alarm=ood.get("noise_false_alarm"),
    )
    buried = noise_warning(verdict)
    if buried is not None:
        warnings.append(buried)
    reasons = result.reasons()
    if result.record_flagged or (spectral is not None and not spectral.consistent):
        warnings.append(
            "the record lies outside the training distribution ("
            + "; ".join(reasons)
            + "): the prediction is an extrapolation"
        )
    if faults is not None:
        from antpoint.ml.kinds import record_fault

        result.fault = {**record_fault(faults), "kind_given": kind}
        doubt = kind_doubt(result.fault, kind)
        if doubt is not None:
            warnings.append(doubt)
    return result


#: Below this mean probability of the given kind, predict says the kind head reads the record
#: otherwise.
KIND_DOUBT = 0.05


def check_kind(model: Model, kind: str | None) -> None:
    """A ConfigError unless ``kind`` is None or a kind the model has an expert for."""
    if kind is None:
        return
    experts = model.experts
    if experts is None:
        raise ConfigError(
            f"--kind {kind}: the model has no per-kind experts (train it with --experts); its "
            "one network answers for every kind"
        )
    if kind not in experts.experts:
        have = ", ".join(experts.experts)
        raise ConfigError(f"--kind {kind!r}: the model has experts for {have}")


def kind_doubt(fault: dict, kind: str | None) -> str | None:
    """A warning where the kind head gives the user's ``kind`` under :data:`KIND_DOUBT`."""
    if kind is None:
        return None
    p = float(fault["probabilities"].get(kind, 0.0))
    if p >= KIND_DOUBT:
        return None
    return (
        f"--kind {kind}: the kind head gives it {p:.2g} and reads the record as {fault['kind']} "
        f"({fault['probability']:.2g}); the axis error is the {kind} expert's all the same"
    )


def _predict_blocks(
    model: Model,
    y: np.ndarray,
    window: int,
    hop: int,
    source: str,
    x: np.ndarray,
    cal: Calibration | None,
    kind: str | None = None,
) -> tuple[np.ndarray, WindowVerdict, np.ndarray | None, FaultOutputs | None]:
    """Predict and check the windows of ``y`` in blocks of BLOCK_WINDOWS; with their
    localized interval half-widths where the calibration has them, and their fault's kind
    and width where the model has those heads."""
    from threadpoolctl import threadpool_limits

    from antpoint.ml.kinds import concatenate_outputs, fault_outputs

    count = n_windows(y.shape[0], window, hop)
    preds, verdicts, quantiles, faults = [], [], [], []
    # The matrices are small: one BLAS thread. Several spin against each other and against
    # other processes, and made the network and the distances three times slower on a busy
    # two-core machine.
    with threadpool_limits(limits=1, user_api="blas"):
        for start in range(0, count, BLOCK_WINDOWS):
            stop = min(count, start + BLOCK_WINDOWS)
            windows = cut_windows(y, window, hop, start, stop)
            with np.errstate(over="ignore", invalid="ignore"):
                inputs = window_inputs(model.spec, y, windows, hop, start, stop)
            if not (np.isfinite(windows).all() and np.isfinite(inputs).all()):
                raise InputFileError(
                    f"{source}: values up to {np.abs(x).max():.3g} are too large for the "
                    "features (they overflow); is the record in m/s^2?"
                )
            # The network once for every head
            out, raw = predict_with_heads(model, inputs, kind=kind, windows=windows)
            if not np.isfinite(out).all():
                raise InputFileError(f"{source}: the model's prediction is not a finite number")
            preds.append(out)
            faults.append(fault_outputs(model, inputs, raw))
            features = model_features(model, windows, inputs)
            verdicts.append(check_windows(model, windows, inputs, features))
            q = None if cal is None else cal.local_quantiles(features)
            if q is not None:
                quantiles.append(q)
    return (
        np.concatenate(preds),
        _merge(verdicts),
        np.concatenate(quantiles) if quantiles else None,
        concatenate_outputs(faults),
    )


def window_inputs(
    spec: InputSpec, y: np.ndarray, windows: np.ndarray, hop: int, start: int, stop: int
) -> np.ndarray:
    """The network's inputs for windows start..stop-1 of ``y``: what
    :func:`antpoint.ml.inputs.build_inputs` gives for ``windows``, computed once per frame of
    the record where the window step is a whole number of frame steps (half-overlapping
    windows share half their frames), on each channel's contiguous samples."""
    if spec.kind != "features" or hop % spec.hop:
        return build_inputs(windows, spec)
    step = hop // spec.hop
    first, last = start * hop, (stop - 1) * hop + spec.window_samples
    segment = np.ascontiguousarray(y[first:last].T)  # (channels, samples)
    features = extract_features(segment, spec.fs, spec.frame_length, spec.hop, spec.feature_set)
    frames = frame_inputs(features, spec)
    index = np.arange(stop - start)[:, None] * step + np.arange(spec.n_frames)[None, :]
    steps = frames[:, index, :]  # (channels, windows, frames, 10)
    return np.moveaxis(steps, 0, 2).reshape(stop - start, spec.n_frames, -1).astype(np.float32)


def _merge(parts: list[WindowVerdict]) -> WindowVerdict:
    if len(parts) == 1:
        return parts[0]

    def cat(name: str) -> np.ndarray | None:
        values = [getattr(p, name) for p in parts]
        return None if values[0] is None else np.concatenate(values)

    reasons = list(dict.fromkeys(r for p in parts for r in p.reasons))
    flagged = cat("flagged")
    assert flagged is not None
    return WindowVerdict(
        flagged,
        reasons,
        parts[0].method,
        cat("unlike"),
        cat("level"),
        cat("level_offset"),
        cat("noise"),
    )


def pointing_rows(
    axis_error_arcsec: float,
    elevations_deg: np.ndarray,
    interval: tuple[float, float] | None = None,
) -> list[dict]:
    """dA (exact and first order) and dE at each elevation, for one axis error; with the axis
    error's interval, each row carries the interval of dA and dE it gives."""
    # The pointing error depends on the axis error's size (a magnitude, never negative).
    delta = abs(axis_error_arcsec)
    exact = delta_a_exact_arcsec(delta, elevations_deg)
    first = delta_a_first_order_arcsec(delta, elevations_deg)
    de = delta_e_arcsec(delta, elevations_deg)
    rows: list[dict[str, object]] = [
        {
            "elevation_deg": float(e),
            "delta_a_arcsec": float(a),
            "delta_a_first_order_arcsec": float(f),
            "delta_e_arcsec": float(d),
        }
        for e, a, f, d in zip(elevations_deg, exact, first, de)
    ]
    if interval is not None:
        ends = [abs(v) for v in interval]
        a_ends = [delta_a_exact_arcsec(v, elevations_deg) for v in ends]
        e_ends = [delta_e_arcsec(v, elevations_deg) for v in ends]
        for i, row in enumerate(rows):
            a_pair = sorted(float(a[i]) for a in a_ends)
            e_pair = sorted(float(d[i]) for d in e_ends)
            row["delta_a_arcsec_interval_90"] = a_pair
            row["delta_e_arcsec_interval_90"] = e_pair
    return rows
