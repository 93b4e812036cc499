"""What a maintenance report says, as data: the record, the model, the envelope diagnosis, the
predicted axis error and the pointing error over elevation, how far to trust them, and what it
means in plain words. :func:`build_report` gathers it; :mod:`antpoint.report.html` renders it
(``antpoint report --json`` prints this same content).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antpoint import __version__
from antpoint.physics.frequencies import fault_frequencies
from antpoint.physics.pointing import MAX_ELEVATION_DEG
from antpoint.signal.units import to_model_units

#: The envelope analysis needs this much record to resolve 1 Hz (the fault lines and sidebands).
ENVELOPE_MIN_SECONDS = 1.0

#: The channel whose envelope the report analyses, when the model reads it: the vertical
#: accelerometer on the measured bearing's outer race, nearest the load zone.
PREFERRED_ENVELOPE_CHANNEL = "left_outer_y"


def line_label(line: str | None) -> str:
    """How a fault line is named to a reader: a ball fault shows at twice BSF."""
    return "2×BSF" if line == "bsf" else str(line).upper()


def fault_finding(verdict: str | None) -> str:
    """The envelope verdict as a phrase: "no bearing fault line", "an outer fault line"."""
    if verdict in (None, "none"):
        return "no bearing fault line"
    return f"{'an' if verdict[0] in 'aeiou' else 'a'} {verdict} fault line"


@dataclass
class Record:
    """A vibration record in the model's channel order, with where it came from."""

    source: str
    signal: np.ndarray  # (samples, channels), in ``units``
    fs: float
    fs_source: str
    channels: tuple[str, ...]
    columns: dict[str, str]  # model channel -> the record's column or channel name
    units: str  # of ``signal``: "m/s2" or "g" (antpoint.signal.units)
    units_source: str
    speed_rpm: float
    speed_source: str


@dataclass
class Report:
    """The report's content (:meth:`as_dict`, the JSON) and its figures (PNG bytes)."""

    content: dict[str, Any]
    figures: dict[str, bytes] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return self.content


def build_report(
    model: Any,
    model_summary: dict[str, Any],
    record: Record,
    *,
    elevations_deg: np.ndarray,
    budget_arcsec: float | None = None,
    bearing: dict[str, Any] | None = None,
    bearing_name: str | None = None,
    envelope_channel: str | None = None,
    allow_extrapolation: bool = False,
    figures: bool = True,
    kind: str | None = None,
) -> Report:
    """Analyse ``record`` with ``model`` and gather what the report shows.

    ``bearing`` (geometry keys of :mod:`antpoint.physics.bearings`) defaults to the bearing the
    model learnt. The envelope runs on ``envelope_channel`` (default
    :data:`PREFERRED_ENVELOPE_CHANNEL` when the model reads it, else its first channel).
    ``kind``, the fault's kind where the user knows it, takes that kind's expert's axis error
    (:func:`antpoint.ml.predict.predict_record`).
    """
    predicted = _predict(model, record, elevations_deg, allow_extrapolation, kind)
    geometry = bearing or (model_summary.get("bearing") or {})
    channel = envelope_channel or (
        PREFERRED_ENVELOPE_CHANNEL
        if PREFERRED_ENVELOPE_CHANNEL in record.channels
        else record.channels[0]
    )
    diagnosis, envelope_report = _diagnose(record, channel, geometry, bearing_name)
    rows = predicted["rows"]
    envelope_kind = None
    if kind is None and diagnosis.get("verdict") in ENVELOPE_KINDS:
        envelope_kind = _envelope_kind(model, record, elevations_deg, diagnosis["verdict"])
    assessment = _assess(predicted, diagnosis, rows, budget_arcsec, envelope_kind)
    content = {
        "title": "Elevation bearing maintenance report",
        "generated_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "antpoint_version": __version__,
        "record": {
            "file": record.source,
            "channels": [
                {"channel": c, "column": record.columns.get(c, c)} for c in record.channels
            ],
            "samples": int(record.signal.shape[0]),
            "duration_s": record.signal.shape[0] / record.fs,
            "fs_hz": record.fs,
            "fs_source": record.fs_source,
            "units": record.units,
            "units_source": record.units_source,
            "speed_rpm": record.speed_rpm,
            "speed_source": record.speed_source,
        },
        "model": model_summary,
        "diagnosis": diagnosis,
        "prediction": predicted,
        "envelope_kind": envelope_kind,
        "pointing": {"budget_arcsec": budget_arcsec, "rows": rows},
        "assessment": assessment,
    }
    report = Report(content)
    if figures:
        from antpoint.report.figures import figure_png

        if envelope_report is not None:
            from antpoint.signal.plotting import envelope_figure

            title = f"{channel}: verdict {diagnosis['verdict']} ({diagnosis['method']})"
            report.figures["envelope"] = figure_png(envelope_figure(envelope_report, title))
        from antpoint.physics.plotting import pointing_figure

        axis = predicted["axis_error_arcsec"]
        band = axis.get("interval_90")
        report.figures["pointing"] = figure_png(
            pointing_figure(
                [("predicted axis error", float(axis["median"]))],
                np.asarray(elevations_deg, dtype=float),
                budget_arcsec=budget_arcsec,
                band=None if band is None else (float(band[0]), float(band[1])),
            )
        )
    return report


