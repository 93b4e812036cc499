"""Is a record one the model learnt from? A window detector with a measured false-alarm rate,
the record rule, and a spectral check of the whole record against the model's machine.

Window detector (``extensions.ood`` of the checkpoint, fitted at the end of training)
-----------------------------------------------------------------------------------
Each window of the model's length becomes a summary of its frames' ten ``ap10-v1`` features
per channel: the RMS as log10, the kurtosis, crest, impulse and shape factors as logs (they are
ratios with heavy tails), the rest as they are; of each, the mean, the largest and the smallest
value over the frames. Two tests use it:

1. **Unlike any training window.** The distance from the window's standardised summary to its
   :data:`K_NEIGHBOURS`-th nearest neighbour among a reference sample of the training windows
   (at most :data:`MAX_REFERENCE` of the windows the network was fitted on). Another machine,
   noise, a fault the model never saw, land far from every training window.
2. **At a level its kind never had.** Every feature but the level is a ratio and does not change
   when the record is multiplied by a constant; a record in g read as m/s^2 looks like a
   training window 9.8 times quieter. So the window's scale-free part (the nine ratio features,
   the spread of the level over the frames, the level of each channel against the first)
   finds its :data:`LEVEL_NEIGHBOURS` nearest training windows, and the window's level (mean
   log10 RMS over frames and channels) must lie within the range of theirs; the score is how
   many decades it lies outside.

3. **Buried in noise.** The spectral flatness of the window (:func:`spectral_flatness`: the
   geometric over the arithmetic mean of its power spectrum, the smallest over its channels) is
   near 0.56 for white noise and far lower for a machine's vibration, whose power lies in lines
   and resonance bands. A window flatter than the training windows ever were is mostly noise: a
   quiet stretch of a record whose noise is set by louder parts of it. Its features then describe
   the noise, and the network's answer for it says little. The record rule counts this test
   on its own, with a higher share (below). Checkpoints from before it (``extensions.ood``
   version 1) run the first two tests.

Each threshold is a quantile of its score over held-out windows of the training split (the
validation and calibration parts: the network's weights were not fitted on them, the test split
is never used): :data:`WINDOW_QUANTILE` for the first and third tests, :data:`LEVEL_QUANTILE`
for the second, so about 1.25 % of windows like the training ones are flagged by the first two
(a window is flagged when either flags it) and 0.25 % by the third. The false-alarm rates
stored with the thresholds (of the first two tests together, and of the third) are measured
out of sample: thresholds set on one half of the held-out windows, counted on the other, both
ways round.

Record rule
-----------
A record is out of distribution when more than :data:`RECORD_FRACTION` of its windows are
flagged by the first two tests (a single-window record: when its window is), or more than
:data:`NOISE_RECORD_FRACTION` are buried in noise. A long record of the model's machine may
hold a few odd windows; a record of another machine, or in the wrong unit, has most of its
windows flagged (``benches/bench_ood.py`` measures both). Buried windows get the higher share
because a record of an intermittent fault has quiet stretches: noise set by its strikes buries
them (a third of the windows of an inner race record 20 dB under its whole power, up to eight
of nine in a 100 ms one), and its median is still right; a record buried in nearly every
window is noise. Between the two shares :func:`noise_warning` warns.

Spectral check (records of at least :data:`MIN_REVOLUTIONS` shaft turns)
-------------------------------------------------------------------------
A 20 ms window cannot resolve a 5 Hz shaft line; a record of a few turns can. The record's
envelope spectrum (the squared envelope of each channel, normalised and summed) must show the
model's machine: its strongest lines must be the shaft's or the bearing's lines
(:func:`antpoint.physics.frequencies.fault_frequencies` of the checkpoint's bearing, at the
record's speed or the trained speeds, with the slip the training drew); see
:func:`spectral_check`.

Without ``extensions.ood`` (a checkpoint from before the detector) the old box check is used:
window RMS and standardised inputs against the training extremes (:func:`box_check`), with a
warning that its rates were never measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antpoint.ml.inputs import InputSpec, window_rms
from antpoint.signal.features import N_FEATURES, extract_features

#: ``extensions.ood`` version written; version 1 (without the noise test) still loads.
OOD_VERSION = 2
READABLE_VERSIONS = (1, 2)
K_NEIGHBOURS = 5
LEVEL_NEIGHBOURS = 20
MAX_REFERENCE = 4000
#: Each test's threshold: this quantile of its score on held-out training windows (the level
#: test's score has a long tail of windows whose kind does not fix their level: a stricter
#: quantile there would set its threshold on the tail and miss a factor of 9.8).
WINDOW_QUANTILE = 0.9975
LEVEL_QUANTILE = 0.99
#: A record is out of distribution when more than this share of its windows is flagged by the
#: first two tests, or more than NOISE_RECORD_FRACTION is buried in noise (the third).
RECORD_FRACTION = 0.25
NOISE_RECORD_FRACTION = 0.9
#: The spectral check needs this many turns of the slowest trained shaft speed.
MIN_REVOLUTIONS = 5.0
# Windows scored at a time: the distance matrices stay a few tens of MB.
_BLOCK = 1024
_LOG_FEATURES = (1, 3, 4, 5)  # kurtosis, crest, impulse, shape factor: positive ratios
_TINY = 1e-12


# ------------------------------------------------------------------------- window summaries


def frame_features(windows: np.ndarray, spec: InputSpec, inputs: np.ndarray | None = None):
    """(n, frames, channels, 10) features of the windows' frames; the model's own inputs are
    reused where it reads the features."""
    n, c = windows.shape[0], windows.shape[2]
    if inputs is not None and spec.kind == "features":
        return np.asarray(inputs, dtype=float).reshape(n, -1, c, N_FEATURES)
    f = extract_features(np.moveaxis(windows, 2, 1), spec.fs, spec.frame_length, spec.hop)
    return np.moveaxis(f, 1, 2)


def spectral_flatness(windows: np.ndarray) -> np.ndarray:
    """(n,) the flatness of each window (n, samples, channels): the geometric over the
    arithmetic mean of its periodogram (the mean removed, the DC bin left out), the smallest
    over its channels. White noise gives exp(-0.5772) = 0.56 on average (each bin's power is
    exponentially distributed); a silent channel counts as 0, not as noise."""
    x = np.asarray(windows, dtype=float)
    x = x - x.mean(axis=1, keepdims=True)
    power = np.abs(np.fft.rfft(x, axis=1)[:, 1:, :]) ** 2
    mean = power.mean(axis=1)
    with np.errstate(divide="ignore"):
        geometric = np.exp(np.log(power).mean(axis=1))
    flat = np.divide(geometric, mean, out=np.zeros_like(mean), where=mean > 0)
    return flat.min(axis=1)


def summaries(features: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(joint summary, scale-free summary, level) of each window, from its frame features."""
    g = np.array(features, dtype=float)
    g[..., 0] = np.log10(np.maximum(g[..., 0], _TINY))
    for j in _LOG_FEATURES:
        g[..., j] = np.log(np.maximum(g[..., j], _TINY))
    n = g.shape[0]
    joint = np.concatenate([g.mean(1), g.max(1), g.min(1)], axis=-1).reshape(n, -1)
    level_ch = g[..., 0].mean(axis=1)  # (n, channels): mean log10 RMS over the frames
    ratio = g[..., 1:]
    free = np.concatenate(
        [
            ratio.mean(1).reshape(n, -1),
            ratio.std(1).reshape(n, -1),
            g[..., 0].std(axis=1),
            level_ch[:, 1:] - level_ch[:, :1],
        ],
        axis=1,
    )
    return joint, free, level_ch.mean(axis=1)


