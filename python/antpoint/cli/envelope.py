"""``antpoint envelope FILE``: envelope spectrum, fault-band levels and a fault verdict.

Parses the options, reads the signal (:mod:`antpoint.signal.readers`), runs
:func:`antpoint.signal.envelope.analyse_envelope` and renders a table, JSON or a plot.
"""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from antpoint.cli.app import app
from antpoint.cli.options import (
    IMAGE,
    BearingPreset,
    RecordFs,
    RecordUnits,
    check_outputs,
    echo_json,
)
from antpoint.errors import ConfigError
from antpoint.limits import check_number
from antpoint.physics.bearings import bearing as bearing_of
from antpoint.physics.frequencies import fault_frequencies
from antpoint.signal.defaults import (
    DEFAULT_FAMILY_OFFSET_DB,
    DEFAULT_METHOD,
    DEFAULT_THRESHOLD_DB,
    DEFAULT_TOLERANCE,
    METHODS,
)
from antpoint.signal.readers import read_signal
from antpoint.signal.units import STANDARD_GRAVITY, parse_units, resolve_units, to_model_units

# The analysis methods as a choice, so that --help lists them (antpoint.signal.defaults).
Method = Enum("Method", {m: m for m in METHODS}, type=str)  # type: ignore[misc]


def _parse_band(text: str) -> tuple[float, float] | str | None:
    key = text.strip().lower()
    if key in ("auto", "kurtogram"):
        return None
    if key == "full":
        return "full"
    parts = text.split(",")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(
            f"--band: expected LOW,HIGH in Hz, 'auto' or 'full', got {text!r}"
        ) from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
        raise ConfigError(f"--band: need 0 <= LOW < HIGH, got {text!r}")
    return low, high


def _geometry(bearing, n_balls, ball_mm, pitch_mm, contact_deg) -> dict[str, Any]:
    explicit = [v is not None for v in (n_balls, ball_mm, pitch_mm)]
    if bearing is not None:
        if any(explicit) or contact_deg is not None:
            raise ConfigError("give either --bearing or the explicit geometry options, not both")
        return bearing_of(bearing).as_dict()
    if not all(explicit):
        raise ConfigError(
            "the bearing is needed: give --bearing PRESET (e.g. cwru-6205) or all of "
            "--n-balls, --ball-diameter-mm and --pitch-diameter-mm"
        )
    return {
        "n_balls": n_balls,
        "ball_diameter": ball_mm * 1e-3,
        "pitch_diameter": pitch_mm * 1e-3,
        "contact_angle_deg": 0.0 if contact_deg is None else contact_deg,
    }


EXAMPLES_ENVELOPE = """
Examples:

  antpoint envelope ../shared/data/cwru/130.mat --channel X130_DE_time --fs 12000 \
      --bearing cwru-6205

  antpoint envelope ../shared/data/cwru/105.mat --channel X105_DE_time --fs 12000 \
      --bearing cwru-6205 --method cpw --band full --json

  antpoint envelope OuterRaceFault_1.mat --channel bearing.gs --bearing mfpt

  antpoint envelope vibration.csv --column acc_y --bearing antenna --rpm 300 --json

  antpoint envelope run.h5 --band 2000,4500 --plot envelope.png

  antpoint envelope ../shared/data/cwru/130.mat --fs 12000 --bearing cwru-6205 --units g --json

  cat vibration.csv | antpoint envelope - --bearing antenna --rpm 300 --fs 10000

Methods (--method), each giving a squared envelope spectrum but hilbert:

  kurtogram  the fast kurtogram's band of the raw signal

  cpw        pre-whitened (machine lines flattened), then as kurtogram

  --band full with cpw: the whole band of the whitened signal

  auto       both: the one whose best candidate stands higher wins

  hilbert    amplitude envelope of a Butterworth band (the former default)

How each threshold was set: docs/diagnosis.md.
"""


