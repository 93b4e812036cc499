"""One chunk of a subset: simulate cases ``start..stop``, label them, add their noise.

:func:`compute_chunk` is the unit of work of a build: a pure function of (spec, subset,
start, stop) that touches no file. Its result is the same whichever process, thread count or
chunking computes it, so the local builder and a distributed executor (issue 8) can hand the
same chunks out and write them in any order.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from threading import Event
from typing import TYPE_CHECKING, Any

import numpy as np

from antpoint.build_identity import build_identity
from antpoint.dataset.sampling import case_parameters, noise_rng
from antpoint.dataset.spec import RANDOM_PARAMS, START_KEY, DatasetSpec, SubsetSpec
from antpoint.dataset.visibility import LABELS as VISIBILITY_LABELS
from antpoint.dataset.visibility import cut_records, visibility_labels
from antpoint.physics.axis import axis_error
from antpoint.physics.config import rederive, with_updates
from antpoint.physics.simulate import DOF_NAMES, add_noise, native_case, simulate_batch

if TYPE_CHECKING:
    from antpoint.native_types import NativeCase

AXIS_LABELS = ("tilt_arcsec", "wobble_arcsec", "total_arcsec")
#: Every label of a case: its axis error, and how much of its fault the record can show
#: (:mod:`antpoint.dataset.visibility`).
LABELS = (*AXIS_LABELS, *VISIBILITY_LABELS)

STATUS_OK, STATUS_DROPPED, STATUS_PENDING = 0, 1, -1

# The one bearing the S1/S2 faults are put in: the measured (left) one.
FAULT_SIDE = "left"


@dataclass
class ChunkResult:
    """Cases ``start..stop`` of one subset, ready to be written."""

    subset: str
    start: int
    stop: int
    signals: np.ndarray  # (n, samples, channels) float32, NaN where dropped
    labels: dict[str, np.ndarray]
    params: dict[str, np.ndarray]
    status: np.ndarray  # (n,) int8: 0 ok, 1 diverged twice and dropped
    step: np.ndarray  # (n,) RK4 step actually used (s)
    retried: np.ndarray  # (n,) bool: diverged once and rerun with half the step
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage
    build: str = ""  # antpoint.build_identity of the process that computed it


def _samples(seconds: float, fs: float) -> int:
    return int(math.floor(seconds * fs + 0.5))  # as the core rounds: half away from zero


def record_samples(spec: DatasetSpec) -> int:
    """Samples of the record a case stores."""
    return _samples(spec.duration, spec.fs)


def record_starts(spec: DatasetSpec, params: dict[str, np.ndarray], cases: int) -> np.ndarray:
    """(cases,) the sample at which each case's record starts in its context: drawn
    (``[random] record_start_s``), or the context's last part."""
    last = _samples(spec.simulated_duration, spec.fs) - record_samples(spec)
    if START_KEY not in params:
        return np.full(cases, last, dtype=np.int64)
    starts = np.rint(np.asarray(params[START_KEY], dtype=float) * spec.fs).astype(np.int64)
    return np.clip(starts, 0, last)


def case_noise(
    spec: DatasetSpec, params: dict[str, np.ndarray], j: int
) -> tuple[float | None, float | None]:
    """Case ``j``'s SNR (dB) and noise floor (g) among ``params``: drawn per case where the
    spec's ``[random]`` draws them, else the spec's own."""
    snr = params["noise_snr_db"][j] if "noise_snr_db" in params else spec.noise_snr_db
    floor = params["noise_floor_g"][j] if "noise_floor_g" in params else spec.noise_floor_g
    return snr, floor


def stored_record(
    spec: DatasetSpec,
    subset: SubsetSpec,
    index: int,
    clean: np.ndarray,
    start: int,
    noise: tuple[float | None, float | None],
) -> np.ndarray:
    """The record a build stores for case ``index`` of ``subset``, from its clean simulated
    context (samples, channels): the case's own noise (:func:`case_noise`), set by the whole
    context's power, then the record's part from ``start``."""
    snr, floor = noise
    if snr is not None or floor:
        clean = add_noise(clean, snr, noise_rng(spec, subset, index), floor)
    return clean[start : start + record_samples(spec)]