def _diagnose(
    record: Record, channel: str, geometry: dict[str, Any], bearing_name: str | None
) -> tuple[dict[str, Any], Any]:
    """The envelope diagnosis of one channel, or why there is none."""
    where = {"channel": channel, "bearing": bearing_name or "the model's bearing"}
    seconds = record.signal.shape[0] / record.fs
    if seconds < ENVELOPE_MIN_SECONDS:
        return {
            **where,
            "available": False,
            "verdict": None,
            "reason": f"the record holds {seconds:.3g} s; an envelope diagnosis needs at least "
            f"{ENVELOPE_MIN_SECONDS:g} s to resolve the fault lines",
        }, None
    if not geometry or not geometry.get("n_balls"):
        return {
            **where,
            "available": False,
            "verdict": None,
            "reason": "the model does not record its bearing: give --bearing",
        }, None
    from antpoint.signal.envelope import analyse_envelope

    freqs = fault_frequencies(
        int(geometry["n_balls"]),
        float(geometry.get("ball_diameter", geometry.get("ball_diameter_mm", 0) * 1e-3)),
        float(geometry.get("pitch_diameter", geometry.get("pitch_diameter_mm", 0) * 1e-3)),
        record.speed_rpm,
        float(geometry.get("contact_angle_deg", 0.0)),
    )
    x = to_model_units(record.signal[:, record.channels.index(channel)], record.units)
    report = analyse_envelope(x, record.fs, freqs)
    d = report.as_dict()
    expected = {"outer": freqs.bpfo, "inner": freqs.bpfi, "ball": 2 * freqs.bsf}
    lines = [
        {
            "fault": c["fault"],
            "line": d["faults"][c["fault"]].get("line"),
            "expected_hz": expected.get(c["fault"]),
            "peak_hz": c.get("peak_hz"),
            "level_db": c.get("score_db"),
            "threshold_db": c.get("threshold_db"),
            "margin_db": c.get("margin_db"),
            "evidence": c.get("evidence"),
            "detected": bool(c.get("detected")),
            "shares_line_with": d["faults"][c["fault"]].get("shares_line_with"),
        }
        for c in d.get("candidates", [])
    ]
    hidden = [
        {
            "fault": fault,
            "line": m["line"],
            "shaft_harmonic": m["shaft_harmonic"],
            "record_needed_s": m["record_needed_s"],
        }
        for fault, m in d["faults"].items()
        if m.get("shaft_harmonic") is not None
    ]
    return {
        **where,
        "available": True,
        "unresolved_from_shaft": hidden,
        "verdict": d["verdict"],
        "method": d.get("method"),
        "band_hz": d.get("band_hz"),
        "confidence": d.get("confidence"),
        "frequencies_hz": freqs.as_dict(),
        "lines": lines,
    }, report


