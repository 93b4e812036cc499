"""``antpoint report``: one self-contained HTML page for a maintenance engineer: what the
bearing has, how much pointing error it causes at each elevation, how sure the tool is, and
what was measured (:mod:`antpoint.report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from antpoint.cli.app import app, err_console
from antpoint.cli.options import (
    BearingPreset,
    ModelChannel,
    ModelPath,
    RecordFs,
    RecordUnits,
    check_number,
    check_outputs,
    echo_json,
    parse_elevations,
)
from antpoint.cli.records import column_map, read_named_channels
from antpoint.errors import ConfigError, InputFileError
from antpoint.physics.pointing import delta_a_first_order_arcsec
from antpoint.signal.units import parse_units, resolve_units

EXAMPLES_REPORT = """
Examples:

  antpoint report --model model.pt record.csv --rpm 300 --out report.html

  antpoint report --model model.pt run.h5 --budget-arcsec 0.5 --elevation-deg 0:80:10 \\
      --out report.html --force

  antpoint report --model model.pt record.csv --rpm 240 --units g \\
      --column ax=left_outer_x --column ay=left_outer_y --column py=left_pedestal_y --json

The page embeds its figures (no external files, scripts or fonts): it reads offline and prints.
"""

HTML = (".html", ".htm")


@app.command("report", epilog=EXAMPLES_REPORT)
def report_command(
    record: Annotated[
        Path,
        typer.Argument(
            help="Vibration record: .csv, antpoint .h5 or .mat (as predict reads it).",
            show_default=False,
        ),
    ],
    model_path: ModelPath,
    out: Annotated[Path | None, typer.Option("--out", help="The report to write (.html).")] = None,
    column: Annotated[
        list[str] | None,
        typer.Option("--column", help="CSV column for a model channel, NAME=CHANNEL, repeatable."),
    ] = None,
    channel: ModelChannel = None,
    fs: RecordFs = None,
    units: RecordUnits = None,
    rpm: Annotated[
        float | None,
        typer.Option("--rpm", help="Shaft speed (r/min); default: the speed the file gives."),
    ] = None,
    bearing: Annotated[
        BearingPreset | None,
        typer.Option("--bearing", help="Bearing of the envelope diagnosis (default: the model's)."),
    ] = None,
    elevation_deg: Annotated[
        str, typer.Option("--elevation-deg", help="Elevations (deg): '10,30,60' or 'a:b:step'.")
    ] = "0:80:10",
    budget_arcsec: Annotated[
        float | None,
        typer.Option("--budget-arcsec", help="A pointing budget: which elevations exceed it."),
    ] = None,
    envelope_channel: Annotated[
        str | None,
        typer.Option(
            "--envelope-channel",
            help="The model channel whose envelope is analysed (default left_outer_y, or the "
            "model's first channel).",
        ),
    ] = None,
    allow_extrapolation: Annotated[
        bool,
        typer.Option(
            "--allow-extrapolation",
            help="Report a speed outside the model's too (marked as an extrapolation).",
        ),
    ] = False,
    kind: Annotated[
        str | None,
        typer.Option(
            "--kind",
            help="The fault's kind where you know it (inner, outer or wear): the axis error is "
            "that kind's expert's alone (a model trained with --experts).",
            show_default=False,
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --out.")] = False,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print the report's content as JSON.")
    ] = False,
) -> None:
    """A maintenance report of a vibration record: diagnosis, axis and pointing error, trust."""
    if out is None and not json_output:
        raise ConfigError("give --out REPORT.html for the page, or --json for its content")
    check_outputs(
        [("--out", out, HTML)], [("RECORD", record), ("--model", model_path)], force=force
    )
    elevations = parse_elevations(elevation_deg)
    delta_a_first_order_arcsec(0.0, elevations)  # elevations out of range: said before the work
    check_number("rpm", rpm)
    if budget_arcsec is not None and not (budget_arcsec > 0 and budget_arcsec < 3600):
        raise ConfigError(f"--budget-arcsec {budget_arcsec}: expected a positive budget in arcsec")
    parse_units(units)  # a bad unit is said before any work

    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.info import model_info
    from antpoint.physics.bearings import bearing as bearing_of
    from antpoint.report.content import Record, build_report

    model = load_model(model_path)
    summary = model_info(model_path)
    channels = model.spec.channels
    if envelope_channel is not None and envelope_channel not in channels:
        raise ConfigError(
            f"--envelope-channel {envelope_channel!r}: the model reads {', '.join(channels)}"
        )
    geometry = bearing_of(bearing).as_dict() if bearing is not None else None
    x, rate, source, file_rpm, names = read_named_channels(
        record, channels, fs, list(column or []), channel
    )
    unit, unit_source = resolve_units(units, names)
    speed = rpm if rpm is not None else file_rpm
    if speed is None:
        raise ConfigError(f"{source}: the report's diagnosis needs the shaft speed; pass --rpm")
    if not speed > 0:
        raise InputFileError(f"{source}: a shaft speed of {speed:g} r/min; pass --rpm")
    mapping = column_map(list(column or []), channels)
    if len(channels) == 1 and not mapping and ":" in source:
        mapping = {channels[0]: source.rsplit(":", 1)[1]}  # the column or channel it read
    result = build_report(
        model,
        summary,
        Record(
            source=source,
            signal=x,
            fs=rate,
            fs_source="given by --fs" if fs is not None else f"read from {record.name}",
            channels=tuple(channels),
            columns=mapping,
            units=unit,
            units_source=unit_source,
            speed_rpm=float(speed),
            speed_source="--rpm" if rpm is not None else "file",
        ),
        elevations_deg=elevations,
        budget_arcsec=budget_arcsec,
        bearing=geometry,
        bearing_name=None if bearing is None else str(bearing),
        envelope_channel=envelope_channel,
        allow_extrapolation=allow_extrapolation,
        figures=out is not None,
        kind=kind,
    )
    if out is not None:
        from antpoint.atomic import atomic_output
        from antpoint.report.html import render_html

        page = render_html(result)
        with atomic_output(out) as tmp:
            tmp.write_text(page, encoding="utf-8")
    if not result.content["assessment"]["in_distribution"]:
        err_console.print(
            "[bold yellow]warning:[/] the record lies outside what the model learnt: the report "
            "says so at the top",
            highlight=False,
        )
    if json_output:
        echo_json({**result.as_dict(), "out": None if out is None else str(out)})
    else:
        typer.echo(f"wrote {out}")
