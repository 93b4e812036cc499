"""The report as one self-contained HTML page: inline styles, figures as PNG data URIs, no
script, no external style, font or image, so that it reads offline and prints as it shows.

Every text that comes from a file or a user is escaped; the page is well-formed (each element
closed), which the tests check with a strict parser.
"""

from __future__ import annotations

import base64
from html import escape
from typing import Any

from antpoint.report.content import Report, fault_finding, line_label

_STYLE = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; color: #1d232b;
       max-width: 60rem; margin: 2rem auto; padding: 0 1.5rem; line-height: 1.45; }
h1 { font-size: 1.6rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.15rem; border-bottom: 1px solid #c8ced6; padding-bottom: 0.2rem;
     margin-top: 2rem; }
.meta { color: #5b6470; font-size: 0.9rem; }
.banner { border-radius: 6px; padding: 0.9rem 1.1rem; margin: 1.2rem 0; font-size: 1.05rem; }
.ok { background: #e8f4ea; border: 1px solid #7bb987; }
.fault { background: #fdf1e1; border: 1px solid #e0a553; }
.alarm { background: #fbe4e4; border: 2px solid #c43c3c; }
.big { font-size: 1.4rem; font-weight: bold; }
table { border-collapse: collapse; margin: 0.6rem 0; font-size: 0.92rem; }
th, td { border: 1px solid #c8ced6; padding: 0.25rem 0.6rem; text-align: right; }
th { background: #eef1f5; }
td.l, th.l { text-align: left; }
tr.hit td { background: #fdf1e1; font-weight: bold; }
img { max-width: 100%; height: auto; border: 1px solid #e1e5ea; }
ul.means li { margin: 0.25rem 0; }
footer { margin-top: 2.5rem; color: #5b6470; font-size: 0.85rem; }
@media print { body { margin: 0; max-width: none; } .banner { break-inside: avoid; }
               img, table { break-inside: avoid; } }
"""


def _fmt(value: Any, spec: str = ".4g") -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return format(value, spec)
    return escape(str(value))


def _band(band: Any) -> str:
    if not band or len(band) != 2:
        return "–"
    return f"{band[0]:g}–{band[1]:g} Hz"


def _table(header: list[str], rows: list[list[str]], left: int = 1, hits=()) -> str:
    head = "".join(
        f'<th class="l">{escape(h)}</th>' if i < left else f"<th>{escape(h)}</th>"
        for i, h in enumerate(header)
    )
    body = []
    for k, row in enumerate(rows):
        cells = "".join(
            f'<td class="l">{c}</td>' if i < left else f"<td>{c}</td>" for i, c in enumerate(row)
        )
        cls = ' class="hit"' if k in hits else ""
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _image(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<p><img src="data:image/png;base64,{data}" alt="{escape(alt)}"/></p>'


def render_html(report: Report) -> str:
    """The page of a report."""
    c = report.content
    a, rec, model, diag, pred = (
        c["assessment"],
        c["record"],
        c["model"],
        c["diagnosis"],
        c["prediction"],
    )
    axis = pred["axis_error_arcsec"]
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8"/>',
        f"<title>{escape(c['title'])}: {escape(rec['file'])}</title>",
        f"<style>{_STYLE}</style></head><body>",
        f"<h1>{escape(c['title'])}</h1>",
        f'<p class="meta">{escape(rec["file"])} · {escape(c["generated_utc"])} · '
        f"antpoint {escape(c['antpoint_version'])}</p>",
    ]
    # The headline: what the bearing has, how much pointing error, how sure.
    verdict = a["verdict"]
    kind = (
        "alarm"
        if not a["in_distribution"]
        else ("fault" if verdict not in (None, "none") else "ok")
    )
    interval = a.get("interval_90")
    band = "" if interval is None else f" (90 %: {interval[0]:.3g}–{interval[1]:.3g}″)"
    finding = fault_finding(verdict)
    parts.append(
        f'<div class="banner {kind}"><p class="big">Axis error {a["axis_error_arcsec"]:.3g}″'
        f"{escape(band)}</p><p>Envelope diagnosis: {escape(finding)}."
        + (
            ""
            if a["in_distribution"]
            else " <strong>Extrapolation: the record lies outside what the model learnt; the "
            "axis error is not to be trusted.</strong>"
        )
        + "</p></div>"
    )
    parts.append('<h2>What this means</h2><ul class="means">')
    parts += [f"<li>{escape(w)}</li>" for w in a["what_this_means"]]
    parts.append("</ul>")

    # Trust.
    parts.append("<h2>How far to trust it</h2>")
    reasons = pred.get("out_of_distribution_reasons") or []
    trust_rows = [
        ["in the model's distribution", "yes" if pred["in_distribution"] else "<b>no</b>"],
        [
            "windows outside it",
            f"{pred['out_of_distribution_windows']} of {pred['windows']}",
        ],
        [
            "shaft speed",
            f"{_fmt(rec['speed_rpm'])} r/min ({escape(str(rec['speed_source']))}), "
            + (
                "within the trained speeds"
                if pred.get("speed_in_range")
                else "<b>outside the trained speeds</b>"
                if pred.get("speed_in_range") is False
                else "not checked"
            ),
        ],
    ]
    buried = (pred.get("out_of_distribution") or {}).get("windows_buried_in_noise")
    if buried is not None:  # a detector with the noise test
        trust_rows.insert(2, ["windows buried in noise", f"{buried} of {pred['windows']}"])
    trust_rows += [["reason", escape(r)] for r in reasons]
    trust_rows += [["warning", escape(w)] for w in pred.get("warnings", [])]
    parts.append(_table(["check", "result"], trust_rows, left=2))

    # The prediction.
    parts.append("<h2>Axis error</h2>")
    rows = [
        ["median over the windows", _fmt(axis["median"])],
        ["5th – 95th percentile of the windows", f"{_fmt(axis['p05'])} – {_fmt(axis['p95'])}"],
    ]
    if interval is not None:
        rows.append(["90 % prediction interval", f"{_fmt(interval[0])} – {_fmt(interval[1])}"])
    fault = pred.get("fault")
    if isinstance(fault, dict) and fault.get("kind"):
        rows.append(["fault kind (model)", f"{escape(fault['kind'])} ({fault['probability']:.0%})"])
        if fault.get("kind_given"):
            rows.append(
                ["fault kind (given: the expert's axis error)", escape(fault["kind_given"])]
            )
        if fault.get("defect_width_mm") is not None:
            rows.append(["defect width (model)", f"{fault['defect_width_mm']:.2f} mm"])
    envelope_kind = c.get("envelope_kind")
    if envelope_kind:
        given = envelope_kind["axis_error_arcsec"]
        iv = given.get("interval_90")
        name = escape(envelope_kind["kind"])
        rows.append(
            [
                f"the {name} expert (the envelope's {name} race line; --kind {name})",
                _fmt(given["median"])
                + ("" if iv is None else f" (90 %: {_fmt(iv[0])} – {_fmt(iv[1])})"),
            ]
        )
    parts.append(_table(["quantity", "arcsec"], rows))

    # Pointing.
    budget = c["pointing"]["budget_arcsec"]
    parts.append(
        "<h2>Pointing error over elevation</h2>"
        "<p>From the median axis error: the exact azimuth error sin ΔA = tan E · tan δ and the "
        "elevation error ΔE = −(δ²/2) tan E (paper Eqs 30–33)"
        + ("" if budget is None else f"; pointing budget {budget:g}″")
        + ".</p>"
    )
    prow = []
    hits = []
    for k, r in enumerate(c["pointing"]["rows"]):
        over = budget is not None and r["delta_a_arcsec"] > budget
        if over:
            hits.append(k)
        prow.append(
            [
                f"{r['elevation_deg']:g}",
                f"{r['delta_a_arcsec']:.4g}",
                f"{r['delta_a_first_order_arcsec']:.4g}",
                f"{r['delta_e_arcsec']:.2e}",
            ]
            + ([("over" if over else "within")] if budget is not None else [])
        )
    header = ["E (deg)", "ΔA (arcsec)", "ΔA first order", "ΔE (arcsec)"]
    parts.append(_table(header + (["budget"] if budget is not None else []), prow, 1, hits))
    if "pointing" in report.figures:
        parts.append(_image(report.figures["pointing"], "pointing error against elevation"))

    # Diagnosis.
    parts.append(f"<h2>Envelope diagnosis ({escape(diag['channel'])})</h2>")
    if diag.get("available"):
        conf = diag.get("confidence") or {}
        parts.append(
            f"<p>Verdict <b>{escape(diag['verdict'])}</b> by the {escape(str(diag['method']))} "
            f"method, band {_band(diag['band_hz'])}; bearing: {escape(diag['bearing'])}. "
            + (
                f"Runner-up {escape(str(conf.get('runner_up')))} at "
                f"{conf.get('runner_up_margin_db', 0):+.1f} dB from its threshold."
                if conf.get("runner_up")
                else ""
            )
            + "</p>"
        )
        freqs = diag["frequencies_hz"]
        parts.append(
            _table(
                [
                    "fault line",
                    "expected (Hz)",
                    "found (Hz)",
                    "level (dB)",
                    "threshold (dB)",
                    "margin (dB)",
                    "evidence",
                    "detected",
                ],  # fmt: skip
                [
                    [
                        f"{escape(x['fault'])} ({escape(line_label(x['line']))})",
                        _fmt(x["expected_hz"], ".2f"),
                        _fmt(x["peak_hz"], ".2f"),
                        _fmt(x["level_db"], ".1f"),
                        _fmt(x["threshold_db"], ".1f"),
                        _fmt(x["margin_db"], "+.1f"),
                        _fmt(x["evidence"]),
                        "yes" if x["detected"] else "no",
                    ]
                    for x in diag["lines"]
                ],
                hits=[k for k, x in enumerate(diag["lines"]) if x["fault"] == diag["verdict"]],
            )
        )
        parts.append(
            '<p class="meta">Kinematic frequencies: '
            + ", ".join(f"{escape(k.upper())} {v:.2f} Hz" for k, v in freqs.items())
            + ".</p>"
        )
        if "envelope" in report.figures:
            parts.append(_image(report.figures["envelope"], "envelope spectrum with fault bands"))
    else:
        parts.append(f"<p>{escape(diag['reason'])}.</p>")

    # The record and the model.
    parts.append("<h2>The record</h2>")
    parts.append(
        _table(
            ["", ""],
            [
                ["file", escape(rec["file"])],
                [
                    "channels",
                    ", ".join(
                        f"{escape(ch['column'])} → {escape(ch['channel'])}"
                        for ch in rec["channels"]
                    ),
                ],
                ["length", f"{rec['samples']} samples, {rec['duration_s']:.3g} s"],
                ["sample rate", f"{rec['fs_hz']:g} Hz ({escape(rec['fs_source'])})"],
                ["units", f"{escape(rec['units'])} ({escape(rec['units_source'])})"],
                [
                    "shaft speed",
                    f"{_fmt(rec['speed_rpm'])} r/min ({escape(str(rec['speed_source']))})",
                ],
            ],
            left=2,
        )
    )
    parts.append("<h2>The model</h2>")
    speeds = model.get("speed_rpm_range")
    bearing = model.get("bearing") or {}
    parts.append(
        _table(
            ["", ""],
            [
                ["checkpoint", escape(str(model.get("model")))],
                [
                    "trained on",
                    f"spec {escape(str(model.get('spec')))} (seed "
                    f"{escape(str(model.get('seed')))}), subsets "
                    f"{escape(', '.join(model.get('subsets', [])))}",
                ],  # fmt: skip
                [
                    "machine",
                    f"{bearing.get('n_balls', '–')} balls of "
                    f"{_fmt(bearing.get('ball_diameter_mm'))} mm on "
                    f"{_fmt(bearing.get('pitch_diameter_mm'))} mm; config sha256 "
                    f"{escape(str(model.get('config_sha256'))[:16])}…",
                ],
                ["speeds seen", "–" if not speeds else f"{speeds[0]:g}–{speeds[1]:g} r/min"],
                [
                    "channels",
                    ", ".join(
                        f"{escape(ch)} ({escape(u)})"
                        for ch, u in zip(model["channels"], model["channel_units"])
                    ),
                ],
                ["sample rate", f"{model['fs_hz']:g} Hz"],
                ["noise in training", escape(str(model.get("noise")))],
                ["targets", escape(", ".join(model["targets"]))],
                [
                    "per-kind experts",
                    _experts_cell(model.get("experts") or {}, model.get("expert_networks") or {}),
                ],
                ["written by", f"antpoint {escape(str(model.get('antpoint_version')))}"],
            ],
            left=2,
        )
    )
    parts.append(
        "<footer>Made by antpoint report. The method and its limits: docs/ in the antpoint "
        "sources (the model, the axis error, the diagnosis, how far to trust a prediction)."
        "</footer></body></html>"
    )
    return "\n".join(parts) + "\n"


def _experts_cell(experts: dict, networks: dict) -> str:
    if not experts:
        return "none: one network for every kind"
    kinds = ", ".join(
        f"{escape(k)} ({escape(', '.join(v))}"
        f"{'; from the raw window' * (networks.get(k) == 'raw_window')})"
        for k, v in experts.items()
    )
    return f"{kinds}, mixed by the kind's probability"
