"""Build a dataset file from a spec: chunk by chunk, resumable, never half-written.

The file is written as ``<out>.partial`` and renamed to ``<out>`` only when every subset is
complete (root attribute ``complete = True``). Each case's ``status`` starts at -1 (not
computed); a chunk writes its signals, labels and parameters first, its status last, then
flushes, so after an interrupt every case with a status >= 0 is fully on disk and
``resume=True`` computes exactly the cases still at -1. Since a case's contents are a pure
function of (spec, subset, index) (see :mod:`antpoint.dataset.chunk`), an interrupted and
resumed build equals an uninterrupted one, whatever the chunk size or thread count.

The chunks are computed by an executor (:mod:`antpoint.dataset.executors`: in this process, or
as tasks on a Dask cluster); only this process writes the file, whatever computed them.

An interrupt (Ctrl-C) between chunks leaves the ``.partial`` file consistent. A hard kill in
the middle of an HDF5 flush can leave it unreadable; resuming then says so and asks for
``force=True`` (HDF5 keeps no journal).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from antpoint import __version__, interrupts
from antpoint.atomic import publish
from antpoint.dataset.chunk import (
    LABELS,
    STATUS_DROPPED,
    STATUS_OK,
    STATUS_PENDING,
    ChunkResult,
    base_config,
    case_config,
    record_samples,
)
from antpoint.dataset.executors import Executor, LocalExecutor
from antpoint.dataset.sampling import split_indices
from antpoint.dataset.spec import DatasetSpec, spec_to_toml
from antpoint.errors import ConfigError, DatasetError
from antpoint.limits import check_disk, check_memory, check_number, check_steps, check_threads
from antpoint.physics.simulate import case_size, native_case, validate

try:
    import fcntl
except ImportError:  # not POSIX
    fcntl = None  # type: ignore[assignment]

FORMAT = "antpoint-dataset"
FORMAT_VERSION = 1

# Cases per HDF5 storage chunk of the signals: 64 x 200 x 3 float32 = 150 kB, a good size for
# gzip, and a training loader reads whole blocks of cases.
STORAGE_CHUNK = 64
GZIP_LEVEL = 4


@dataclass
class BuildProgress:
    """Sent after each chunk (and once at the start): cases done of the whole build."""

    subset: str
    done: int
    total: int
    computed: int  # cases computed by this call (not counting those resumed from the file)


@dataclass
class SubsetReport:
    name: str
    cases: int
    ok: int
    dropped: int
    retried: int
    train: int
    test: int


@dataclass
class BuildReport:
    path: Path
    subsets: list[SubsetReport]
    computed: int  # cases simulated by this call
    resumed: int  # cases already in the partial file
    already_complete: bool
    wall_s: float
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage, summed


def partial_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".partial")


# ---------------------------------------------------------------------------- checks


def check_against_core(spec: DatasetSpec) -> None:
    """Run the simulator's own checks on the corners of every subset's ranges before any work.

    Raises ConfigError naming the subset, e.g. a defect wider than the ball spacing.
    """
    base = base_config(spec)
    lows = {k: lo for k, (lo, hi) in spec.random.items()}
    highs = {k: hi for k, (lo, hi) in spec.random.items()}
    # Each drawn key alone first (the others as the machine has them, the first subset's design
    # at mid-range), so that an error names the key of [random] that causes it.
    first = spec.subsets[0]
    middle = {k: 0.5 * (lo + hi) for k, (lo, hi) in first.ranges.items()}
    for key, (lo, hi) in spec.random.items():
        for value in (lo, hi):
            try:
                validate(case_config(base, first.kind, {key: value, **middle}, first))
            except ConfigError as exc:
                raise ConfigError(f"random.{key}: the simulator rejects {value:g}: {exc}") from None
    for s in spec.subsets:
        names = list(s.ranges)
        for corner in itertools.product(*[s.ranges[k] for k in names]):
            design = dict(zip(names, corner))
            for state in (lows, highs):
                try:
                    validate(case_config(base, s.kind, {**state, **design}, s))
                except ConfigError as exc:
                    raise ConfigError(
                        f"subsets.{s.name}.ranges: the simulator rejects the case "
                        f"{_fmt(design)}: {exc}"
                    ) from None
                except ImportError as exc:
                    raise DatasetError(
                        f"subsets.{s.name}: a {s.kind!r} subset needs a module that is not "
                        f"available ({exc})"
                    ) from None


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in values.items())


def _check_options(threads: int | None, chunk: int) -> None:
    if isinstance(chunk, bool) or not isinstance(chunk, int):
        raise ConfigError(f"--chunk {chunk!r}: expected a positive number of cases")
    check_number("chunk", chunk)
    check_threads(threads)


# Bytes per case of the bookkeeping that covers every case of a subset at once: the status,
# the split, the permutation that makes it, and per design parameter the Latin hypercube and
# its scaled copy.
_BOOKKEEPING_BYTES = 40
_DESIGN_BYTES = 24


def check_size(spec: DatasetSpec, chunk: int, folder: Path, already: int = 0) -> None:
    """Refuse a build that does not fit, before any file is touched: a case of more than
    MAX_RK4_STEPS steps, a chunk whose signals do not fit in memory, a design too large to
    draw, or a file larger than the free disk (``already``: bytes of it already written)."""
    case = native_case(base_config(spec))
    size = case_size(case, noise=spec.noise_snr_db is not None)
    samples = size.samples
    largest = max(spec.subsets, key=lambda s: s.cases)
    in_chunk = min(chunk, largest.cases)
    # The core's signals of the chunk, its rerun at half the step, and the stored channels.
    per_case = 2 * size.bytes + samples * len(spec.channels) * 4
    check_memory(in_chunk * per_case, f"{spec.name}: a chunk of {in_chunk} cases")
    check_steps(size.steps, f"{spec.name}: a case of {samples:.3g} samples")
    design = largest.cases * (_BOOKKEEPING_BYTES + _DESIGN_BYTES * len(largest.ranges))
    check_memory(design, f"{spec.name}: the design of the {largest.cases} cases of {largest.name}")
    row = samples * len(spec.channels) * 4 + 8 * (len(LABELS) + len(spec.random) + 4)
    disk = sum(s.cases * (row + 8 * len(s.ranges)) for s in spec.subsets) - already
    check_disk(disk, folder, f"{spec.name}: the {spec.total_cases} cases of {samples:.3g} samples")


def lock_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".lock")


@contextlib.contextmanager
def build_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive OS lock (``flock``) on ``<out>.lock`` for a whole build: a second build
    of the same file, in this process or another, fails at once instead of deleting or
    publishing the first one's ``.partial``. The lock file holds the builder's process id and
    is removed at the end; one left by a killed build holds no lock and is simply reused."""
    if fcntl is None:  # no flock on this platform: no lock
        yield
        return
    path = lock_path(out)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise DatasetError(f"{path}: cannot create the build lock ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 64).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise DatasetError(
                f"{out}: another build of this file is running (process {holder}, lock {path}); "
                "wait for it to end, or stop it"
            ) from None
        # The build that held the lock removes the file before it lets go: if that happened
        # between our open and our flock, ours is a removed file; lock the new one instead.
        try:
            current = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        os.close(fd)


