"""Read what training needs from an antpoint dataset file (layout: ``docs/dataset_format.md``).

:func:`load_dataset` returns, for each requested subset (S1, S2, S3), the signals of the chosen
channels, the chosen labels and the stored train/test split. :func:`carve_validation` takes a
validation part out of a training split, deterministically, for early stopping, and
:func:`carve_calibration` a calibration part before that (for the calibrated intervals); the
test part is never touched by training.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from antpoint.errors import ConfigError, DatasetError
from antpoint.h5check import dataset, number_attr
from antpoint.limits import check_memory, format_bytes

DATASET_FORMAT = "antpoint-dataset"
DATASET_FORMAT_VERSIONS = (1,)
DEFAULT_TARGETS = ("total_arcsec",)
TARGET_NAMES = ("tilt_arcsec", "wobble_arcsec", "total_arcsec")
VALIDATION_FRACTION = 0.15
#: How many times its signals' size a command needs in memory beyond what it holds when it
#: checks (torch and the libraries are loaded by then: 0.55 GB), measured as the growth of the
#: peak RSS (/usr/bin/time) with the dataset. Training the robust model on two draws of
#: ``paper-robust`` instead of one (163 MB more signals): 1.43 -> 2.16 GB, 4.5 times (the loaded
#: signals, the fit, validation and calibration parts copied out of them for the pooled
#: network and again for each expert, their features in float64). Evaluating the ``paper``
#: model on the ``paper`` dataset instead of a quarter of it (57.6 MB more): 0.85 -> 1.08 GB,
#: 4.1 times (the test windows, their inputs, the baseline's flat features).
TRAINING_COPIES = 5.0
#: With the experts in worker processes beside the main network (train --workers), the workers
#: hold their subsets' signals again, with their parts, and each its own torch and libraries:
#: measured as the growth of the peak RSS summed over the processes, one worker beside the
#: parent, on one and on three draws of ``paper-robust`` (163 and 490 MB of signals): 0.82 and
#: 1.26 GB, so 0.6 GB a worker and 1.4 times the signals, shared by the workers however many
#: they are (each holds only its experts' subsets).
WORKER_COPIES = 1.4
#: With train --augment-snr: each network holds its fit inputs twice (the stored ones, and the
#: epoch's with the re-noised rows made again): the features' inputs are about a third of
#: their signals' size, a raw-window expert's as large as its subsets' signals. Not measured;
#: the bound of the two.
AUGMENT_COPIES = 1.0
WORKER_BYTES = 0.6e9
EVALUATE_COPIES = 5.0
#: The share of each subset's training split kept apart for the calibrated intervals and the
#: out-of-distribution thresholds (antpoint.ml.calibration): never fitted, never early-stopped on.
CALIBRATION_FRACTION = 0.1


@dataclass
class Subset:
    """One subset of a dataset file, reduced to the chosen channels and labels.

    ``signals`` and ``labels`` hold every case of the subset (index = case number), so that the
    stored split indices apply directly; cases outside the split are never used.
    """

    name: str
    fault_kind: str
    signals: np.ndarray  # (cases, samples, channels) float32
    labels: np.ndarray  # (cases, targets) float64, arcsec
    train: np.ndarray  # case indices, int64
    test: np.ndarray
    #: Every per-case parameter of the file (``params/<name>``), float64 over all cases.
    params: dict[str, np.ndarray] = field(default_factory=dict)
    #: Every label of the file (``labels/<name>``), float64 over all cases: the targets and
    #: the others (what the record can show: antpoint.dataset.visibility).
    all_labels: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class Dataset:
    """Subsets that share one sample rate, window length and channel list."""

    path: str
    subsets: dict[str, Subset]
    fs: float
    n_samples: int
    channels: tuple[str, ...]
    targets: tuple[str, ...]
    attrs: dict  # root attributes worth keeping with a model: seed, antpoint_version, noise
    #: The machine the dataset describes (:func:`machine_of`): what a model trained on it knows.
    machine: dict = field(default_factory=dict)
    #: The spec the file was built from, as stored (parsed TOML; empty for a file made by hand).
    spec: dict = field(default_factory=dict)
    #: Every file the subsets were read from (several where :func:`load_datasets` pooled them).
    paths: tuple[str, ...] = ()


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def _names(raw) -> list[str]:
    if isinstance(raw, (str, bytes)):
        return [s.strip() for s in _text(raw).split(",")]
    return [_text(v) for v in np.asarray(raw).ravel()]


def subset_names(path: str | Path) -> list[str]:
    """The subset groups of a dataset file, in file order."""
    with _open(path) as f:
        return _subset_groups(f)


def signals_size(
    paths: Sequence[str | Path],
    subsets: str | Sequence[str] = "all",
    channels: Sequence[str] | None = None,
) -> tuple[int, int]:
    """(cases, bytes) of the float32 signals that loading these subsets of these files would
    hold, from the files' shapes alone: nothing is read. A file that is no dataset raises what
    loading it would; a subset without signals is left to the loader to report."""
    import h5py

    cases = size = 0
    for path in paths:
        with _open(path) as f:
            available = _subset_groups(f)
            for name in _wanted(subsets, available):
                ds = f[name].get("signals") if name in available else None
                if not isinstance(ds, h5py.Dataset) or len(ds.shape) != 3:
                    continue
                n_channels = len(channels) if channels else ds.shape[2]
                cases += ds.shape[0]
                size += ds.shape[0] * ds.shape[1] * n_channels * np.dtype(np.float32).itemsize
    return cases, size


def _wanted(subsets: str | Sequence[str], available: list[str]) -> list[str]:
    """The subset names asked for: "all" is every subset of the file."""
    if isinstance(subsets, str):
        return available if subsets == "all" else [subsets]
    return list(subsets)


def _subset_groups(f) -> list[str]:
    """Every group at the root is a subset (docs/dataset_format.md), with or without its
    signals: one that lacks them is reported when it is asked for, never silently left out."""
    import h5py

    return [k for k in f.keys() if isinstance(f.get(k), h5py.Group)]


def _open(path: str | Path):
    import h5py

    p = Path(path)
    if p.is_dir():
        raise DatasetError(f"{p}: is a folder, expected a dataset file")
    if not p.is_file():
        raise DatasetError(f"{p}: no such dataset file")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise DatasetError(f"{p}: not a readable HDF5 file ({exc})") from None
    fmt = _text(f.attrs.get("format", ""))
    version = f.attrs.get("format_version")
    if fmt != DATASET_FORMAT:
        f.close()
        raise DatasetError(
            f"{p}: not an antpoint dataset (format attribute {fmt!r}, expected "
            f"{DATASET_FORMAT!r}); build one with 'antpoint dataset build'"
        )
    try:
        known = int(np.asarray(version).reshape(())) in DATASET_FORMAT_VERSIONS
    except (TypeError, ValueError):
        known = False
    if not known:
        f.close()
        raise DatasetError(
            f"{p}: dataset format version {version} is not supported (this antpoint reads "
            f"{', '.join(map(str, DATASET_FORMAT_VERSIONS))})"
        )
    if not bool(f.attrs.get("complete", False)):
        f.close()
        raise DatasetError(
            f"{p}: the dataset is not complete (its build was interrupted or is still running); "
            "finish it with 'antpoint dataset build --resume' first"
        )
    return f


def load_dataset(
    path: str | Path,
    subsets: str | Sequence[str] = "all",
    *,
    channels: Sequence[str] | None = None,
    targets: Sequence[str] = DEFAULT_TARGETS,
) -> Dataset:
    """Load subsets of a dataset file.

    Parameters
    ----------
    path : path-like
        The dataset HDF5 file.
    subsets : "all", a subset name, or a list of names
        Which subsets; "all" means every subset in the file.
    channels : list of str, optional
        Channel names (default: every channel of the first subset; the ``paper`` spec records
        the left bearing's vibration: its outer race in x and y and its pedestal in y).
    targets : list of str
        Label names under ``labels/`` (default ``total_arcsec``).

    Raises
    ------
    DatasetError
        Not a dataset, unknown subset/channel/label, an unfinished subset, a split that points at
        a failed case, or subsets that disagree on sample rate or length.
    """
    targets = tuple(targets)
    if not targets:
        raise DatasetError("targets: need at least one label")
    p = Path(path)
    with _open(p) as f:
        available = _subset_groups(f)
        wanted = _wanted(subsets, available)
        if not wanted:
            raise DatasetError(f"{p}: holds no subsets")
        out: dict[str, Subset] = {}
        fs: float | None = None
        n_samples: int | None = None
        if not channels and wanted[0] in available:
            channels = _names(f[wanted[0]].attrs.get("channels", []))
        channels = tuple(channels or ())
        for name in wanted:
            if name not in available:
                raise DatasetError(
                    f"{p}: no subset {name!r}; available: {', '.join(available) or 'none'}"
                )
            try:
                sub, sub_fs = _load_subset(p, f[name], name, channels, targets)
            except (KeyError, TypeError, ValueError, OSError, UnicodeDecodeError) as exc:
                raise DatasetError(f"{p}:{name}: malformed subset ({exc})") from None
            if fs is None:
                fs, n_samples = sub_fs, sub.signals.shape[1]
            elif not math.isclose(sub_fs, fs) or sub.signals.shape[1] != n_samples:
                raise DatasetError(
                    f"{p}: subset {name} has {sub.signals.shape[1]} samples at {sub_fs:g} Hz but "
                    f"{wanted[0]} has {n_samples} at {fs:g} Hz; train them separately"
                )
            out[name] = sub
        seed = number_attr(f.attrs, "seed", str(p), error=DatasetError)
        attrs = {
            "antpoint_version": _text(f.attrs.get("antpoint_version", "")),
            "seed": None if seed is None else int(seed),
            # NaN where the subset is clean: kept as the file says (the checkpoint is no JSON).
            "noise_snr_db": {k: _noise(f[k].attrs, f"{p}:{k}") for k in wanted},
        }
        spec = _stored_spec(f, str(p))
        machine = machine_of(f, str(p), out, spec)
    assert fs is not None and n_samples is not None  # wanted is not empty
    return Dataset(
        str(p), out, fs, n_samples, channels, targets, attrs, machine, spec, paths=(str(p),)
    )


def load_datasets(
    paths: Sequence[str | Path],
    subsets: str | Sequence[str] = "all",
    *,
    channels: Sequence[str] | None = None,
    targets: Sequence[str] = DEFAULT_TARGETS,
    copies: float = 1.0,
    extra_bytes: float = 0.0,
) -> Dataset:
    """Load the same subsets from several files built from one spec with different seeds, and
    pool them: more cases of the same machine and conditions.

    Before anything is read, the signals' size (:func:`signals_size`) times ``copies``, how
    many times the caller will hold them at its peak (training: :data:`TRAINING_COPIES`), and
    ``extra_bytes`` it will need whatever their size (worker processes: :data:`WORKER_BYTES`),
    are checked against the memory free now; a ConfigError says what it would need.

    Each file keeps its own split: a case of a file's test part is never trained on. The
    pooled subset holds the first file's cases, then the second's, and so on, with each file's
    split indices shifted by the cases before it. One path is :func:`load_dataset` itself.

    Raises
    ------
    DatasetError
        What :func:`load_dataset` raises for any file; and files that cannot be pooled: the same
        file twice, the same seed (the same cases twice, so one file's test cases would be the
        other's training cases), another spec or machine, other subsets, sample rate or length.
    """
    if not paths:
        raise DatasetError("give at least one dataset file")
    cases, size = signals_size(paths, subsets, channels)
    held = "" if copies == 1 else f" held {copies:g} times over"
    more = f" and {format_bytes(extra_bytes)} for the worker processes" if extra_bytes else ""
    check_memory(
        copies * size + extra_bytes,
        f"{' + '.join(map(str, paths))}: the signals of {cases:,} cases{held}{more}",
    )
    first = load_dataset(paths[0], subsets, channels=channels, targets=targets)
    parts = [first]
    for path in paths[1:]:
        p = Path(path)
        if subsets == "all" and sorted(subset_names(p)) != sorted(first.subsets):
            raise DatasetError(
                f"{p}: holds subsets {', '.join(subset_names(p))} but {first.path} holds "
                f"{', '.join(first.subsets)}; name the subsets to pool with --subset"
            )
        part = load_dataset(p, list(first.subsets), channels=first.channels, targets=targets)
        _check_poolable(first, part, [d.path for d in parts])
        parts.append(part)
    if len(parts) == 1:
        return first
    # Subset by subset, each file's copy let go once pooled: the peak holds the files once and
    # the largest subset twice, not every file twice.
    names = list(first.subsets)
    pooled = {name: _pool_subset([d.subsets.pop(name) for d in parts]) for name in names}
    machine = {**first.machine, **_trained_ranges(first.machine.get("config"), pooled)}
    attrs = {**first.attrs, "seeds": [d.attrs["seed"] for d in parts]}
    return Dataset(
        first.path,
        pooled,
        first.fs,
        first.n_samples,
        first.channels,
        first.targets,
        attrs,
        machine,
        first.spec,
        paths=tuple(d.path for d in parts),
    )


def _check_poolable(first: Dataset, other: Dataset, earlier: list[str]) -> None:
    where = other.path
    for seen in earlier:
        if Path(seen).resolve() == Path(other.path).resolve():
            raise DatasetError(f"{where}: given twice; name each dataset file once")
    if other.fs != first.fs or other.n_samples != first.n_samples:
        raise DatasetError(
            f"{where}: {other.n_samples} samples at {other.fs:g} Hz, but {first.path} has "
            f"{first.n_samples} at {first.fs:g} Hz; only files of one spec pool"
        )
    for name, sub in other.subsets.items():
        if sub.fault_kind != first.subsets[name].fault_kind:
            raise DatasetError(
                f"{where}: subset {name} is {sub.fault_kind or 'of no kind'}, but "
                f"{first.path}'s is {first.subsets[name].fault_kind or 'of no kind'}"
            )
    if other.machine.get("config_sha256") != first.machine.get("config_sha256"):
        raise DatasetError(
            f"{where}: describes another machine than {first.path} (its configuration "
            "differs); train on files of one machine"
        )
    mine, theirs = _spec_without_counts(first.spec), _spec_without_counts(other.spec)
    if mine != theirs:
        key = next(k for k in sorted(set(mine) | set(theirs)) if mine.get(k) != theirs.get(k))
        raise DatasetError(
            f"{where}: built from another spec than {first.path} ({key}: "
            f"{theirs.get(key, 'absent')} against {mine.get(key, 'absent')}); only files of one "
            "spec, built with different seeds, pool"
        )
    seed, other_seed = first.attrs.get("seed"), other.attrs.get("seed")
    if seed is not None and seed == other_seed:
        raise DatasetError(
            f"{where}: built with the same seed as {first.path} ({seed}), so it holds the same "
            "cases; build it with another --seed"
        )


def _spec_without_counts(spec: dict) -> dict[str, object]:
    """The spec as flat ``a.b.c`` keys, less what may differ between files that pool: the seed
    and each subset's case count (``--scale``)."""
    flat: dict[str, object] = {}

    def walk(prefix: str, value) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}{k}.", v)
        else:
            flat[prefix[:-1]] = value

    walk("", spec)
    return {
        k: v
        for k, v in flat.items()
        if k != "seed" and not (k.startswith("subsets.") and k.endswith(".cases"))
    }


def _pool_subset(parts: list[Subset]) -> Subset:
    offsets = np.cumsum([0] + [s.signals.shape[0] for s in parts[:-1]])
    common_params = set.intersection(*(set(s.params) for s in parts))
    common_labels = set.intersection(*(set(s.all_labels) for s in parts))
    return Subset(
        parts[0].name,
        parts[0].fault_kind,
        np.concatenate([s.signals for s in parts]),
        np.concatenate([s.labels for s in parts]),
        np.concatenate([s.train + o for s, o in zip(parts, offsets, strict=True)]),
        np.concatenate([s.test + o for s, o in zip(parts, offsets, strict=True)]),
        {k: np.concatenate([s.params[k] for s in parts]) for k in sorted(common_params)},
        {k: np.concatenate([s.all_labels[k] for s in parts]) for k in sorted(common_labels)},
    )


#: The unit of every acceleration channel of a dataset (and so of what a model reads).
ACCELERATION_UNIT = "m/s^2"


def _stored_spec(f, where: str) -> dict:
    import tomllib

    spec_text = _text(f.attrs.get("spec", ""))
    try:
        return tomllib.loads(spec_text) if spec_text else {}
    except tomllib.TOMLDecodeError:
        raise DatasetError(f"{where}: the stored spec is not valid TOML") from None


def machine_of(f, where: str, subsets: dict[str, Subset], spec: dict) -> dict:
    """What a dataset says of its machine: the resolved configuration and its sha256, the
    bearing, the shaft speeds its (training) cases ran at, the spec and the noise model.

    Files from before the spec could name a config file carry no ``config_json``; their
    machine is their preset's.
    """
    import json

    from antpoint.dataset.spec import config_sha256
    from antpoint.physics.simulate import bearing_summary

    if "config_json" in f.attrs:
        try:
            config = json.loads(_text(f.attrs["config_json"]))
        except json.JSONDecodeError:
            raise DatasetError(f"{where}: the stored config_json is not valid JSON") from None
    elif isinstance(spec.get("preset"), str):
        from antpoint.physics.config import load_config

        try:
            config = load_config(spec["preset"])
        except ConfigError as exc:
            raise DatasetError(f"{where}: the stored spec's preset: {exc}") from None
    else:
        config = None  # a file made by hand in the documented layout: an unknown machine
    random = spec.get("random", {}) if isinstance(spec.get("random"), dict) else {}

    def noise(key: str):
        return random.get(key, spec.get(key))  # a fixed value, a drawn [low, high], or None

    known = {
        "spec": _text(f.attrs.get("spec_name", spec.get("name", ""))),
        "seed": spec.get("seed"),
        "noise": {"snr_db": noise("noise_snr_db"), "floor_g": noise("noise_floor_g")},
    }
    if config is None:
        return {**known, "preset": None, "config": None, "config_sha256": None, "bearing": None,
                "speed_rpm_range": None}  # fmt: skip
    return {
        **known,
        "preset": config.get("preset"),
        "config": config,
        "config_sha256": config_sha256(config),
        "bearing": bearing_summary(config),
        **_trained_ranges(config, subsets),
    }


def _trained_ranges(config: dict | None, subsets: dict[str, Subset]) -> dict:
    """The shaft speeds and the drawn configuration the training cases span."""
    if config is None:
        return {}
    speeds = [
        s.params["operation.speed_rpm"][s.train]
        for s in subsets.values()
        if "operation.speed_rpm" in s.params
    ]
    speed = config["operation"]["speed_rpm"]
    low, high = (
        (float(min(v.min() for v in speeds)), float(max(v.max() for v in speeds)))
        if speeds
        else (float(speed), float(speed))
    )
    return {"speed_rpm_range": [low, high], "config_ranges": _config_ranges(subsets)}


def _config_ranges(subsets: dict[str, Subset]) -> dict[str, list[float]]:
    """[low, high] over the training cases of each configuration key the spec draws
    (``section.key``; the speed has ``speed_rpm_range``): the machines the model saw."""
    ranges: dict[str, list[float]] = {}
    for s in subsets.values():
        for key, values in s.params.items():
            if "." not in key or key == "operation.speed_rpm" or s.train.size == 0:
                continue
            v = np.asarray(values)[s.train]
            lo, hi = float(v.min()), float(v.max())
            if key in ranges:
                lo, hi = min(lo, ranges[key][0]), max(hi, ranges[key][1])
            ranges[key] = [lo, hi]
    return ranges


def _load_subset(p: Path, g, name: str, channels, targets) -> tuple[Subset, float]:
    where = f"{p}:{name}"
    if not bool(g.attrs.get("complete", False)):
        raise DatasetError(
            f"{where}: the subset is not complete (build interrupted or still running); "
            "finish it with 'antpoint dataset build' before training"
        )
    file_channels = _names(g.attrs.get("channels", []))
    missing = [c for c in channels if c not in file_channels]
    if missing:
        raise DatasetError(
            f"{where}: no channel {missing[0]!r}; available: {', '.join(file_channels)}"
        )
    for t in targets:
        if f"labels/{t}" not in g:
            have = ", ".join(g["labels"].keys()) if "labels" in g else "none"
            raise DatasetError(f"{where}: no label {t!r}; available: {have}")
    for s in ("split/train", "split/test", "status", *(f"labels/{t}" for t in targets)):
        dataset(g, s, where, ndim=1, error=DatasetError)
    ds = dataset(g, "signals", where, error=DatasetError)
    if ds.ndim != 3 or ds.shape[2] != len(file_channels):
        raise DatasetError(
            f"{where}: 'signals' has shape {ds.shape}; expected (cases, samples, "
            f"{len(file_channels)} channels)"
        )
    # One channel at a time: h5py reads a plain slice efficiently, chunk by chunk.
    cols = [file_channels.index(c) for c in channels]
    signals = np.stack([ds[:, :, j] for j in cols], axis=-1).astype(np.float32, copy=False)
    labels = np.stack([np.asarray(g[f"labels/{t}"][()], dtype=float) for t in targets], axis=-1)
    status = np.asarray(g["status"][()])
    train = np.asarray(g["split/train"][()], dtype=np.int64)
    test = np.asarray(g["split/test"][()], dtype=np.int64)
    n = signals.shape[0]
    for part, idx in (("train", train), ("test", test)):
        if idx.size == 0:
            raise DatasetError(f"{where}: split/{part} is empty")
        if idx.min() < 0 or idx.max() >= n:
            raise DatasetError(f"{where}: split/{part} holds a case index outside 0..{n - 1}")
        bad = idx[status[idx] != 0]
        if bad.size:
            raise DatasetError(f"{where}: split/{part} holds case {bad[0]} whose status is not 0")
        if not (np.isfinite(labels[idx]).all() and np.isfinite(signals[idx]).all()):
            raise DatasetError(f"{where}: split/{part} holds a case with NaN signal or label")
    if np.intersect1d(train, test).size:
        raise DatasetError(f"{where}: split/train and split/test share cases")
    fs = number_attr(g.attrs, "fs", where, positive=True, error=DatasetError)
    if fs is None:
        raise DatasetError(f"{where}: no sample rate (attribute 'fs')")
    kind = _text(g.attrs.get("fault_kind", ""))
    params = {}
    if "params" in g:
        for key in g["params"]:
            values = dataset(g["params"], key, f"{where}:params", ndim=1, error=DatasetError)
            if values.dtype.kind not in "fiu":
                raise DatasetError(f"{where}: params/{key} is not numeric")
            params[key] = np.asarray(values[()], dtype=float)
    all_labels = {}
    for key, values in g["labels"].items():  # the targets were checked; the others are extras
        if getattr(values, "shape", None) == (n,) and values.dtype.kind in "fiu":
            all_labels[key] = np.asarray(values[()], dtype=float)
    return Subset(name, kind, signals, labels, train, test, params, all_labels), fs


def _noise(attrs, where: str) -> float:
    raw = np.asarray(attrs.get("noise_snr_db", math.nan))
    if raw.size != 1 or raw.dtype.kind not in "fiu":
        raise DatasetError(f"{where}: the attribute 'noise_snr_db' must be one number")
    return float(raw.reshape(()))


def noise_levels(data: Dataset, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Subset ``name``'s relative SNR (dB; NaN: none) and absolute noise floor (g) for every
    case: the rule of antpoint.dataset.chunk.case_noise, as arrays over a loaded subset. Drawn
    per case where the spec's ``[random]`` drew them (``params/``), else the spec's own."""
    sub = data.subsets[name]
    n = sub.signals.shape[0]
    snr = sub.params.get("noise_snr_db")
    if snr is None:
        snr = np.full(n, data.attrs.get("noise_snr_db", {}).get(name, np.nan), dtype=float)
    floor = sub.params.get("noise_floor_g")
    if floor is None:
        floor = np.full(n, float(data.spec.get("noise_floor_g", 0.0) or 0.0))
    return snr, floor


def carve_validation(
    train: np.ndarray, fraction: float = VALIDATION_FRACTION, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Split training indices into (fit, validation), the same way for the same seed.

    The validation part is a random ``fraction`` of the training cases (at least one), drawn
    with its own generator so that it does not depend on anything else the seed drives.
    """
    if not 0.0 < fraction < 1.0:
        raise DatasetError(f"validation fraction must lie in (0, 1), got {fraction}")
    train = np.asarray(train, dtype=np.int64)
    if train.size < 2:
        raise DatasetError(
            f"need at least 2 training cases to carve a validation part, got {train.size}"
        )
    n_val = min(train.size - 1, max(1, round(fraction * train.size)))
    order = np.random.default_rng([seed, 0x5A11D]).permutation(train.size)
    return np.sort(train[order[n_val:]]), np.sort(train[order[:n_val]])


def carve_calibration(
    train: np.ndarray, fraction: float = CALIBRATION_FRACTION, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Split training indices into (rest, calibration), the same way for the same seed.

    The calibration part is a random ``fraction`` of the training cases, drawn with its own
    generator; ``rest`` goes on to :func:`carve_validation`. A split too small to leave two
    cases for fitting and validation gives no calibration part. ``fraction`` 0 gives none.
    """
    if not 0.0 <= fraction < 1.0:
        raise DatasetError(f"calibration fraction must lie in [0, 1), got {fraction}")
    train = np.asarray(train, dtype=np.int64)
    n_cal = min(train.size - 2, round(fraction * train.size))
    if n_cal < 1:
        return np.sort(train), np.empty(0, dtype=np.int64)
    order = np.random.default_rng([seed, 0xCA11B]).permutation(train.size)
    return np.sort(train[order[n_cal:]]), np.sort(train[order[:n_cal]])
