"""The spectral check of a whole record (at least :data:`MIN_REVOLUTIONS` shaft turns)
against the model's machine.

A 20 ms window cannot resolve a 5 Hz shaft line; a record of a few turns can. The record's
envelope spectrum (the squared envelope of each channel, normalised and summed) must show the
model's machine: its strongest lines must be the shaft's or the bearing's lines
(:func:`antpoint.physics.frequencies.fault_frequencies` of the checkpoint's bearing, at the
record's speed or at one speed of the trained range, with the slip the training drew), and its
shaft line must carry the machine's unbalance; see :func:`spectral_check`. The window tests
and the record rule are :mod:`antpoint.ml.ood`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The spectral check needs this many turns of the slowest trained shaft speed.
MIN_REVOLUTIONS = 5.0

#: A line of the envelope spectrum: a local maximum this far (dB) above the running median.
LINE_DB = 15.0
#: Cage slip allowed for the lines that follow the cage (`paper` draws 0-2 %; `paper-robust`
#: draws 0-4 %, and its held-out records pass: docs/trust.md).
SLIP_MAX = 0.03
#: Shaft speeds this fraction beyond the trained range still count, here and in predict's
#: ``check_speed``: the cage slip alone moves the fault lines 1-2 %.
SPEED_MARGIN = 0.02
#: Orders of each fundamental that may be the record's strongest line.
MAX_ORDER = 4
#: The inner-race orders whose shaft sidebands (the load zone modulates them) may be strongest.
MAX_SIDEBAND_ORDER = 2
#: The record's shaft line may be this many times below the weakest trained unbalance's
#: before it is flagged (held-out records of `paper-robust` reach 1.14 of it, docs/trust.md).
SHAFT_LINE_MARGIN = 2.0
_V1_SHAFT_LINE_MARGIN = 3.0  # the margin of a version-1 reference (the config's unbalance)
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
    #: The record's 1x shaft line over the weakest the trained machines' unbalance gives at
    #: the verdict's speed (the largest over the channels); None where the checkpoint has no
    #: reference, or no speed explains the lines.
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
    spectrum = functools.cache(lambda: amplitude_spectrum(y, fs))  # one FFT for every speed
    for rpm in _trial_speeds(machine, speed_rpm):
        at = _fundamentals(machine, rpm)
        cands = _candidates(at)
        if not (what(cands, top[0]) and any(what(cands, float(f), True) for f in lines)):
            continue
        explained = [what(cands, f) for f in top]
        ratio = _shaft_ratio(spectrum, at, shaft_line, rpm)
        if ratio is None or ratio >= 1.0 / SHAFT_LINE_MARGIN:
            return SpectralVerdict(True, None, top, explained, shown, res, ratio, rpm)
        if weak is None:
            line = f"its {at['shaft'][2]:.3g} Hz shaft line"
            if ratio > 0:
                reason = (
                    f"{line} is {1 / ratio:.3g} times weaker than the weakest unbalance the "
                    f"model learnt gives at {rpm:.4g} r/min"
                )
                if 1 / ratio < 20.0:
                    reason += ": a record in g read as m/s^2 is 9.8 times too small (--units g)"
            else:
                reason = f"{line} is missing, where every machine the model learnt has one"
            weak = SpectralVerdict(False, reason, top, explained, shown, res, ratio, rpm)
    if weak is not None:
        return weak

    cands = _candidates(fund)
    explained = [what(cands, f) for f in top]
    has_fundamental = any(what(cands, float(f), True) for f in lines)
    ratio = _shaft_ratio(spectrum, fund, shaft_line, speed_rpm)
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


def amplitude_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies, per-channel amplitude spectrum) of ``x`` (samples, channels): peak
    amplitude in the signal's unit, Hann window, amplitude-corrected."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    w = np.hanning(n)
    spec = np.abs(np.fft.rfft((x - x.mean(axis=0)) * w[:, None], axis=0)) * 2.0 / w.sum()
    return np.fft.rfftfreq(n, 1.0 / fs), spec


def band_peak(spectrum: tuple[np.ndarray, np.ndarray], f_lo: float, f_hi: float) -> np.ndarray:
    """The strongest line in [f_lo, f_hi] (widened by a bin) of each channel of an
    :func:`amplitude_spectrum`."""
    f, spec = spectrum
    res = f[1] - f[0] if f.size > 1 else 0.0
    band = (f >= f_lo - res) & (f <= f_hi + res)
    return spec[band].max(axis=0) if band.any() else np.zeros(spec.shape[1])


def line_amplitude(x: np.ndarray, fs: float, f_lo: float, f_hi: float) -> np.ndarray:
    """Amplitude (peak, the signal's unit) of the strongest line in [f_lo, f_hi] of each
    channel of ``x`` (samples, channels)."""
    return band_peak(amplitude_spectrum(x, fs), f_lo, f_hi)


def _shaft_ratio(
    spectrum: Callable[[], tuple[np.ndarray, np.ndarray]],
    fund: dict[str, tuple],
    shaft_line: dict[str, Any] | None,
    rpm: float | None,
) -> float | None:
    """The record's 1x line (from its :func:`amplitude_spectrum`, computed on first need) over
    the weakest the trained machines give at ``rpm`` (the largest over the channels); None
    without a reference or a speed to read it at."""
    if not shaft_line:
        return None
    if "speeds_rpm" in shaft_line:
        if rpm is None:
            return None
        weakest = _weakest_line(shaft_line, rpm)
    else:
        # A checkpoint from before the two-speed reference holds the config's own unbalance
        # at the slowest speed, read with the speed squared and flagged under a third of it:
        # scaled so, the present margin keeps that threshold.
        nominal = np.asarray(shaft_line.get("amplitude_m_s2") or [], dtype=float)
        slowest = float(shaft_line["speed_rpm"]) * (1 - SPEED_MARGIN)
        scale = (slowest / float(shaft_line["speed_rpm"])) ** 2
        weakest = nominal * scale * SHAFT_LINE_MARGIN / _V1_SHAFT_LINE_MARGIN
    lo, hi, _ = fund["shaft"]
    amplitude = band_peak(spectrum(), lo, hi)
    if weakest.size != amplitude.size or not (weakest > 0).all():
        return None
    return float(np.max(amplitude / weakest))


def _weakest_line(shaft_line: dict[str, Any], rpm: float) -> np.ndarray:
    """The weakest trained 1x line per channel at ``rpm``: a power law of the speed through
    the two simulated speeds (the unbalance force grows with the speed squared, and the
    acceleration of a stiff support with it squared again), held at the ends."""
    s0, s1 = (float(v) for v in shaft_line["speeds_rpm"])
    a0, a1 = (np.asarray(a, dtype=float) for a in shaft_line["weakest_m_s2"])
    if s1 <= s0 or not ((a0 > 0).all() and (a1 > 0).all()):
        return a0
    x = math.log(min(max(rpm, s0), s1) / s0) / math.log(s1 / s0)
    return a0 * (a1 / a0) ** x


#: At most this many drawn configuration keys are spanned by the shaft line's reference
#: (every corner of their ranges is simulated); a spec that draws more gets no reference.
MAX_REFERENCE_KEYS = 6


def shaft_line_reference(machine: dict[str, Any], channels, fs: float) -> dict[str, Any] | None:
    """The weakest 1x shaft line (m/s^2, per channel) the healthy machines of the training
    give, at the slowest and the fastest speed the check accepts (the trained range widened by
    :data:`SPEED_MARGIN`): :data:`MIN_REVOLUTIONS` turns simulated from the checkpoint's
    config at every corner of the configuration ranges its spec drew (the unbalance, say),
    no fault, no wear, no noise. None where the machine or a channel is unknown, or the spec
    draws more than :data:`MAX_REFERENCE_KEYS` configuration keys."""
    import itertools

    from antpoint.dataset.chunk import case_config
    from antpoint.physics.dofs import DOF_NAMES
    from antpoint.physics.simulate import simulate

    config = machine.get("config") if machine else None
    speeds = machine.get("speed_rpm_range") if machine else None
    if not config or not speeds or not all(c in DOF_NAMES for c in channels):
        return None
    ranges = {k: v for k, v in (machine.get("config_ranges") or {}).items() if v[1] > v[0]}
    if len(ranges) > MAX_REFERENCE_KEYS:
        return None
    cols = [DOF_NAMES.index(c) for c in channels]
    edges = (float(min(speeds)) * (1 - SPEED_MARGIN), float(max(speeds)) * (1 + SPEED_MARGIN))
    corners = list(itertools.product(*ranges.values()))
    weakest = []
    for rpm in edges:
        seconds = MIN_REVOLUTIONS * 60.0 / rpm
        amps = []
        for corner in corners:
            # A healthy case, as a dataset build sets up a drawn one (derived values, such as
            # a drawn ball's stiffness, follow).
            drawn = {**dict(zip(ranges, corner)), "operation.speed_rpm": rpm}
            cfg = case_config(config, "none", drawn)
            cfg["simulation"] = {**cfg["simulation"], "duration": seconds, "fs": fs}
            acc = simulate(cfg, threads=1).acceleration[:, cols]
            amps.append(line_amplitude(acc, fs, rpm / 60.0 * 0.99, rpm / 60.0 * 1.01))
        weakest.append([float(a) for a in np.min(amps, axis=0)])
    nominal = _weakest_line({"speeds_rpm": edges, "weakest_m_s2": weakest}, min(speeds))
    return {
        "speeds_rpm": list(edges),
        "weakest_m_s2": weakest,
        "spans": {k: list(v) for k, v in ranges.items()},
        "channels": list(channels),
        # The version-1 reading (before the two speeds): the slowest trained speed's line.
        "speed_rpm": float(min(speeds)),
        "amplitude_m_s2": [float(a) for a in nominal],
        "how": "healthy machine simulated from the checkpoint's config at the corners of its "
        "drawn configuration ranges: no fault, no wear, no noise",
    }
