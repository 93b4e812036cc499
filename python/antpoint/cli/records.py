"""Reading a user's vibration record in a model's channel order: shared by ``predict`` and
``report``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from antpoint.errors import ConfigError, InputFileError
from antpoint.signal.csvfile import forget as forget_csv_tables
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
    rate, a description and the shaft speed the file gives (or None); see
    :func:`read_named_channels`."""
    return read_named_channels(file, channels, fs, columns, channel)[:4]


def read_named_channels(
    file: Path,
    channels: tuple[str, ...],
    fs: float | None,
    columns: list[str],
    channel: str | None,
):
    """The record's signal(s) in the model's channel order, as (samples, channels), its sample
    rate, a description, the shaft speed the file gives (or None) and the names of the columns
    or channels read (their unit may be in the name).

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
    if channel is not None and (suffix in CSV_SUFFIXES or str(file) == "-"):
        raise ConfigError(
            "--channel picks an HDF5 channel or a MATLAB variable; map a CSV file's columns "
            "with --column NAME=CHANNEL"
        )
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
    forget_csv_tables()
    source = sigs[0].source if len(sigs) == 1 else str(file)
    names = [s.channel for s in sigs]
    return np.stack([s.signal for s in sigs], axis=-1), sigs[0].fs, source, sigs[0].rpm, names