def base_config(spec: DatasetSpec) -> dict[str, Any]:
    """The spec's machine (its preset or config file, checked) with its record settings."""
    sim = {
        "duration": spec.simulated_duration,
        "fs": spec.fs,
        "settle": spec.settle,
        "settle_step": spec.settle_step,
    }
    return with_updates(spec.machine, simulation=sim)


def case_config(
    base: dict[str, Any], kind: str, p: dict[str, float], subset: SubsetSpec | None = None
) -> dict[str, Any]:
    """The configuration of one case from its parameters: the design, the short-named machine
    state (slip, phases) and any dotted config key drawn in ``[random]`` (built from ``base``,
    not re-checked: the spec's ranges were checked against the core before the build)."""
    operation = {**base["operation"], **{k: p[k] for k in RANDOM_PARAMS if k in p}}
    drawn: dict[str, dict[str, float]] = {}
    for key, value in p.items():
        section, dot, name = key.partition(".")
        if dot:
            drawn.setdefault(section, {})[name] = value
    operation.update(drawn.pop("operation", {}))
    faults = []
    if kind in ("inner", "outer"):
        faults = [
            {
                "side": FAULT_SIDE,
                "race": kind,
                "angle_deg": p["defect_angle_deg"],
                "width_mm": p["defect_width_mm"],
                "depth_mm": p["defect_depth_mm"],
            }
        ]
    # The preset's wear settings (coefficient, hardness, ...) stay; the hours vary and the
    # subset says which bearings wear.
    wear = {**base.get("wear", {}), "hours": p.get("wear_hours", 0.0)}
    if kind == "wear":
        wear["side"] = "both" if subset is None else subset.wear_side
        if subset is not None and subset.wear_duty != "rotation":
            wear["duty"] = subset.wear_duty
            if subset.wear_sweep_deg is not None:
                wear["sweep_deg"] = list(subset.wear_sweep_deg)
    cfg = {**base, "operation": operation, "faults": faults, "wear": wear}
    for section, values in drawn.items():
        cfg[section] = {**base[section], **values}
    if drawn and "derived" in base:
        cfg = rederive(copy.deepcopy(cfg))  # e.g. the stiffness of a drawn ball diameter
    return cfg


def native_cases(
    spec: DatasetSpec, subset: SubsetSpec, indices: np.ndarray, base: dict[str, Any] | None = None
) -> tuple[list[NativeCase], dict[str, np.ndarray]]:
    """The core's case dictionaries and the sampled parameters of the given cases."""
    base = base if base is not None else base_config(spec)
    params = case_parameters(spec, subset, indices)
    cases = []
    for i in range(len(indices)):
        p = {k: float(v[i]) for k, v in params.items()}
        # The wear profiles come from the case's own configuration; the wear model caches them
        # on what they depend on (not the random phases), so a subset computes few of them.
        cases.append(native_case(case_config(base, subset.kind, p, subset)))
    return cases, params


@dataclass
class PreparedChunk:
    """A chunk's cases, ready for the core: the setup stage's result."""

    spec: DatasetSpec
    subset: SubsetSpec
    start: int
    stop: int
    base: dict[str, Any]
    cases: list[NativeCase]
    params: dict[str, np.ndarray]
    #: (cases,) where each case's stored record starts in its simulated context (samples).
    starts: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class IntegratedChunk:
    """A chunk after the core: the integration stage's result."""

    prepared: PreparedChunk
    displacement: np.ndarray
    acceleration: np.ndarray
    status: np.ndarray
    step: np.ndarray
    retried: np.ndarray
    #: The fault's visibility labels (antpoint.dataset.visibility).
    visibility: dict[str, np.ndarray]


def prepare_chunk(spec: DatasetSpec, subset_name: str, start: int, stop: int) -> PreparedChunk:
    """The setup stage of cases ``start..stop``: their parameters and core dictionaries."""
    t0 = time.perf_counter()
    subset = spec.subset(subset_name)
    base = base_config(spec)
    cases, params = native_cases(spec, subset, np.arange(start, stop), base)
    starts = record_starts(spec, params, stop - start)
    timings = {"setup": time.perf_counter() - t0}
    return PreparedChunk(spec, subset, start, stop, base, cases, params, starts, timings)