@app.command("envelope", epilog=EXAMPLES_ENVELOPE)
def envelope(
    file: Annotated[
        Path,
        typer.Argument(
            help="Vibration file: antpoint .h5, .csv or CWRU-style .mat; - reads a CSV from "
            "standard input.",
            show_default=False,
        ),
    ],
    fs: RecordFs = None,
    column: Annotated[
        str | None, typer.Option("--column", help="CSV signal column: name or 0-based index.")
    ] = None,
    channel: Annotated[
        str | None,
        typer.Option(
            "--channel",
            help="HDF5 channel (default left_outer_y) or .mat variable, struct fields dotted "
            "(e.g. X105_DE_time, bearing.gs; sample rate and speed then come from the struct's "
            "sr and rate fields).",
        ),
    ] = None,
    bearing: Annotated[
        BearingPreset | None,
        typer.Option(
            "--bearing",
            help="Bearing from the catalogue: cwru-6205 (CWRU drive end), cwru-6203 (CWRU fan "
            "end), mfpt (MFPT challenge), rig (the 6205 test rig), antenna (the antenna preset).",
        ),
    ] = None,
    n_balls: Annotated[
        int | None, typer.Option("--n-balls", help="Number of rolling elements.")
    ] = None,
    ball_diameter_mm: Annotated[
        float | None, typer.Option("--ball-diameter-mm", help="Ball diameter (mm).")
    ] = None,
    pitch_diameter_mm: Annotated[
        float | None, typer.Option("--pitch-diameter-mm", help="Pitch diameter (mm).")
    ] = None,
    contact_angle_deg: Annotated[
        float | None, typer.Option("--contact-angle-deg", help="Contact angle (deg), default 0.")
    ] = None,
    rpm: Annotated[
        float | None, typer.Option("--rpm", help="Shaft speed (r/min); default: from the file.")
    ] = None,
    method: Annotated[
        Method,
        typer.Option(
            "--method",
            case_sensitive=False,
            help="Analysis method (see below), e.g. --method cpw.",
        ),
    ] = Method(DEFAULT_METHOD),
    band: Annotated[
        str,
        typer.Option(
            "--band",
            help="Analysis band 'LOW,HIGH' in Hz (e.g. 2000,5000), 'auto' (fast kurtogram) or "
            "'full' (0 to fs/2, e.g. with --method cpw).",
        ),
    ] = "auto",
    tolerance: Annotated[
        float,
        typer.Option(
            "--tolerance", help="Search band half-width, fraction of each fault frequency."
        ),
    ] = DEFAULT_TOLERANCE,
    threshold_db: Annotated[
        float,
        typer.Option(
            "--threshold-db",
            help="Level over the local noise floor that counts as a fault line (e.g. 16 for a "
            f"stricter call); a line with its sidebands needs {DEFAULT_FAMILY_OFFSET_DB:g} dB "
            "less.",
        ),
    ] = DEFAULT_THRESHOLD_DB,
    resolution: Annotated[
        float, typer.Option("--resolution", help="Frequency resolution (Hz) the record must reach.")
    ] = 1.0,
    units: RecordUnits = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of a table.")
    ] = False,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot", help="Write the envelope spectrum with the fault bands to this image."
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing --plot file.")
    ] = False,
) -> None:
    """Envelope spectrum of a vibration record and a fault verdict (outer, inner, ball or none).

    The verdict is the candidate standing highest over its threshold; the JSON gives each
    candidate's margin and the runner-up (``confidence``), so that a close call shows.
    """
    check_outputs([("--plot", plot, IMAGE)], [("FILE", file)], force=force)
    for name, value in (
        ("threshold-db", threshold_db),
        ("tolerance", tolerance),
        ("resolution", resolution),
        ("contact-angle-deg", contact_angle_deg),
        ("rpm", rpm),
    ):
        check_number(name, value)
    fixed_band = _parse_band(band)
    parse_units(units)
    geometry = _geometry(bearing, n_balls, ball_diameter_mm, pitch_diameter_mm, contact_angle_deg)
    sig = read_signal(file, fs=fs, column=column, channel=channel)
    sig.require_resolution(resolution)
    unit, unit_source = resolve_units(units, [sig.channel])
    signal = to_model_units(sig.signal, unit)
    speed = rpm if rpm is not None else sig.rpm
    if speed is None:
        raise ConfigError(f"{sig.source}: the file gives no shaft speed; pass --rpm")
    if not speed > 0:
        where = "--rpm" if rpm is not None else f"{sig.source}: the file's shaft speed"
        hint = "" if rpm is not None else "; pass --rpm"
        raise ConfigError(f"{where}: the shaft must turn, got {speed} r/min{hint}")
    freqs = fault_frequencies(
        geometry["n_balls"],
        geometry["ball_diameter"],
        geometry["pitch_diameter"],
        speed,
        geometry["contact_angle_deg"],
    )
    if isinstance(fixed_band, tuple):
        highest = max(freqs.as_dict().values())
        if fixed_band[1] - fixed_band[0] < 2 * highest:
            raise ConfigError(
                f"--band {band}: {fixed_band[1] - fixed_band[0]:g} Hz wide, narrower than twice "
                f"the highest fault frequency ({highest:.4g} Hz): its envelope cannot show the line"
            )
    from antpoint.signal.envelope import analyse_envelope  # scipy: only when analysing

    report = analyse_envelope(
        signal,
        sig.fs,
        freqs,
        method=method.value,
        band=fixed_band,
        tolerance=tolerance,
        threshold_db=threshold_db,
    )
    if plot is not None:
        from antpoint.signal.plotting import plot_envelope_spectrum

        plot_envelope_spectrum(
            report,
            plot,
            title=f"{sig.source} ({report.method}): verdict {report.diagnosis.verdict}",
        )

    out = report.as_dict()
    out.update(
        source=sig.source,
        channel=sig.channel,
        rpm=speed,
        rpm_source="--rpm" if rpm is not None else "file",
        rpm_field=None if rpm is not None else sig.rpm_field,
        fs_field=sig.fs_field,
        bearing=str(bearing) if bearing else "explicit",
        units=unit,
        units_source=unit_source,
        units_factor_to_m_s2=STANDARD_GRAVITY if unit == "g" else 1.0,
        rms_m_s2=float(signal.std()),
    )
    if json_output:
        echo_json(out)
        return
    _print_table(out)