# ---------------------------------------------------------------------------- the file


def _create(path: Path, spec: DatasetSpec) -> None:
    """A fresh partial file: every array allocated, every status -1, complete False."""
    samples, channels = record_samples(spec), len(spec.channels)
    base = base_config(spec)
    try:
        with h5py.File(path, "w") as h5:
            h5.attrs.update(
                {
                    "format": FORMAT,
                    "format_version": FORMAT_VERSION,
                    "antpoint_version": __version__,
                    "spec": spec_to_toml(spec),
                    "spec_name": spec.name,
                    "seed": spec.seed,
                    # The machine the dataset describes, readable without the spec's files.
                    "config_json": json.dumps(base, sort_keys=True),
                    "config_sha256": spec.machine_sha256,
                    "complete": False,
                }
            )
            for s in spec.subsets:
                g = h5.create_group(s.name)
                g.attrs.update(
                    {
                        "fault_kind": s.kind,
                        "n_cases": s.cases,
                        "sampling": s.sampling,
                        "fs": spec.fs,
                        "duration": spec.duration,
                        "settle": base["simulation"]["settle"],
                        # 0: the settle ran at the record's step
                        "settle_step": base["simulation"].get("settle_step", 0.0),
                        "channels": list(spec.channels),
                        "preset": spec.preset or "",
                        "config": spec.config or "",
                        "support_distance": base["structure"]["support_distance"],
                        "noise_snr_db": np.nan if spec.noise_snr_db is None else spec.noise_snr_db,
                        "noise_floor_g": 0.0 if spec.noise_floor_g is None else spec.noise_floor_g,
                        "train_fraction": spec.train_fraction,
                        "complete": False,
                    }
                )
                g.create_dataset(
                    "signals",
                    shape=(s.cases, samples, channels),
                    dtype="float32",
                    chunks=(min(s.cases, STORAGE_CHUNK), samples, channels),
                    compression="gzip",
                    compression_opts=GZIP_LEVEL,
                    shuffle=True,
                    fillvalue=np.nan,
                )
                for name in LABELS:
                    g.create_dataset(
                        f"labels/{name}", shape=(s.cases,), dtype="float64", fillvalue=np.nan
                    )
                for name in [*s.ranges, *spec.random]:
                    g.create_dataset(
                        f"params/{name}", shape=(s.cases,), dtype="float64", fillvalue=np.nan
                    )
                g.create_dataset("step", shape=(s.cases,), dtype="float64", fillvalue=np.nan)
                g.create_dataset("retried", shape=(s.cases,), dtype="int8", fillvalue=0)
                g.create_dataset("status", shape=(s.cases,), dtype="int8", fillvalue=STATUS_PENDING)
    except BaseException:
        path.unlink(missing_ok=True)  # a file that never got its layout is of no use
        raise


