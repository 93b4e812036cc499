"""How much of a case's fault its record shows: the ``fault_visibility_db`` and
``wear_depth_um`` labels.

A spall that no ball rolls over during the record leaves the vibration exactly as it is without
it (about half of the inner race cases of the ``paper`` spec: the defect turns 36 degrees in 20 ms
and may stay out of the load zone), and light wear changes the vibration little.

``fault_visibility_db`` is what a spall adds, measured against the case's **twin without the
spall**: the same case (machine, speed, slip, phases, wear, RK4 step) simulated alongside with no
spall. With a the clean acceleration of the recorded channels and a0 that of the twin, each
with its mean over the record removed (an offset is not vibration),

    fault_visibility_db = 10 log10( sum (a - a0)^2 / sum a0^2 )

summed over the samples and the recorded channels, before any noise: the energy the spall adds
to the record against the energy of the record without it. A spall never touched gives exactly
0 energy (the core is deterministic), stored as :data:`FLOOR_DB`, and so does a case without a
spall (not simulated twice); the label is clipped to +-200 dB.

Wear is not measured so: a worn raceway changes the whole vibration a little (against an unworn
twin, the difference stays within a few dB of the healthy energy from 2000 h to 15,000 h, and is
not monotonic in the hours); what tells it from a healthy record is how deep it is.
``wear_depth_um`` is the depth of the most worn bearing's raceways at the bottom of the load
zone, the largest inner race depth plus the largest outer race depth of its wear profiles
(micrometres; 0 unworn): 3.3 um after 3000 h at 300 r/min on the ``antenna`` preset, in
proportion to the hours and the speed under continuous rotation. It is read from the profiles
the case ran with, so it holds for any duty, load or speed.

The kind a model learns follows from the two (:mod:`antpoint.ml.kinds`; measured in
docs/learning.md). The twin is a pure function of the case, so the labels are the same
whatever the chunk, thread count or resume, like every other array of a dataset file.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from antpoint.physics.simulate import simulate_batch

if TYPE_CHECKING:
    from threading import Event

    from antpoint.native_types import NativeCase

#: The labels' names under ``labels/``.
LABEL = "fault_visibility_db"
WEAR_LABEL = "wear_depth_um"
LABELS = (LABEL, WEAR_LABEL)

#: The value of a record identical to its healthy twin (10 log10 of 1e-20).
FLOOR_DB = -200.0


def cut_records(x: np.ndarray, starts: np.ndarray, samples: int) -> np.ndarray:
    """(cases, context samples, ...) -> (cases, samples, ...): each case's stored record, the
    ``samples`` from its start (the spec's ``context`` and ``record_start_s``)."""
    index = np.asarray(starts)[:, None] + np.arange(samples)[None, :]
    return x[np.arange(x.shape[0])[:, None], index]


def twin_without_spall(case: NativeCase) -> NativeCase:
    """The same core case without its spalls (its wear, if any, kept)."""
    twin = copy.copy(case)  # the arrays are shared, not changed
    twin["faults"] = []
    return twin


def wear_depth_um(case: NativeCase) -> float:
    """The most worn bearing's inner plus outer raceway depth (um); 0 for an unworn case."""
    depths = [
        float(np.max(p["inner_depth"], initial=0.0)) + float(np.max(p["outer_depth"], initial=0.0))
        for p in case["wear"].values()
    ]
    return 1e6 * max(depths, default=0.0)


def visibility_labels(
    cases: list[NativeCase],
    measured: np.ndarray,
    columns: list[int],
    ok: np.ndarray,
    threads: int | None = None,
    cancel: Event | None = None,
    record: tuple[np.ndarray, int] | None = None,
) -> dict[str, np.ndarray]:
    """Both labels of the given cases (NaN where a case did not run): see the module.
    ``record`` (each case's start sample, the record's length): the part of a longer
    simulated context that the case stores, compared alone (the spec's ``context``)."""
    depth = np.array([wear_depth_um(c) for c in cases], dtype=float)
    depth[~np.asarray(ok, dtype=bool)] = np.nan
    visible = fault_visibility_db(cases, measured, columns, ok, threads, cancel, record)
    return {LABEL: visible, WEAR_LABEL: depth}


def fault_visibility_db(
    cases: list[NativeCase],
    measured: np.ndarray,
    columns: list[int],
    ok: np.ndarray,
    threads: int | None = None,
    cancel: Event | None = None,
    record: tuple[np.ndarray, int] | None = None,
) -> np.ndarray:
    """The label of each case (NaN where the case or its twin did not run).

    ``cases`` are the core cases as they ran (a retried one with its halved step),
    ``measured`` their clean accelerations of the recorded channels (cases, samples, channels)
    and ``columns`` those channels' indices among the core's degrees of freedom.
    """
    out = np.full(len(cases), np.nan)
    todo = [i for i in np.flatnonzero(ok) if cases[i]["faults"]]
    out[[i for i in np.flatnonzero(ok) if not cases[i]["faults"]]] = FLOOR_DB
    if not todo:
        return out
    twins = [twin_without_spall(cases[i]) for i in todo]
    run = simulate_batch([], native_cases=twins, threads=threads, chunk=len(twins), cancel=cancel)
    healthy = run.acceleration[:, :, columns]
    faulty = np.asarray(measured[todo], dtype=float)
    if record is not None:  # the twin ran the whole context: compare the stored part only
        starts, samples = record
        healthy = cut_records(healthy, np.asarray(starts)[todo], samples)
        faulty = cut_records(faulty, np.asarray(starts)[todo], samples)
    diff = faulty - healthy
    diff -= diff.mean(axis=1, keepdims=True)
    healthy = healthy - healthy.mean(axis=1, keepdims=True)
    added = np.sum(diff**2, axis=(1, 2))
    base = np.sum(healthy**2, axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(base > 0, added / base, np.inf)
    db = np.clip(10.0 * np.log10(np.maximum(ratio, 1e-300)), FLOOR_DB, -FLOOR_DB)
    db[run.status != 0] = np.nan  # a twin that diverged tells nothing
    out[todo] = db
    return out
