"""Option parsers and checks shared by several commands (each command module stays thin)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from antpoint.errors import ConfigError
from antpoint.limits import check_number as check_number
from antpoint.limits import check_threads as check_threads

# ------------------------------------------------------------ options of the record readers
# The same option on every command that reads a vibration record (predict, report, envelope).

RecordFs = Annotated[
    float | None, typer.Option("--fs", help="Sample rate (Hz) where the file does not give it.")
]
RecordUnits = Annotated[
    str | None,
    typer.Option(
        "--units",
        help="The record's unit: g or m/s2 (default: the unit its column names carry, else "
        "m/s2, the unit antpoint works in).",
    ),
]
ModelChannel = Annotated[
    str | None, typer.Option("--channel", help="HDF5 channel or .mat variable.")
]
ModelPath = Annotated[
    Path, typer.Option("--model", help="Checkpoint from antpoint train.", show_default=False)
]


class Fault(StrEnum):
    """``simulate --fault``: add a spall to a race, or clear the config's faults."""

    none = "none"
    inner = "inner"
    outer = "outer"


class Side(StrEnum):
    """Which elevation bearing: the measured (left) one or the other."""

    left = "left"
    right = "right"


class WearSide(StrEnum):
    """Which bearings wear: both alike (the paper's assumption), or one of them."""

    both = "both"
    left = "left"
    right = "right"


class BearingPreset(StrEnum):
    """A bearing of the catalogue (:data:`antpoint.physics.bearings.BEARINGS`; a test keeps the
    two alike): the geometry of ``envelope --bearing`` and ``report --bearing``."""

    cwru_6205 = "cwru-6205"
    cwru_6203 = "cwru-6203"
    mfpt = "mfpt"
    rig = "rig"
    antenna = "antenna"


class Duty(StrEnum):
    """How the elevation axis moves while it wears."""

    rotation = "rotation"
    sweep = "sweep"


class Executor(StrEnum):
    """Where the chunks of a dataset build run."""

    local = "local"
    dask = "dask"


class Device(StrEnum):
    """Where torch trains: CUDA when present (auto), or the one named."""

    auto = "auto"
    cpu = "cpu"
    cuda = "cuda"


class InputKind(StrEnum):
    """What the network reads per frame: the ten features, or the raw samples."""

    features = "features"
    raw = "raw"


class FeatureSet(StrEnum):
    """The ten features per frame (antpoint.signal.features.FEATURE_SETS)."""

    ap10_v1 = "ap10-v1"
    ap10_v2 = "ap10-v2"


class StopOn(StrEnum):
    """The validation loss early stopping watches: the whole loss, or the axis error's MSE."""

    sum = "sum"
    mse = "mse"


# A range may not expand to more elevations than this (a typo like 0:85:0.0001 is not a plot).
_MAX_ELEVATIONS = 10_000


def parse_elevations(text: str) -> np.ndarray:
    """``'10,30,60'``, ``'5:85:5'`` (stop included when on the grid) or a mix, in degrees."""
    values: list[float] = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise ConfigError(f"--elevation-deg {text!r}: empty item")
        if ":" in item:
            values.extend(_parse_range(item))
        else:
            values.append(_parse_number(item, text))
        if len(values) > _MAX_ELEVATIONS:
            raise ConfigError(f"--elevation-deg {text!r}: more than {_MAX_ELEVATIONS} elevations")
    return np.array(values)


def _parse_range(item: str) -> list[float]:
    parts = item.split(":")
    if len(parts) != 3:
        raise ConfigError(f"--elevation-deg range {item!r}: expected start:stop:step")
    start, stop, step = (_parse_number(p, item) for p in parts)
    if step <= 0 or stop < start:
        raise ConfigError(f"--elevation-deg range {item!r}: expected start <= stop and step > 0")
    # A small slack so that 5:85:5 includes 85 despite rounding.
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > _MAX_ELEVATIONS:
        raise ConfigError(f"--elevation-deg range {item!r}: more than {_MAX_ELEVATIONS} elevations")
    return [start + i * step for i in range(count)]