#: The envelope verdicts specific enough to name the expert: an inner race line. An outer race
#: line is not: the healthy and the worn antenna bearing show one at BPFO too (the balls
#: passing the load zone), in 27-30 of 40 records each (docs/learning.md, "The kind given").
ENVELOPE_KINDS = ("inner",)


def _envelope_kind(
    model: Any, record: Record, elevations_deg: np.ndarray, verdict: str
) -> dict[str, Any] | None:
    """The axis error of the expert of the kind the envelope names (``predict --kind``), where
    the model has that expert; None otherwise."""
    experts = getattr(model, "experts", None)
    if experts is None or verdict not in experts.experts:
        return None
    # The main prediction has already refused what it refuses: no second refusal here.
    given = _predict(model, record, elevations_deg, True, verdict)
    return {"kind": verdict, "axis_error_arcsec": given["axis_error_arcsec"]}


def _predict(
    model: Any,
    record: Record,
    elevations_deg: np.ndarray,
    allow_extrapolation: bool,
    kind: str | None,
) -> dict[str, Any]:
    """``predict`` of the record, as its JSON (:func:`antpoint.ml.predict.predict_record`)."""
    from antpoint.ml.predict import predict_record

    return predict_record(
        model,
        record.signal,
        record.fs,
        elevations_deg=elevations_deg,
        source=record.source,
        fs_origin=record.fs_source,
        speed_rpm=record.speed_rpm,
        speed_source=record.speed_source,
        allow_extrapolation=allow_extrapolation,
        units=record.units,
        units_source=record.units_source,
        kind=kind,
    ).as_dict()


def _budget_elevation(axis_error_arcsec: float, budget_arcsec: float) -> float | None:
    """The elevation (deg) where the exact ΔA reaches the budget: tan E = sin(b) / tan(δ)."""
    rad = math.pi / (180 * 3600)
    if axis_error_arcsec <= 0:
        return None
    tan_e = math.sin(budget_arcsec * rad) / math.tan(axis_error_arcsec * rad)
    e = math.degrees(math.atan(tan_e))
    return e if e <= MAX_ELEVATION_DEG else None