def integrate_chunk(
    prepared: PreparedChunk, threads: int | None = None, cancel: Event | None = None
) -> IntegratedChunk:
    """The integration stage: the core on ``threads`` threads (the GIL released). A diverged
    case is rerun once with half the RK4 steps. ``cancel`` (set from another thread) stops it
    with SimulationError."""
    t0 = time.perf_counter()
    cases = prepared.cases
    run = simulate_batch([], native_cases=cases, threads=threads, chunk=len(cases), cancel=cancel)
    disp, acc, status, step = run.displacement, run.acceleration, run.status.copy(), run.step.copy()
    failed = np.flatnonzero(status != STATUS_OK)
    retried = np.zeros(len(cases), dtype=bool)
    retried[failed] = True
    ran = list(cases)  # the cases as they last ran (a retried one with its halved step)
    if len(failed):
        halved = [copy.deepcopy(cases[i]) for i in failed]
        for i, case in zip(failed, halved):
            case["integration"]["step"] *= 0.5
            case["integration"]["settle_step"] = 0.5 * case["integration"].get("settle_step", 0.0)
            ran[i] = case
        rerun = simulate_batch(
            [], native_cases=halved, threads=threads, chunk=len(halved), cancel=cancel
        )
        disp[failed], acc[failed] = rerun.displacement, rerun.acceleration
        status[failed], step[failed] = rerun.status, rerun.step
    prepared.timings["integration"] = time.perf_counter() - t0

    # The spall-free twins are core work too: they run here, on the integration threads, not
    # in the finishing stage that overlaps the next chunk's integration.
    t0 = time.perf_counter()
    spec = prepared.spec
    columns = [DOF_NAMES.index(c) for c in spec.channels]
    visibility = visibility_labels(
        ran,
        acc[:, :, columns],
        columns,
        status == STATUS_OK,
        threads,
        cancel,
        record=(prepared.starts, record_samples(spec)),
    )
    prepared.timings["visibility"] = time.perf_counter() - t0
    return IntegratedChunk(prepared, disp, acc, status, step, retried, visibility)


def finish_chunk(run: IntegratedChunk) -> ChunkResult:
    """The last stages: the axis error labels and the measurement noise (float32 signals)."""
    p = run.prepared
    spec, subset, timings = p.spec, p.subset, p.timings
    disp, acc, status = run.displacement, run.acceleration, run.status
    ok = status == STATUS_OK
    n = len(status)

    t0 = time.perf_counter()
    support = p.base["structure"]["support_distance"]
    samples = record_samples(spec)
    labels = {name: np.full(n, np.nan) for name in LABELS}
    if ok.any():  # a dropped case's NaN orbit has no axis error
        orbits = cut_records(disp[ok], p.starts[ok], samples)
        for name, values in zip(AXIS_LABELS, axis_error(orbits, support)):
            labels[name][ok] = values
    timings["axis_error"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    columns = [DOF_NAMES.index(c) for c in spec.channels]
    measured = acc[:, :, columns]
    signals = np.full((n, samples, len(columns)), np.nan, dtype=np.float32)
    params = p.params
    for j in np.flatnonzero(ok):
        noise = case_noise(spec, params, int(j))
        signals[j] = stored_record(spec, subset, p.start + int(j), measured[j], p.starts[j], noise)
    timings["noise"] = time.perf_counter() - t0

    labels.update(run.visibility)

    return ChunkResult(
        subset=subset.name,
        start=p.start,
        stop=p.stop,
        signals=signals,
        labels=labels,
        params=p.params,
        status=np.where(ok, STATUS_OK, STATUS_DROPPED).astype(np.int8),
        step=run.step,
        retried=run.retried,
        timings=timings,
        build=build_identity(),
    )


def compute_chunk(
    spec: DatasetSpec, subset_name: str, start: int, stop: int, threads: int | None = None
) -> ChunkResult:
    """Simulate, label and add noise to cases ``start..stop`` of a subset: the three stages
    (:func:`prepare_chunk`, :func:`integrate_chunk`, :func:`finish_chunk`) one after the other.

    A diverged case is rerun once with half the RK4 step; if it diverges again it is dropped
    (status 1, NaN signals and labels), never kept.
    """
    return finish_chunk(integrate_chunk(prepare_chunk(spec, subset_name, start, stop), threads))