def _print_table(out: dict[str, Any]) -> None:
    console = Console()
    lo, hi = out["band_hz"]
    kurt = (
        f", spectral kurtosis {out['band_kurtosis']:.2f}"
        if out["band_kurtosis"] is not None
        else ""
    )
    console.print(
        f"{out['source']}: {out['n_samples']} samples at {out['fs']:g} Hz "
        f"({out['resolution_hz']:.3g} Hz bins), {out['rpm']:g} r/min",
        highlight=False,
    )
    method = out["method"]
    if out["method_requested"] != method:
        others = "; ".join(
            f"{name}: {m['verdict']} {_signed(m['margin_db'])} dB"
            for name, m in out.get("methods", {}).items()
            if name != method
        )
        method = f"{out['method_requested']} -> {method} ({others})"
    envelope = "squared envelope" if out["envelope"] == "squared" else "envelope"
    whitened = " of the cepstrum pre-whitened signal" if out["prewhitened"] else ""
    console.print(f"method {method}: {envelope}{whitened}", highlight=False)
    console.print(f"band {lo:.0f}-{hi:.0f} Hz ({out['band_method']}{kurt})", highlight=False)
    table = Table(
        title=f"envelope lines, dB over the local floor (+/-{100 * out['tolerance']:g} %)",
        caption="score*: the line with its two sidebands",
    )
    for col in (
        "fault",
        "line",
        "theory Hz",
        "peak Hz",
        "dev %",
        "1x",
        "2x",
        "sidebands",
        "score",
        "margin",
    ):
        table.add_column(col, justify="left" if col in ("fault", "line") else "right")
    for name, m in out["faults"].items():
        h1 = m["harmonics"][0]
        h2 = m["harmonics"][1] if len(m["harmonics"]) > 1 else None
        dev = 100.0 * (h1["peak_hz"] / h1["target_hz"] - 1.0)
        sb = " / ".join(_db(s["level_db"]) for s in m["sidebands"]) or "-"
        style = "bold" if m["detected"] else None
        table.add_row(
            name,
            m["line"].upper(),
            f"{h1['target_hz']:.2f}",
            f"{h1['peak_hz']:.2f}",
            f"{dev:+.2f}",
            _db(h1["level_db"]),
            _db(h2["level_db"]) if h2 else "-",
            sb,
            _db(m["score_db"]) + ("*" if m["evidence"] == "family" else ""),
            _signed(m["margin_db"]),
            style=style,
        )
    console.print(table)
    c = out["confidence"]
    console.print(
        f"verdict: [bold]{out['verdict']}[/]  "
        f"({'best candidate' if out['verdict'] == 'none' else 'its line'} "
        f"{_signed(c['margin_db'])} dB over "
        f"its threshold at {out['peak_hz']:.2f} Hz; runner-up {c['runner_up']} "
        f"{_signed(c['runner_up_margin_db'])} dB; thresholds {out['threshold_db']:g} dB for a "
        f"line, {out['family_threshold_db']:g} dB for a line with its sidebands)",
        highlight=False,
    )
    for name, m in out["faults"].items():
        if name == out["verdict"] and m.get("shares_line_with"):
            console.print(
                f"[yellow]note:[/] {m['line'].upper()} and the {m['shares_line_with']} fault's "
                "line are one line on this bearing: without cage sidebands it is read as the "
                f"{name} race",
                highlight=False,
            )
        if m.get("shaft_harmonic") is not None:
            need = m.get("record_needed_s")
            console.print(
                f"[yellow]note:[/] {m['line'].upper()} ({name}) sits on {m['shaft_harmonic']}x the "
                f"shaft speed at this record's {out['resolution_hz']:.3g} Hz resolution: a "
                "fault line there cannot be told from the shaft's"
                + (f"; record at least {need:.1f} s" if need is not None else ""),
                highlight=False,
            )


def _db(v: float | None) -> str:
    return "inf" if v is None else f"{v:.1f}"


def _signed(v: float | None) -> str:
    return "inf" if v is None else f"{v:+.1f}"
