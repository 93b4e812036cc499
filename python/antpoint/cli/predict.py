"""``antpoint predict FILE``: the axis error and pointing error of a vibration record.

Reads the record (:func:`antpoint.signal.readers.read_signal`: CSV, antpoint HDF5 or CWRU
.mat), predicts with the checkpoint (:func:`antpoint.ml.predict.predict_record`) and renders a
table or JSON. Out-of-distribution warnings go to stderr as well as into the JSON.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from antpoint.cli.app import app, err_console
from antpoint.cli.options import (
    ModelChannel,
    ModelPath,
    RecordFs,
    RecordUnits,
    check_number,
    echo_json,
    parse_elevations,
)
from antpoint.cli.records import read_named_channels
from antpoint.errors import InputFileError
from antpoint.physics.pointing import delta_a_first_order_arcsec
from antpoint.signal.readers import CSV_SUFFIXES
from antpoint.signal.units import parse_units, resolve_units

EXAMPLES_PREDICT = """
Examples:

  antpoint predict --model model.pt vibration.csv --elevation-deg 10,30,60

  antpoint predict --model model.pt record.csv --fs 10000 --json

  antpoint predict --model s1.pt run.h5 --rpm 300

  antpoint predict --model model.pt record_in_g.csv --units g --json

  antpoint predict --model robust.pt record.csv --rpm 300 --kind outer

  cat record.csv | antpoint predict --model model.pt - --fs 10000

  antpoint predict --model model.pt record.csv --rpm 240 \\
      --column ax=left_outer_x --column ay=left_outer_y --column py=left_pedestal_y

A speed given by --rpm (or the file) outside the speeds the model was trained at is refused,
unless --allow-extrapolation; without a speed the output says it was not checked. The record's
unit: --units, else a unit carried by the column names (acc_g, "a [m/s^2]"), else m/s^2
(docs/trust.md). JSON: axis_error_arcsec has median, p05, p95 and the calibrated interval_90;
in_distribution with out_of_distribution_reasons; fault with the kind the model reads (and
kind_given, the --kind).
"""


@app.command("predict", epilog=EXAMPLES_PREDICT)
def predict_command(
    file: Annotated[
        Path,
        typer.Argument(
            help="Vibration record: .csv, antpoint .h5 or CWRU-style .mat; - reads a CSV from "
            "standard input.",
            show_default=False,
        ),
    ],
    model_path: ModelPath,
    fs: RecordFs = None,
    column: Annotated[
        list[str] | None,
        typer.Option(
            "--column",
            help="CSV column for a model channel, NAME=CHANNEL, repeatable (default: the columns "
            "named as the model's channels); a one-channel model takes just NAME or an index.",
        ),
    ] = None,
    channel: ModelChannel = None,
    elevation_deg: Annotated[
        str,
        typer.Option("--elevation-deg", help="Elevations (deg): '10,30,60' or 'start:stop:step'."),
    ] = "10,30,60",
    hop: Annotated[
        int | None,
        typer.Option(
            "--hop", help="Window step in samples at the model's rate (default half a window)."
        ),
    ] = None,
    rpm: Annotated[
        float | None,
        typer.Option(
            "--rpm",
            help="The record's shaft speed (r/min), checked against the speeds the model learnt "
            "(default: the speed the file gives, if any).",
        ),
    ] = None,
    allow_extrapolation: Annotated[
        bool,
        typer.Option(
            "--allow-extrapolation",
            help="Predict at a speed outside the model's too (the result is then marked out of "
            "distribution).",
        ),
    ] = False,
    units: RecordUnits = None,
    kind: Annotated[
        str | None,
        typer.Option(
            "--kind",
            help="The fault's kind where you know it (inner, outer or wear; from an inspection "
            "or antpoint envelope): the axis error is then that kind's expert's alone, with its "
            "own interval (a model trained with --experts).",
            show_default=False,
        ),
    ] = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of a table.")
    ] = False,
) -> None:
    """Predict the elevation-axis error of a record and the pointing error it causes."""
    elevations = parse_elevations(elevation_deg)
    delta_a_first_order_arcsec(0.0, elevations)  # elevations out of range: said before the work
    check_number("hop", hop)
    check_number("rpm", rpm)
    parse_units(units)  # a bad unit is said before any work

    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.predict import predict_record

    model = load_model(model_path)
    x, rate, source, file_rpm, names = read_named_channels(
        file, model.spec.channels, fs, list(column or []), channel
    )
    unit, unit_source = resolve_units(units, names)
    if rpm is not None:
        speed, speed_source = rpm, "--rpm"
    elif file_rpm is not None:
        speed, speed_source = file_rpm, "file"
        if not file_rpm > 0:
            raise InputFileError(f"{source}: the file's shaft speed is {file_rpm:g}; pass --rpm")
    else:
        speed, speed_source = None, None
    if fs is not None:
        origin = "given by --fs"
    elif file.suffix.lower() in CSV_SUFFIXES or str(file) == "-":
        origin = "inferred from the time column of " + (
            "standard input" if str(file) == "-" else file.name
        )
    else:
        origin = f"read from {file.name}"
    result = predict_record(
        model,
        x,
        rate,
        elevations_deg=elevations,
        hop=hop,
        source=source,
        fs_origin=origin,
        speed_rpm=speed,
        speed_source=speed_source,
        allow_extrapolation=allow_extrapolation,
        units=unit,
        units_source=unit_source,
        kind=kind,
    )
    out = result.as_dict()
    out["model"] = str(model_path)
    for w in result.warnings:
        err_console.print(f"[bold yellow]warning:[/] {w}", highlight=False, soft_wrap=True)
    if json_output:
        echo_json(out)
        return
    console = Console()
    a = out["axis_error_arcsec"]
    console.print(
        f"{source}: {out['windows']} window(s) of {out['window_samples']} samples at "
        f"{out['fs_model_hz']:g} Hz (record at {out['fs_in_hz']:g} Hz)",
        highlight=False,
    )
    interval = a["interval_90"]
    console.print(
        f"axis error ({out['axis_error_target']}): median [bold]{a['median']:.4g}[/] arcsec"
        + (
            f", 90 % interval {interval[0]:.4g} .. {interval[1]:.4g}"
            if interval is not None
            else ""
        )
        + f"; windows 5-95 % {a['p05']:.4g} .. {a['p95']:.4g}"
        + ("" if out["in_distribution"] else "  [bold yellow](out of distribution)[/]"),
        highlight=False,
    )
    console.print(f"record in {out['units']} ({out['units_source']})", highlight=False)
    fault = out.get("fault")
    if fault is not None:
        width = fault.get("defect_width_mm")
        console.print(
            f"fault kind: [bold]{fault['kind']}[/] (probability {fault['probability']:.3f})"
            + (f", defect width {width:.3g} mm" if width is not None else "")
            + (
                f"; the axis error is the {fault['kind_given']} expert's (--kind)"
                if fault.get("kind_given")
                else ""
            ),
            highlight=False,
        )
    table = Table(title="Pointing error at the median axis error")
    for col in ("E (deg)", "ΔA (arcsec)", "ΔA first order (arcsec)", "ΔE (arcsec)"):
        table.add_column(col, justify="right")
    for r in out["rows"]:
        table.add_row(
            f"{r['elevation_deg']:g}",
            f"{r['delta_a_arcsec']:.6g}",
            f"{r['delta_a_first_order_arcsec']:.6g}",
            f"{r['delta_e_arcsec']:.4e}",
        )
    console.print(table)