def _open_for_resume(path: Path, spec: DatasetSpec) -> h5py.File:
    try:
        h5 = h5py.File(path, "r+")
    except OSError as exc:
        raise DatasetError(
            f"{path}: cannot be resumed, it is not a readable HDF5 file ({exc}); "
            "delete it or build again with --force"
        ) from None
    try:
        check_same_spec(h5, path, spec)
    except BaseException:
        h5.close()
        raise
    return h5


def check_same_spec(h5: h5py.File, path: Path, spec: DatasetSpec) -> None:
    """Raise DatasetError unless the file was written by this format and this exact spec."""
    if h5.attrs.get("format") != FORMAT:
        raise DatasetError(f"{path}: not an antpoint dataset file")
    if h5.attrs.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"{path}: dataset format version {h5.attrs.get('format_version')}, "
            f"this antpoint writes {FORMAT_VERSION}"
        )
    if h5.attrs.get("spec") != spec_to_toml(spec):
        raise DatasetError(
            f"{path}: built from a different spec (or seed or scale) than the one given; "
            "resume with the same --spec, --seed and --scale, or start over with --force"
        )
    if h5.attrs.get("antpoint_version") != __version__:
        raise DatasetError(
            f"{path}: started by antpoint {h5.attrs.get('antpoint_version')}, this is "
            f"{__version__}; the cases would not match: start over with --force"
        )


def _is_complete(path: Path) -> bool:
    try:
        with h5py.File(path, "r") as h5:
            return bool(h5.attrs.get("complete", False))
    except OSError:
        return False


def _write_chunk(h5: h5py.File, r: ChunkResult) -> None:
    g, sl = h5[r.subset], slice(r.start, r.stop)
    g["signals"][sl] = r.signals
    for name, values in r.labels.items():
        g[f"labels/{name}"][sl] = values
    for name, values in r.params.items():
        g[f"params/{name}"][sl] = values
    g["step"][sl] = r.step
    g["retried"][sl] = r.retried.astype(np.int8)
    # The done flags go last: a chunk cut short before this line is simply recomputed.
    g["status"][sl] = r.status
    h5.flush()


def _pending_pieces(status: np.ndarray, chunk: int) -> list[tuple[int, int]]:
    """(start, stop) runs of not-yet-computed cases, each at most ``chunk`` long."""
    pieces: list[tuple[int, int]] = []
    pending = np.flatnonzero(status == STATUS_PENDING)
    if not len(pending):
        return pieces
    breaks = np.flatnonzero(np.diff(pending) != 1) + 1
    for run in np.split(pending, breaks):
        for start in range(int(run[0]), int(run[-1]) + 1, chunk):
            pieces.append((start, min(start + chunk, int(run[-1]) + 1)))
    return pieces


def _finish(h5: h5py.File, spec: DatasetSpec) -> list[SubsetReport]:
    """Write the splits and the counts, then mark every subset and the file complete."""
    reports = []
    for s in spec.subsets:
        g = h5[s.name]
        status = g["status"][:]
        train, test = split_indices(spec, s, status)
        for name, idx in (("train", train), ("test", test)):
            if f"split/{name}" in g:  # a finish that was interrupted before the rename
                del g[f"split/{name}"]
            g.create_dataset(f"split/{name}", data=idx.astype(np.int64))
        rep = SubsetReport(
            name=s.name,
            cases=s.cases,
            ok=int(np.sum(status == STATUS_OK)),
            dropped=int(np.sum(status == STATUS_DROPPED)),
            retried=int(g["retried"][:].sum()),
            train=len(train),
            test=len(test),
        )
        g.attrs.update(
            {"n_ok": rep.ok, "n_dropped": rep.dropped, "n_retried": rep.retried, "complete": True}
        )
        reports.append(rep)
    h5.flush()
    h5.attrs["complete"] = True  # last: only now is the file a dataset
    h5.flush()
    return reports


# ---------------------------------------------------------------------------- the build


