"""Is a record one the model learnt from? A window detector with a measured false-alarm rate,
and the record rule.

Window detector (``extensions.ood`` of the checkpoint, fitted at the end of training)
-----------------------------------------------------------------------------------
Each window of the model's length becomes a summary of its frames' ten features per channel
(``ap10-v1`` or ``ap10-v2``): the RMS as log10, the kurtosis, crest and impulse factors and the
fifth ratio (the shape or the DC factor) as logs (they are ratios with heavy tails), the rest
as they are; of each, the mean, the largest and the smallest value over the frames. Two tests
use it:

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

The spectral check of a whole record against the model's machine is
:mod:`antpoint.ml.spectral_check`.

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

#: ``extensions.ood`` version written. Version 3: a ``--log-rms`` model's summaries read its
#: frame RMS. Versions 1 and 2 read the logarithm its inputs hold as if it were the RMS, and
#: took its logarithm again: every frame under 1 m/s^2 had the same level, so their level test
#: (and the calibration's neighbours, fitted beside it) could not see the level. Such a
#: checkpoint is still read as it was fitted (:func:`level_blind`), with a warning. Version 1
#: has no noise test.
OOD_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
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
# Windows scored at a time: the distance matrices stay a few tens of MB.
_BLOCK = 1024
# kurtosis, crest, impulse, and shape factor (ap10-v1) or DC factor (ap10-v2): positive ratios
_LOG_FEATURES = (1, 3, 4, 5)
_TINY = 1e-12


# ------------------------------------------------------------------------- window summaries


def frame_features(
    windows: np.ndarray,
    spec: InputSpec,
    inputs: np.ndarray | None = None,
    *,
    blind: bool = False,
):
    """(n, frames, channels, 10) features of the windows' frames; the model's own inputs are
    reused where it reads the features (a ``--log-rms`` model's RMS turned back from its
    logarithm). ``blind``: leave that logarithm as the RMS, as the summaries of a checkpoint
    of :func:`level_blind` were fitted."""
    n, c = windows.shape[0], windows.shape[2]
    if inputs is not None and spec.kind == "features":
        f = np.array(inputs, dtype=float).reshape(n, -1, c, N_FEATURES)  # a copy
        if spec.log_rms and not blind:
            f[..., 0] = 10.0 ** f[..., 0]
        return f
    f = extract_features(
        np.moveaxis(windows, 2, 1), spec.fs, spec.frame_length, spec.hop, spec.feature_set
    )
    return np.moveaxis(f, 1, 2)


def level_blind(model: Any) -> bool:
    """Whether the model's detector and calibration were fitted on summaries without the
    level: a ``--log-rms`` model whose ``extensions.ood`` is version 1 or 2 (OOD_VERSION)."""
    ext = (getattr(model, "extensions", None) or {}).get("ood") or {}
    return bool(model.spec.log_rms) and ext.get("version") in (1, 2)


def model_features(model: Any, windows: np.ndarray, inputs: np.ndarray | None = None):
    """:func:`frame_features` as the model's detector and calibration were fitted on them."""
    return frame_features(windows, model.spec, inputs, blind=level_blind(model))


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
            noise = ext.get("noise_threshold_flatness")  # absent in version 1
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
        f"flatter than {WINDOW_QUANTILE * 100:g} % of the training windows'): the vibration is "
        "buried there"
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
        features = model_features(model, windows, inputs)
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
    from antpoint.signal.features import feature_names

    per = (
        feature_names(spec.feature_set)
        if spec.kind == "features"
        else [f"sample_{i}" for i in range(spec.frame_length)]
    )
    if len(spec.channels) == 1:
        return list(per)
    return [f"{c}:{n}" for c in spec.channels for n in per]