def _assess(
    predicted: dict[str, Any],
    diagnosis: dict[str, Any],
    rows: list[dict[str, Any]],
    budget: float | None,
    envelope_kind: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The verdict and what it means, in plain words."""
    axis = predicted["axis_error_arcsec"]
    median = float(axis["median"])
    interval = axis.get("interval_90")
    trusted = bool(predicted["in_distribution"])
    words: list[str] = []
    if diagnosis.get("available"):
        verdict = diagnosis["verdict"]
        if verdict == "none":
            words.append(
                "The envelope spectrum shows no bearing fault line above its detection threshold."
            )
        else:
            line = next(x for x in diagnosis["lines"] if x["fault"] == verdict)
            conf = diagnosis.get("confidence") or {}
            runner = conf.get("runner_up")
            close = (
                f"; the runner-up, {runner}, stands {conf.get('runner_up_margin_db', 0):+.1f} dB "
                "from its threshold"
                if runner
                else ""
            )
            words.append(
                f"The envelope spectrum shows {fault_finding(verdict)} at "
                f"{line['peak_hz']:.1f} Hz (expected {line['expected_hz']:.1f} Hz), "
                f"{line['margin_db']:+.1f} dB over its threshold{close}."
            )
            shared = line.get("shares_line_with")
            twin = next((x for x in diagnosis["lines"] if x["fault"] == shared), None)
            if twin is not None and verdict == "ball":
                words.append(
                    f"On this bearing {line_label(twin['line'])} falls on the same line; the "
                    "cage sidebands around it mark it as a ball fault; an inspection settles it."
                )
            elif twin is not None:
                words.append(
                    f"On this bearing {line_label(twin['line'])} ({twin['expected_hz']:.1f} Hz) "
                    f"falls on the same line: a {twin['fault']} fault would add cage sidebands, "
                    f"which are not there, so the line is read as the {verdict} race; an "
                    "inspection settles it."
                )
        for h in diagnosis.get("unresolved_from_shaft", []):
            need = h["record_needed_s"]
            words.append(
                f"The {h['fault']} fault line ({line_label(h['line'])}) sits on "
                f"{h['shaft_harmonic']}x the shaft speed at this record's resolution: the "
                "envelope cannot tell a fault line there from the shaft's"
                + (
                    f"; a record of at least {need:.1f} s would."
                    if need is not None and math.isfinite(need)
                    else "."
                )
            )
    else:
        words.append(f"No envelope diagnosis: {diagnosis['reason']}.")
    fault = predicted.get("fault")
    if isinstance(fault, dict) and fault.get("kind"):
        width = fault.get("defect_width_mm")
        size = f", a spall about {width:.1f} mm wide" if width else ""
        words.append(
            f"The model reads the record as {fault['kind']} "
            f"({fault.get('probability', 0):.0%} probability{size})."
        )
        if fault.get("kind_given"):
            words.append(
                f"The fault was given as {fault['kind_given']}: the axis error below is the "
                f"{fault['kind_given']} expert's alone."
            )
    band = "" if interval is None else f" (90 % interval {interval[0]:.3g}-{interval[1]:.3g}″)"
    words.append(f"The model estimates an elevation-axis error of {median:.3g}″{band}.")
    if envelope_kind is not None:
        k = envelope_kind["kind"]
        given = envelope_kind["axis_error_arcsec"]
        iv = given.get("interval_90")
        gband = "" if iv is None else f" (90 % interval {iv[0]:.3g}-{iv[1]:.3g}″)"
        words.append(
            f"Given the {k} race fault the envelope shows (predict --kind {k}), the {k} expert "
            f"estimates {given['median']:.3g}″{gband}. Where noise buries the quiet stretches "
            "between an inner spall's strikes, the kind head reads them as wear and this "
            "answer is the better one (docs/learning.md); an inspection settles the kind."
        )
    worst = max(rows, key=lambda r: r["elevation_deg"]) if rows else None
    over: list[float] = []
    crossing = None
    if worst is not None:
        first = min(rows, key=lambda r: r["elevation_deg"])
        words.append(
            "It turns the beam in azimuth by an error that grows as tan E: "
            f"{first['delta_a_arcsec']:.3g}″ at {first['elevation_deg']:g}° elevation, "
            f"{worst['delta_a_arcsec']:.3g}″ at {worst['elevation_deg']:g}°; the elevation "
            f"error stays negligible ({worst['delta_e_arcsec']:.1e}″)."
        )
    if budget is not None and rows:
        over = [r["elevation_deg"] for r in rows if r["delta_a_arcsec"] > budget]
        crossing = _budget_elevation(median, budget)
        if over:
            words.append(
                f"Against a pointing budget of {budget:g}″, the elevations "
                f"{', '.join(f'{e:g}°' for e in over)} exceed it"
                + (f" (from {crossing:.1f}° up)." if crossing is not None else ".")
            )
        else:
            words.append(
                f"Against a pointing budget of {budget:g}″, every elevation listed stays within it"
                + (f" (it would be reached at {crossing:.1f}°)." if crossing is not None else ".")
            )
    if not trusted:
        reasons = predicted.get("out_of_distribution_reasons") or [
            w for w in predicted.get("warnings", []) if "distribution" in w or "speed" in w
        ]
        words.append(
            "Caution: the record lies outside what the model learnt"
            + (f" ({'; '.join(reasons)})" if reasons else "")
            + ". Treat the axis error as an extrapolation, not a measurement."
        )
    return {
        "in_distribution": trusted,
        "verdict": diagnosis.get("verdict"),
        "axis_error_arcsec": median,
        "interval_90": interval,
        "budget_arcsec": budget,
        "elevations_over_budget": over,
        "budget_reached_at_deg": crossing,
        "what_this_means": words,
    }