def build_dataset(
    spec: DatasetSpec,
    out: str | Path,
    *,
    threads: int | None = None,
    chunk: int = 256,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[BuildProgress], None] | None = None,
    executor: Executor | None = None,
) -> BuildReport:
    """Build (or, with ``resume``, complete) the dataset file ``out`` for ``spec``.

    ``chunk`` cases are simulated per call of the core (the unit of progress and of resume);
    ``threads`` is the core's thread count (None: all cores). An existing complete ``out`` is
    kept unless ``force``; with ``resume`` and the same spec it is reported as done. A
    ``<out>.partial`` left by an interrupted build is completed with ``resume`` and replaced
    with ``force``; otherwise it is an error. The contents depend on the spec only.

    ``executor`` computes the chunks (:mod:`antpoint.dataset.executors`; default: one after
    the other in this process). Whichever it is, only this process writes the file, each
    chunk once at its case indices, so the file does not depend on the executor either.
    """
    t_start = time.perf_counter()
    _check_options(threads, chunk)
    out = Path(out)
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise DatasetError(f"{out}: the folder {folder} does not exist")
    if out.is_dir():
        raise DatasetError(f"{out}: is a folder, expected a file name")
    with build_lock(out):
        return _build_locked(spec, out, threads, chunk, resume, force, progress, executor, t_start)


def _build_locked(
    spec: DatasetSpec,
    out: Path,
    threads: int | None,
    chunk: int,
    resume: bool,
    force: bool,
    progress: Callable[[BuildProgress], None] | None,
    executor: Executor | None,
    t_start: float,
) -> BuildReport:
    partial = partial_path(out)
    folder = out.parent if str(out.parent) else Path(".")
    if out.exists() and not force:
        if resume and _is_complete(out):
            with h5py.File(out, "r") as h5:
                check_same_spec(h5, out, spec)
                reports = _reports_of(h5, spec)
            return BuildReport(
                out, reports, 0, spec.total_cases, True, time.perf_counter() - t_start
            )
        raise DatasetError(f"{out}: exists; pass --force to overwrite it")
    if partial.exists() and not resume and not force:
        raise DatasetError(
            f"{partial}: an interrupted build is there; pass --resume to complete it "
            "or --force to start over"
        )

    check_against_core(spec)  # before any file is touched
    resuming = partial.exists() and resume
    check_size(spec, chunk, folder, already=partial.stat().st_size if resuming else 0)
    executor = executor if executor is not None else LocalExecutor()

    # The executor starts (or connects) before the file is touched: a scheduler that cannot
    # be reached leaves no file behind.
    with executor:
        if partial.exists() and resume:
            h5 = _open_for_resume(partial, spec)
        else:
            partial.unlink(missing_ok=True)
            _create(partial, spec)
            h5 = h5py.File(partial, "r+")

        timings = {
            "setup": 0.0,
            "integration": 0.0,
            "axis_error": 0.0,
            "noise": 0.0,
            "writing": 0.0,
        }
        computed = 0
        with h5:
            statuses = {s.name: h5[s.name]["status"][:] for s in spec.subsets}
            resumed = sum(int(np.sum(v != STATUS_PENDING)) for v in statuses.values())
            done, total = resumed, spec.total_cases
            if progress is not None:
                progress(BuildProgress(spec.subsets[0].name, done, total, 0))
            pieces = [
                (s.name, start, stop)
                for s in spec.subsets
                for start, stop in _pending_pieces(statuses[s.name], chunk)
            ]
            results = executor.results(spec, pieces, threads)
            try:
                for result in results:
                    interrupts.check()  # an interrupt swallowed by h5py or a worker stops here
                    status = statuses[result.subset][result.start : result.stop]
                    if (status != STATUS_PENDING).all():
                        continue  # a chunk a distributed executor delivered twice: written once
                    t0 = time.perf_counter()
                    _write_chunk(h5, result)
                    status[:] = result.status
                    timings["writing"] += time.perf_counter() - t0
                    for k, v in result.timings.items():
                        timings[k] = timings.get(k, 0.0) + v
                    n = result.stop - result.start
                    computed += n
                    done += n
                    if progress is not None:
                        progress(BuildProgress(result.subset, done, total, computed))
            finally:
                # Whatever ends the loop: an executor that works ahead stops what it has in
                # flight at once (a generator's cleanup runs on close).
                close = getattr(results, "close", None)
                if close is not None:
                    close()
            t0 = time.perf_counter()
            reports = _finish(h5, spec)
            timings["writing"] += time.perf_counter() - t0
    # Atomic: with --force the old file stays until the new one is whole.
    interrupts.check()
    publish(partial, out)
    return BuildReport(
        out, reports, computed, resumed, False, time.perf_counter() - t_start, timings
    )


def _reports_of(h5: h5py.File, spec: DatasetSpec) -> list[SubsetReport]:
    reports = []
    for s in spec.subsets:
        g = h5[s.name]
        reports.append(
            SubsetReport(
                name=s.name,
                cases=s.cases,
                ok=int(g.attrs["n_ok"]),
                dropped=int(g.attrs["n_dropped"]),
                retried=int(g.attrs["n_retried"]),
                train=len(g["split/train"]),
                test=len(g["split/test"]),
            )
        )
    return reports