# ----------------------------------------------------------------------------- the detector


@dataclass
class WindowVerdict:
    """Per-window flags and the reasons in words."""

    flagged: np.ndarray  # (windows,) bool: by the tests the record rule counts
    reasons: list[str]
    method: str  # "knn+level+flatness", "knn+level" (version 1) or "box"
    unlike: np.ndarray | None = None
    level: np.ndarray | None = None
    level_offset: np.ndarray | None = None
    #: Buried in noise (test 3): kept out of ``flagged``, the record rule counts it with a
    #: share of its own (:func:`record_out_of_distribution`). None where it did not run.
    noise: np.ndarray | None = None


@dataclass
class WindowDetector:
    """The statistics of :mod:`antpoint.ml.ood` as a checkpoint stores them."""

    joint_mean: np.ndarray
    joint_scale: np.ndarray
    joint_reference: np.ndarray  # (reference, d) standardised, float32
    free_mean: np.ndarray
    free_scale: np.ndarray
    free_reference: np.ndarray
    level_reference: np.ndarray  # (reference,) log10 m/s^2
    joint_threshold: float
    level_threshold: float
    #: The noise test's flatness threshold; None for a version-1 checkpoint (no such test).
    noise_threshold: float | None = None
    info: dict[str, Any] = field(default_factory=dict)

    ARRAYS = (
        "joint_mean",
        "joint_scale",
        "joint_reference",
        "free_mean",
        "free_scale",
        "free_reference",
        "level_reference",
    )

    def scores(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(joint distance, level score in decades, signed level offset in decades)."""
        joint, free, level = summaries(features)
        out = [np.empty(len(level)) for _ in range(3)]
        for s in range(0, len(level), _BLOCK):
            e = s + _BLOCK
            zj = ((joint[s:e] - self.joint_mean) / self.joint_scale).astype(np.float32)
            out[0][s:e] = _kth_distance(zj, self.joint_reference, K_NEIGHBOURS)
            zf = ((free[s:e] - self.free_mean) / self.free_scale).astype(np.float32)
            nb = _nearest(zf, self.free_reference, LEVEL_NEIGHBOURS)
            levels = self.level_reference[nb]
            lo, hi = levels.min(axis=1), levels.max(axis=1)
            out[1][s:e] = np.maximum(0.0, np.maximum(level[s:e] - hi, lo - level[s:e]))
            out[2][s:e] = level[s:e] - np.median(levels, axis=1)
        return out[0], out[1], out[2]

    @property
    def method(self) -> str:
        return "knn+level" if self.noise_threshold is None else "knn+level+flatness"

    def verdict(self, features: np.ndarray, windows: np.ndarray) -> WindowVerdict:
        """The three tests on the windows (n, samples, channels) and their frame features."""
        joint, level, offset = self.scores(features)
        unlike, at_level = joint > self.joint_threshold, level > self.level_threshold
        noise = None
        if self.noise_threshold is not None:
            noise = spectral_flatness(windows) > self.noise_threshold
        return WindowVerdict(unlike | at_level, [], self.method, unlike, at_level, offset, noise)

    def to_extension(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        header = {
            "version": OOD_VERSION,
            "method": self.method,
            "k_neighbours": K_NEIGHBOURS,
            "level_neighbours": LEVEL_NEIGHBOURS,
            "joint_threshold": float(self.joint_threshold),
            "level_threshold_decades": float(self.level_threshold),
            "noise_threshold_flatness": (
                None if self.noise_threshold is None else float(self.noise_threshold)
            ),
            "window_quantile": WINDOW_QUANTILE,
            "level_quantile": LEVEL_QUANTILE,
            "record_fraction": RECORD_FRACTION,
            **self.info,
        }
        arrays = {f"ood/{k}": np.asarray(getattr(self, k)) for k in self.ARRAYS}
        return header, arrays

    @classmethod
    def from_model(cls, model: Any) -> WindowDetector | None:
        """The detector a model carries, or None (a checkpoint from before it)."""
        ext = (getattr(model, "extensions", None) or {}).get("ood")
        arrays = getattr(model, "arrays", None) or {}
        if not ext or ext.get("version") not in READABLE_VERSIONS:
            return None
        try:
            values = {k: np.asarray(arrays[f"ood/{k}"]) for k in cls.ARRAYS}
            info = {k: v for k, v in ext.items()}
            noise = ext.get("noise_threshold_flatness") if ext["version"] >= 2 else None
            return cls(
                **values,
                joint_threshold=float(ext["joint_threshold"]),
                level_threshold=float(ext["level_threshold_decades"]),
                noise_threshold=None if noise is None else float(noise),
                info=info,
            )
        except (KeyError, TypeError, ValueError):
            return None


def _distances2(z: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Squared distances (rows of z, rows of ref), float32, in place of one matrix."""
    d2 = z @ ref.T
    d2 *= -2.0
    d2 += (z * z).sum(1)[:, None]
    d2 += (ref * ref).sum(1)[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _kth_distance(z: np.ndarray, ref: np.ndarray, k: int) -> np.ndarray:
    k = min(k, ref.shape[0])
    d2 = _distances2(z, ref)
    return np.sqrt(np.partition(d2, k - 1, axis=1)[:, k - 1].astype(float))


def _nearest(z: np.ndarray, ref: np.ndarray, k: int) -> np.ndarray:
    k = min(k, ref.shape[0])
    d2 = _distances2(z, ref)
    if k == ref.shape[0]:
        return np.broadcast_to(np.arange(k), (z.shape[0], k))
    return np.argpartition(d2, k - 1, axis=1)[:, :k]


def fit_detector(
    reference_features: np.ndarray,
    heldout_features: np.ndarray,
    seed: int = 0,
    heldout_flatness: np.ndarray | None = None,
) -> WindowDetector:
    """Fit the detector: reference summaries from the windows the network was fitted on (at
    most :data:`MAX_REFERENCE`, drawn at random), thresholds and the false-alarm rate from the
    held-out training windows (their :func:`spectral_flatness` for the noise test; without
    it, a detector of the first two tests)."""
    rng = np.random.default_rng([seed, 0x00D])
    n = reference_features.shape[0]
    pick = np.sort(rng.permutation(n)[:MAX_REFERENCE]) if n > MAX_REFERENCE else np.arange(n)
    joint, free, level = summaries(reference_features[pick])

    def standardise(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mean = a.mean(axis=0)
        scale = a.std(axis=0)
        scale = np.where(scale > 1e-9, scale, 1.0)
        return mean, scale, ((a - mean) / scale).astype(np.float32)

    jm, js, jr = standardise(joint)
    fm, fs_, fr = standardise(free)
    det = WindowDetector(jm, js, jr, fm, fs_, fr, level.astype(float), math.inf, math.inf)
    j_score, l_score, _ = det.scores(heldout_features)
    det.joint_threshold = _quantile(j_score)
    det.level_threshold = _quantile(l_score, LEVEL_QUANTILE)
    if heldout_flatness is not None:
        det.noise_threshold = _quantile(np.asarray(heldout_flatness, dtype=float))
    det.info = {
        "n_reference": int(len(pick)),
        "n_heldout": int(len(j_score)),
        # Tests 1 and 2 together; the noise test's rate apart (the record rule counts it with
        # a share of its own).
        "window_false_alarm": _cross_rate(
            [(j_score, WINDOW_QUANTILE), (l_score, LEVEL_QUANTILE)], rng
        ),
    }
    if heldout_flatness is not None:
        det.info["noise_false_alarm"] = _cross_rate(
            [(np.asarray(heldout_flatness, dtype=float), WINDOW_QUANTILE)], rng
        )
    return det


def _quantile(scores: np.ndarray, q: float = WINDOW_QUANTILE) -> float:
    if scores.size == 0:
        return math.inf
    return float(np.quantile(scores, q, method="higher"))


def _cross_rate(tests: list[tuple[np.ndarray, float]], rng: np.random.Generator) -> float | None:
    """The share of held-out windows flagged by any of the tests (score, quantile), with
    thresholds set on the other half of the windows, both ways."""
    n = tests[0][0].size
    if n < 4:
        return None
    order = rng.permutation(n)
    halves = order[: n // 2], order[n // 2 :]
    rates = []
    for a, b in (halves, halves[::-1]):
        flagged = np.zeros(b.size, dtype=bool)
        for score, q in tests:
            flagged |= score[b] > _quantile(score[a], q)
        rates.append(float(flagged.mean()))
    return float(np.mean(rates))


# ------------------------------------------------------------------------------ the verdict


def record_out_of_distribution(flagged: np.ndarray, noise: np.ndarray | None = None) -> bool:
    """The record rule: more than :data:`RECORD_FRACTION` of the windows flagged, or more than
    :data:`NOISE_RECORD_FRACTION` buried in noise."""
    return bool(flagged.size and flagged.mean() > RECORD_FRACTION) or _mostly_buried(noise)


def _buried_share(noise: np.ndarray | None) -> float:
    return float(noise.mean()) if noise is not None and noise.size else 0.0


def _mostly_buried(noise: np.ndarray | None) -> bool:
    return _buried_share(noise) > NOISE_RECORD_FRACTION


def _buried_text(noise: np.ndarray) -> str:
    return (
        f"{int(noise.sum())} of {noise.size} window(s) are mostly noise (their spectrum is "
        "flatter than 99.75 % of the training windows'): the vibration is buried there"
    )


def check_windows(
    model: Any, windows: np.ndarray, inputs: np.ndarray, features: np.ndarray | None = None
) -> WindowVerdict:
    """Flag windows (n, samples, channels) unlike the training windows, with the reasons."""
    det = WindowDetector.from_model(model)
    if det is None:
        flagged, reasons = box_check(model, windows, inputs)
        return WindowVerdict(flagged, reasons, "box")
    if features is None:
        features = frame_features(windows, model.spec, inputs)
    return det.verdict(features, windows)


def describe(verdict: WindowVerdict) -> list[str]:
    """The reasons for the flagged windows, in words."""
    if verdict.method == "box":
        return verdict.reasons
    out = []
    n = verdict.flagged.size
    assert verdict.unlike is not None and verdict.level is not None
    assert verdict.level_offset is not None
    if verdict.unlike.any():
        out.append(
            f"{int(verdict.unlike.sum())} of {n} window(s) are unlike every training window "
            "(another machine, noise, or a fault the model never saw)"
        )
    if verdict.level.any():
        offset = float(np.median(verdict.level_offset[verdict.level]))
        factor = 10.0 ** abs(offset)
        way = "above" if offset > 0 else "below"
        hint = ""
        if 5.0 < factor < 20.0:
            hint = (
                "; a factor near 9.8 is a unit: is the record in g (--units g)?"
                if offset < 0
                else "; a factor near 9.8 is a unit: is the record in m/s^2 given as g?"
            )
        out.append(
            f"{int(verdict.level.sum())} of {n} window(s) lie at a level that training windows "
            f"like them never had (about {factor:.3g} times {way} it{hint})"
        )
    if verdict.noise is not None and _mostly_buried(verdict.noise):
        out.append(_buried_text(verdict.noise))
    return out


def noise_warning(verdict: WindowVerdict) -> str | None:
    """The warning for a record with more than :data:`RECORD_FRACTION` of its windows buried
    in noise but not more than :data:`NOISE_RECORD_FRACTION` (beyond that the record rule
    says it), or None.

    In 100 ms inner race records with noise 20 dB below the whole record, a third of the
    windows are buried and off 2.6 times more than the others, yet the record's median is
    right (R² 0.97), and records with the warning had medians no worse than records without
    it (docs/trust.md). So it warns about the windows, not about the record's answer."""
    share = _buried_share(verdict.noise)
    if verdict.noise is None or not RECORD_FRACTION < share <= NOISE_RECORD_FRACTION:
        return None
    return _buried_text(verdict.noise) + (
        ", and those windows' answers say little (docs/trust.md, windows buried in noise)"
    )


# ------------------------------------------------------------------------- box (no detector)

# A window RMS this factor outside the training range is not a level the model has seen.
RMS_TOLERANCE = 1.25
# Margin beyond the training extremes of each standardised input: a quarter of the training
# span, at least one standard deviation.
Z_MARGIN_OF_SPAN = 0.25
Z_MARGIN = 1.0


def box_check(model: Any, windows: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The check of checkpoints without ``extensions.ood``: window RMS and standardised inputs
    against the training extremes widened by a margin. Its false-alarm rate is not measured."""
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
        names = input_names(model.spec)
        worst = np.argsort(-beyond.sum(axis=(0, 1)))[:3]
        shown = ", ".join(names[i] for i in worst if beyond[..., i].any())
        reasons.append(f"inputs beyond the training range: {shown}")
    return flagged, reasons


def input_names(spec: InputSpec) -> list[str]:
    from antpoint.signal.features import FEATURE_NAMES

    per = (
        FEATURE_NAMES
        if spec.kind == "features"
        else [f"sample_{i}" for i in range(spec.frame_length)]
    )
    if len(spec.channels) == 1:
        return list(per)
    return [f"{c}:{n}" for c in spec.channels for n in per]


# --------------------------------------------------------------------------- spectral check

#: A line of the envelope spectrum: a local maximum this far (dB) above the running median.
LINE_DB = 15.0
#: Cage slip allowed for the lines that follow the cage (the training draws 0-2 %).
SLIP_MAX = 0.03
#: Shaft speeds this fraction beyond the trained range still count (as ``check_speed``).
SPEED_MARGIN = 0.02
#: Orders of each fundamental that may be the record's strongest line.
MAX_ORDER = 4
#: The inner-race orders whose shaft sidebands (the load zone modulates them) may be strongest.
MAX_SIDEBAND_ORDER = 2
#: The record's shaft line may be this many times below the unbalance's before it is flagged.
SHAFT_LINE_MARGIN = 3.0
#: Without the record's speed its lines are tried at speeds this fraction apart over the
#: trained range: each speed's lines are widened by half a percent (as for a given speed),
#: so the steps leave no gap.
SPEED_STEP = 0.005
_GIVEN_SPEED_TOLERANCE = 0.005
_FLOOR_HZ = 8.0  # half-width of the running median that sets the floor (Hz)
_MAX_LINE_ORDER = 10.0  # the spectrum is searched up to this many times the highest fundamental


@dataclass
class SpectralVerdict:
    """What the spectral check found: whether the record's lines are its machine's."""

    consistent: bool
    reason: str | None
    lines_hz: list[float]  # the strongest envelope lines, strongest first
    explained: list[str | None]  # what each is, or None
    fundamentals_hz: dict[str, list[float]]  # the machine's lines searched, low..high
    resolution_hz: float
    #: The record's 1x shaft line over the one the healthy machine's unbalance alone gives
    #: (the largest over the channels); None where the checkpoint has no reference.
    shaft_line_ratio: float | None = None
    #: A shaft speed at which the lines are the machine's: the given one, or the lowest of the
    #: trained range that explains them (not an estimate of the record's speed: over a wide
    #: range several may); None where none does.
    speed_rpm: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "consistent": self.consistent,
            "reason": self.reason,
            "lines_hz": self.lines_hz,
            "lines_are": self.explained,
            "machine_lines_hz": self.fundamentals_hz,
            "resolution_hz": self.resolution_hz,
            "shaft_line_ratio": self.shaft_line_ratio,
        }


def spectral_minimum_s(machine: dict[str, Any], speed_rpm: float | None = None) -> float | None:
    """The shortest record the spectral check takes: :data:`MIN_REVOLUTIONS` turns of the
    slowest speed (the record's, or the slowest trained); None when the machine is unknown."""
    speeds = machine.get("speed_rpm_range") if machine else None
    if not machine or not machine.get("bearing") or not speeds:
        return None
    slowest = speed_rpm if speed_rpm else min(speeds)
    return MIN_REVOLUTIONS * 60.0 / slowest if slowest > 0 else None


def _nominal(machine: dict[str, Any], rpm: float):
    from antpoint.physics.frequencies import fault_frequencies

    b = machine["bearing"]
    return fault_frequencies(
        int(b["n_balls"]),
        float(b["ball_diameter_mm"]),
        float(b["pitch_diameter_mm"]),
        rpm,
        float(b.get("contact_angle_deg", 0.0)),
    )


def _fundamentals(machine: dict[str, Any], speed_rpm: float | None) -> dict[str, tuple]:
    """Each fundamental line as (low, high, mean) Hz over the speeds and slips allowed."""
    b = machine["bearing"]
    if speed_rpm:
        tol = _GIVEN_SPEED_TOLERANCE
        lo_rpm, hi_rpm = speed_rpm * (1 - tol), speed_rpm * (1 + tol)
    else:
        low, high = machine["speed_rpm_range"]
        lo_rpm, hi_rpm = low * (1 - SPEED_MARGIN), high * (1 + SPEED_MARGIN)
    out: dict[str, list[float]] = {}
    for rpm in (lo_rpm, hi_rpm):
        f = _nominal(machine, rpm)
        for slip in (0.0, SLIP_MAX):
            cage = f.ftf * (1 - slip)
            values = {
                "shaft": f.shaft,
                "ftf": cage,
                "bpfo": int(b["n_balls"]) * cage,
                "bpfi": int(b["n_balls"]) * (f.shaft - cage),
                "2bsf": 2 * f.bsf * (1 - slip),
            }
            for k, v in values.items():
                out.setdefault(k, []).append(v)
    return {k: (min(v), max(v), float(np.mean(v))) for k, v in out.items()}


def _trial_speeds(machine: dict[str, Any], speed_rpm: float | None) -> list[float]:
    """The given speed, or speeds :data:`SPEED_STEP` apart over the trained range and its
    margin: one speed must explain a record's lines (a real record turns at one speed)."""
    if speed_rpm:
        return [float(speed_rpm)]
    low, high = machine["speed_rpm_range"]
    # Each trial speed's lines reach half a percent either side: the first and last stop that
    # far inside the range, so that no line beyond it counts.
    lo = low * (1 - SPEED_MARGIN) / (1 - _GIVEN_SPEED_TOLERANCE)
    hi = high * (1 + SPEED_MARGIN) / (1 + _GIVEN_SPEED_TOLERANCE)
    if hi <= lo:
        return [float(np.sqrt(lo * hi))]
    steps = max(1, math.ceil(math.log(hi / lo) / math.log(1 + SPEED_STEP)))
    return [float(lo * (hi / lo) ** (i / steps)) for i in range(steps + 1)]


def _candidates(fund: dict[str, tuple]) -> list[tuple[str, float, float, bool]]:
    """(name, low, high, fundamental) of every line that may be a record's strongest: each
    fundamental's orders 1-MAX_ORDER, the first two inner-race orders with a shaft sideband on
    either side, twice the ball spin with a cage sideband."""
    out = []
    s_lo, s_hi, _ = fund["shaft"]
    f_lo, f_hi, _ = fund["ftf"]
    for name, (lo, hi, _mid) in fund.items():
        for k in range(1, MAX_ORDER + 1):
            label = name if k == 1 else f"{k}x{name}"
            out.append((label, k * lo, k * hi, k == 1))
            if name == "bpfi" and k <= MAX_SIDEBAND_ORDER:
                out.append((f"{label}-shaft", k * lo - s_hi, k * hi - s_lo, False))
                out.append((f"{label}+shaft", k * lo + s_lo, k * hi + s_hi, False))
            if name == "2bsf" and k == 1:
                out.append((f"{label}-ftf", lo - f_hi, hi - f_lo, False))
                out.append((f"{label}+ftf", lo + f_lo, hi + f_hi, False))
    return out


def envelope_lines(
    y: np.ndarray, fs: float, f_max: float, seconds: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """(line frequencies strongest first, their dB over the floor, resolution) of the channels'
    summed, normalised squared-envelope spectra; averaged over segments of ``seconds``."""
    x = np.asarray(y, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    seg = min(n, max(16, int(round(seconds * fs))))
    hop = seg  # segments side by side (Bartlett): half the transforms of an overlap
    starts = range(0, n - seg + 1, hop)
    window = np.hanning(seg)
    freqs = np.fft.rfftfreq(seg, 1.0 / fs)
    keep = (freqs > 0) & (freqs <= f_max)
    total = np.zeros(int(keep.sum()))
    h = np.zeros(seg)
    h[0] = 1.0
    h[1 : (seg + 1) // 2] = 2.0
    if seg % 2 == 0:
        h[seg // 2] = 1.0
    for c in range(x.shape[1]):
        spec = np.zeros_like(total)
        for s in starts:
            part = x[s : s + seg, c] - x[s : s + seg, c].mean()
            env = np.abs(np.fft.ifft(np.fft.fft(part) * h)) ** 2
            p = np.abs(np.fft.rfft((env - env.mean()) * window)) ** 2
            spec += p[keep]
        if spec.sum() > 0:
            total += spec / spec.sum()
    f = freqs[keep]
    res = fs / seg
    half = max(3, int(round(_FLOOR_HZ / res)))
    padded = np.pad(total, half, mode="reflect")
    floor = np.median(np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        db = 10.0 * np.log10(np.where(floor > 0, total / floor, 0.0))
    peak = np.zeros(total.size, dtype=bool)
    peak[1:-1] = (total[1:-1] >= total[:-2]) & (total[1:-1] > total[2:])
    idx = np.flatnonzero(peak & (db >= LINE_DB))
    idx = idx[np.argsort(-total[idx])]
    return f[idx], db[idx], res


def spectral_check(
    y: np.ndarray,
    fs: float,
    machine: dict[str, Any],
    speed_rpm: float | None = None,
    shaft_line: dict[str, Any] | None = None,
) -> SpectralVerdict | None:
    """Whether the envelope lines of a record (samples, channels) at ``fs`` are those of the
    model's machine; None when the record is too short (:func:`spectral_minimum_s`) or the
    machine unknown.

    The rule: the record's envelope spectrum must hold (1) a line at one of the machine's
    fundamentals (the shaft, the cage, BPFO, BPFI or twice the ball spin), and (2) its strongest
    line must be the machine's: a fundamental's order 1-:data:`MAX_ORDER`, one of the first
    :data:`MAX_SIDEBAND_ORDER` inner-race orders with a shaft sideband, or twice the ball spin
    with a cage sideband. A line is a local maximum :data:`LINE_DB` over the running median; the
    machine's lines are widened by the speed margin and the cage slip, and by a bin.
    """
    minimum = spectral_minimum_s(machine, speed_rpm)
    if minimum is None or y.shape[0] / fs < minimum * (1 - 1e-9):
        return None
    fund = _fundamentals(machine, speed_rpm)  # over every speed allowed: for the words
    f_max = min(fs / 2.5, _MAX_LINE_ORDER * max(v[1] for v in fund.values()))
    lines, _db, res = envelope_lines(y, fs, f_max, 2 * minimum)
    tol = 1.5 * res

    def what(cands, f: float, fundamental_only: bool = False) -> str | None:
        for name, lo, hi, is_fund in cands:
            if (is_fund or not fundamental_only) and lo - tol <= f <= hi + tol:
                return name
        return None

    shown = {k: [round(v[0], 4), round(v[1], 4)] for k, v in fund.items()}
    top = [float(f) for f in lines[:5]]
    if lines.size == 0:
        reason = (
            f"its envelope spectrum shows no line {LINE_DB:g} dB over its floor, where every "
            "record of the model's machine shows its shaft or ball-pass lines"
        )
        return SpectralVerdict(False, reason, top, [None] * len(top), shown, res, None)
    # The three rules at one speed: a line of another machine may pass for an order of this
    # one at some speed of a wide trained range, and a fundamental at another. The first speed
    # that passes all three is the verdict's; else the first that passes rules 1 and 2 says why
    # it fails the third.
    weak: SpectralVerdict | None = None
    for rpm in _trial_speeds(machine, speed_rpm):
        at = _fundamentals(machine, rpm)
        bands = np.array([(lo, hi) for lo, hi, _ in at.values()])
        has_fund = (lines[:, None] >= bands[:, 0] - tol) & (lines[:, None] <= bands[:, 1] + tol)
        cands = _candidates(at)
        if not (has_fund.any() and what(cands, top[0])):
            continue
        explained = [what(cands, f) for f in top]
        ratio = _shaft_ratio(y, fs, at, shaft_line)
        if ratio is None or ratio >= 1.0 / SHAFT_LINE_MARGIN:
            return SpectralVerdict(True, None, top, explained, shown, res, ratio, rpm)
        if weak is None:
            reason = (
                f"its {at['shaft'][2]:.3g} Hz shaft line is {1 / ratio:.3g} times weaker "
                "than the machine's unbalance alone makes it"
                + (
                    ": a record in g read as m/s^2 is 9.8 times too small (--units g)"
                    if 5.0 < 1 / ratio < 20.0
                    else ""
                )
            )
            weak = SpectralVerdict(False, reason, top, explained, shown, res, ratio, rpm)
    if weak is not None:
        return weak

    cands = _candidates(fund)
    explained = [what(cands, f) for f in top]
    has_fundamental = any(what(cands, float(f), True) for f in lines)
    ratio = _shaft_ratio(y, fs, fund, shaft_line)
    nominal = _nominal(machine, speed_rpm or float(np.mean(machine["speed_rpm_range"])))
    machine_text = (
        f"shaft {nominal.shaft:.3g} Hz, BPFO {nominal.bpfo:.3g} Hz, BPFI {nominal.bpfi:.3g} Hz"
    )
    strongest = ", ".join(f"{f:.4g}" for f in top[:3])
    if explained[0] is None:
        reason = (
            f"its strongest envelope lines ({strongest} Hz) are not the lines of the model's "
            f"machine ({machine_text})"
        )
    elif not has_fundamental:
        reason = (
            f"its envelope spectrum holds none of the model's machine's fundamental lines "
            f"({machine_text}); its strongest lines are at {strongest} Hz"
        )
    else:
        speeds = _trial_speeds(machine, None)
        reason = (
            f"its lines are the model's machine's only at different shaft speeds: no one speed "
            f"from {speeds[0]:.4g} to {speeds[-1]:.4g} r/min makes its strongest line "
            f"({top[0]:.4g} Hz) and a fundamental line both the machine's (give --rpm)"
        )
    return SpectralVerdict(False, reason, top, explained, shown, res, ratio)


def line_amplitude(x: np.ndarray, fs: float, f_lo: float, f_hi: float) -> np.ndarray:
    """Amplitude (peak, the signal's unit) of the strongest line in [f_lo, f_hi] of each
    channel of ``x`` (samples, channels): Hann window, amplitude-corrected."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    w = np.hanning(n)
    spec = np.abs(np.fft.rfft((x - x.mean(axis=0)) * w[:, None], axis=0)) * 2.0 / w.sum()
    f = np.fft.rfftfreq(n, 1.0 / fs)
    res = fs / n
    band = (f >= f_lo - res) & (f <= f_hi + res)
    return spec[band].max(axis=0) if band.any() else np.zeros(x.shape[1])


def _shaft_ratio(
    y: np.ndarray, fs: float, fund: dict[str, tuple], shaft_line: dict[str, Any] | None
) -> float | None:
    if not shaft_line:
        return None
    ref = np.asarray(shaft_line.get("amplitude_m_s2") or [], dtype=float)
    if ref.size != (y.shape[1] if y.ndim == 2 else 1) or not (ref > 0).all():
        return None
    lo, hi, _ = fund["shaft"]
    amp = line_amplitude(y, fs, lo, hi)
    # The unbalance force grows with the square of the speed: the reference is at the slowest
    # trained speed, the record may turn up to the margin slower.
    slowest = float(shaft_line["speed_rpm"]) * (1 - SPEED_MARGIN)
    scale = (slowest / float(shaft_line["speed_rpm"])) ** 2
    return float(np.max(amp / (ref * scale)))


def shaft_line_reference(machine: dict[str, Any], channels, fs: float) -> dict[str, Any] | None:
    """The 1x shaft line amplitude (m/s^2, per channel) of the healthy machine at its slowest
    trained speed: :data:`MIN_REVOLUTIONS` turns simulated from the checkpoint's config, no
    fault, no wear, no noise. None where the machine or a channel is unknown."""
    from antpoint.physics.dofs import DOF_NAMES
    from antpoint.physics.simulate import simulate

    config = machine.get("config") if machine else None
    speeds = machine.get("speed_rpm_range") if machine else None
    if not config or not speeds or not all(c in DOF_NAMES for c in channels):
        return None
    rpm = float(min(speeds))
    seconds = MIN_REVOLUTIONS * 60.0 / rpm
    cfg = {
        **config,
        "faults": [],
        "wear": {**config.get("wear", {}), "hours": 0.0},
        "operation": {**config["operation"], "speed_rpm": rpm},
        "simulation": {**config["simulation"], "duration": seconds, "fs": fs},
    }
    result = simulate(cfg, threads=1)
    acc = result.acceleration[:, [DOF_NAMES.index(c) for c in channels]]
    shaft = rpm / 60.0
    amp = line_amplitude(acc, fs, shaft * 0.99, shaft * 1.01)
    return {
        "speed_rpm": rpm,
        "seconds": seconds,
        "channels": list(channels),
        "amplitude_m_s2": [float(a) for a in amp],
        "how": "healthy machine simulated from the checkpoint's config: no fault, no wear, "
        "no noise",
    }
