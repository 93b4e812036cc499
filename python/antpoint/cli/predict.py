"""``antpoint predict FILE``: the axis error and pointing error of a vibration record.

Reads the record (:func:`antpoint.signal.readers.read_signal`: CSV, antpoint HDF5 or CWRU
.mat), predicts with the checkpoint (:func:`antpoint.ml.predict.predict_record`) and renders a
table or JSON. Out-of-distribution warnings go to stderr as well as into the JSON.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from antpoint.cli.app import app, err_console
from antpoint.cli.options import check_number, echo_json, parse_elevations
from antpoint.errors import ConfigError, InputFileError
from antpoint.physics.pointing import delta_a_first_order_arcsec
from antpoint.signal.readers import CSV_SUFFIXES, HDF5_SUFFIXES, read_signal


def column_map(columns: list[str], channels: tuple[str, ...]) -> dict[str, str]:
    """``--column NAME=CHANNEL`` (repeatable) as {model channel: record column}. A plain
    ``--column NAME`` (or an index) is the one column of a one-channel model."""
    mapping: dict[str, str] = {}
    for item in columns:
        name, eq, target = item.partition("=")
        name, target = name.strip(), target.strip()
        if not eq:
            if len(channels) != 1 or len(columns) != 1:
                raise ConfigError(
                    f"--column {item!r}: the model reads {len(channels)} channels "
                    f"({', '.join(channels)}); map each with --column NAME=CHANNEL"
                )
            return {channels[0]: name}
        if target not in channels:
            raise ConfigError(
                f"--column {item!r}: {target!r} is not a channel of the model; it reads "
                f"{', '.join(channels)}"
            )
        if target in mapping:
            raise ConfigError(f"--column: the channel {target!r} is mapped twice")
        if not name:
            raise ConfigError(f"--column {item!r}: expected NAME=CHANNEL")
        mapping[target] = name
    return mapping


def read_channels(
    file: Path,
    channels: tuple[str, ...],
    fs: float | None,
    columns: list[str],
    channel: str | None,
):
    """The record's signal(s) in the model's channel order, as (samples, channels), its sample
    rate, a description and the shaft speed the file gives (or None).

    A CSV column is found by the name of the model's channel, or by the ``--column
    NAME=CHANNEL`` mapping; a one-channel model also takes ``--column NAME`` (or an index), and
    without either reads the first signal column, as it always did; for HDF5 and MATLAB files it
    takes ``--channel``. HDF5 channels are found by name.
    """
    suffix = file.suffix.lower()
    mapping = column_map(columns, channels)
    if channel is not None and len(channels) != 1:
        raise ConfigError(
            f"--channel: the model reads {len(channels)} channels ({', '.join(channels)}) by "
            "name; --channel picks the one channel of a one-channel model"
        )
    if mapping and suffix not in CSV_SUFFIXES and str(file) != "-":
        raise ConfigError("--column maps the columns of a CSV file; use --channel for HDF5/MATLAB")
    sigs = []
    for c in channels:
        try:
            if suffix in CSV_SUFFIXES or str(file) == "-":
                try:
                    sig = read_signal(file, fs=fs, column=mapping.get(c, c))
                except InputFileError as exc:
                    if len(channels) > 1 or mapping or "no column" not in str(exc):
                        raise
                    sig = read_signal(file, fs=fs)  # a one-channel model: the first column
            elif len(channels) == 1:
                default = c if suffix in HDF5_SUFFIXES else None
                sig = read_signal(file, fs=fs, channel=channel or default)
            else:
                sig = read_signal(file, fs=fs, channel=c)
        except InputFileError as exc:
            if "no column" in str(exc) or "no channel" in str(exc):
                raise InputFileError(
                    f"{exc}; the model reads {', '.join(channels)} (m/s^2): map the record's "
                    "columns onto them with --column NAME=CHANNEL, one per channel"
                ) from None
            raise
        sigs.append(sig)
    if len({s.signal.size for s in sigs}) != 1 or not all(
        math.isclose(s.fs, sigs[0].fs) for s in sigs
    ):
        raise InputFileError(f"{file}: the channels {', '.join(channels)} differ in length or rate")
    source = sigs[0].source if len(sigs) == 1 else str(file)
    return np.stack([s.signal for s in sigs], axis=-1), sigs[0].fs, source, sigs[0].rpm


EXAMPLES_PREDICT = """
Examples:

  antpoint predict --model model.pt vibration.csv --elevation-deg 10,30,60

  antpoint predict --model model.pt record.csv --fs 10000 --json

  antpoint predict --model s1.pt run.h5 --rpm 300

  antpoint predict --model model.pt record.csv --rpm 240 \\
      --column ax=left_outer_x --column ay=left_outer_y --column py=left_pedestal_y

A speed given by --rpm (or the file) outside the speeds the model was trained at is refused,
unless --allow-extrapolation; without a speed the output says it was not checked.
"""


@app.command("predict", epilog=EXAMPLES_PREDICT)
def predict_command(
    file: Annotated[
        Path,
        typer.Argument(
            help="Vibration record: .csv, antpoint .h5 or CWRU-style .mat.", show_default=False
        ),
    ],
    model_path: Annotated[
        Path, typer.Option("--model", help="Checkpoint from antpoint train.", show_default=False)
    ],
    fs: Annotated[
        float | None, typer.Option("--fs", help="Sample rate (Hz) where the file does not give it.")
    ] = None,
    column: Annotated[
        list[str] | None,
        typer.Option(
            "--column",
            help="CSV column for a model channel, NAME=CHANNEL, repeatable (default: the columns "
            "named as the model's channels); a one-channel model takes just NAME or an index.",
        ),
    ] = None,
    channel: Annotated[
        str | None, typer.Option("--channel", help="HDF5 channel or .mat variable.")
    ] = None,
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
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of a table.")
    ] = False,
) -> None:
    """Predict the elevation-axis error of a record and the pointing error it causes."""
    elevations = parse_elevations(elevation_deg)
    delta_a_first_order_arcsec(0.0, elevations)  # elevations out of range: said before the work
    check_number("hop", hop)
    check_number("rpm", rpm)

    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.predict import predict_record

    model = load_model(model_path)
    x, rate, source, file_rpm = read_channels(
        file, model.spec.channels, fs, list(column or []), channel
    )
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
    elif file.suffix.lower() in CSV_SUFFIXES:
        origin = f"inferred from the time column of {file.name}"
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
    console.print(
        f"axis error ({out['axis_error_target']}): median [bold]{a['median']:.4g}[/] arcsec, "
        f"5-95 % {a['p05']:.4g} .. {a['p95']:.4g}"
        + ("" if out["in_distribution"] else "  [bold yellow](out of distribution)[/]"),
        highlight=False,
    )
    fault = out.get("fault")
    if fault is not None:
        width = fault.get("defect_width_mm")
        console.print(
            f"fault kind: [bold]{fault['kind']}[/] (probability {fault['probability']:.3f})"
            + (f", defect width {width:.3g} mm" if width is not None else ""),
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