def _parse_number(text: str, context: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(
            f"--elevation-deg {context!r}: {text.strip()!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise ConfigError(f"--elevation-deg {context!r}: {text.strip()!r} is not a finite number")
    return value


def parse_pair(option: str, text: str) -> list[float]:
    """``'LOW,HIGH'`` -> [low, high], two finite numbers."""
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"{option} {text!r}: expected LOW,HIGH (two numbers)") from None
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{option} {text!r}: expected LOW,HIGH (two finite numbers)")
    return values


IMAGE = "image"  # an output kind: any image type matplotlib writes (.png, .pdf, .svg, ...)
HDF5 = (".h5", ".hdf5")
CHECKPOINT = (".pt", ".pth")


def image_suffixes() -> tuple[str, ...]:
    """The image types matplotlib can write, as suffixes (``.png``, ``.pdf``, ``.svg``, ...)."""
    from matplotlib.figure import Figure

    return tuple(f".{k}" for k in Figure().canvas.get_supported_filetypes())


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_outputs(
    outputs: Sequence[tuple[str, Path | None, str | tuple[str, ...]]],
    inputs: Sequence[tuple[str, Path | None]] = (),
    *,
    force: bool = False,
) -> None:
    """Refuse, before any work, an output that cannot or must not be written.

    ``outputs`` are ``(option, path or None, kind)`` with ``kind`` the suffixes the file may
    have (:data:`HDF5`, :data:`CHECKPOINT`) or :data:`IMAGE`; ``inputs`` are ``(option, path
    or None)``. An output is refused when it is a folder, one of the inputs, or the same file as
    another output, when its suffix names another format, its folder is missing or not
    writable, or it exists and is not a regular file (these always); and when it exists and
    ``force`` is not given.
    """
    given = [(opt, Path(p), kind) for opt, p, kind in outputs if p is not None]
    sources = [(opt, Path(p)) for opt, p in inputs if p is not None]
    for i, (opt, path, kind) in enumerate(given):
        if path.is_dir():
            raise ConfigError(f"{opt} {path}: is a folder, expected a file name")
        for in_opt, source in sources:
            if _same_file(path, source):
                raise ConfigError(
                    f"{opt} {path}: is the input {in_opt} {source}; write the output elsewhere"
                )
        for other_opt, other, _ in given[:i]:
            if _same_file(path, other):
                raise ConfigError(f"{opt} {path}: is also {other_opt}; give two different files")
        suffix = path.suffix.lower()
        if kind == IMAGE:
            if suffix not in image_suffixes():
                raise ConfigError(
                    f"{opt} {path}: unknown image type {path.suffix or '(none)'!r}, expected one "
                    "of .png, .pdf, .svg"
                )
        elif suffix not in kind:
            raise ConfigError(
                f"{opt} {path}: the file type {path.suffix or '(none)'!r} is not what this "
                f"output is, expected {' or '.join(kind)}"
            )
        folder = path.parent
        if not folder.is_dir():
            what = "is not a folder" if folder.exists() else "does not exist"
            raise ConfigError(f"{opt} {path}: the folder {folder} {what}")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ConfigError(f"{opt} {path}: the folder {folder} is not writable")
        if path.exists() or path.is_symlink():
            if not path.is_file():
                raise ConfigError(f"{opt} {path}: exists and is not a regular file")
            if not force:
                raise ConfigError(f"{opt} {path}: exists; pass --force to overwrite it")


def check_plot_path(plot: Path, *, force: bool = True) -> None:
    """Refuse a plot path that cannot be written, before any work is done (see
    :func:`check_outputs`; an existing file is refused unless ``force``)."""
    check_outputs([("--plot", plot, IMAGE)], force=force)


def echo_json(obj: Any) -> None:
    """Print ``obj`` as strict JSON on stdout (:func:`antpoint.jsonsafe.dumps`: a NaN or an
    infinity is written as null, said in ``null_reasons``, and warned about on stderr)."""
    import typer

    from antpoint.jsonsafe import dumps

    text, nulls = dumps(obj)
    for line in nulls:
        typer.echo(f"warning: written as null in the JSON, not a finite number: {line}", err=True)
    typer.echo(text)
