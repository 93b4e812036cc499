"""The race mirror study: the search for the closest record a spall on a given race gives, and
its check that a case simulated again is the window the dataset stores."""

import dataclasses

import numpy as np
import pytest

from antpoint.dataset.build import build_dataset
from antpoint.dataset.visibility import twin_without_spall
from antpoint.ml.data import load_dataset
from bench_modules import bench_module
from dataset_fixtures import tiny_spec


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_race_mirror")


def _with_inner_angles(spec):
    """The tiny spec with the inner spall's angle drawn too, as the paper spec draws it."""
    s1 = spec.subset("S1")
    ranges = {**s1.ranges, "defect_angle_deg": (0.0, 360.0)}
    subsets = tuple(
        dataclasses.replace(s, ranges=ranges) if s.name == "S1" else s for s in spec.subsets
    )
    return dataclasses.replace(spec, subsets=subsets)


def _visible(m, indices):
    """The first of ``indices`` whose spall adds more energy than the record holds without it."""
    cases, params, starts = m.cases(np.asarray(indices))
    a = m.run(cases, starts)
    a0 = m.run([twin_without_spall(c) for c in cases], starts)
    for j in range(len(cases)):
        healthy = ((a0[j] - a0[j].mean(axis=0)) ** 2).sum()
        if ((a[j] - a0[j]) ** 2).sum() > healthy:
            return int(indices[j]), cases[j], int(starts[j]), a[j], a0[j]
    raise AssertionError("no case of these shows its spall")


def test_given_a_spall_of_the_same_race_the_search_finds_it_again(study):
    m = study.Mirrors(tiny_spec(), "S2", threads=1, race="outer")
    _, case, start, a, a0 = _visible(m, range(10))
    f = case["faults"][0]
    # Started off the truth: 0.2 degree away, 15 % wider, 20 % shallower.
    off = m.mirror(case, f["angle"] + 0.2 * study.DEG, 1.15 * f["width"], 0.8 * f["depth"])
    var = a.var(axis=0) / 100.0  # 20 dB
    d2, angle, _, _ = m.search(off, start, a, a0, var)
    assert np.sqrt(d2) < 0.5  # the records agree far inside the noise
    assert abs(angle - f["angle"]) < 0.02 * study.DEG


def test_one_ball_pass_over_an_outer_spall_is_one_over_an_inner_spall(study):
    # The core's spall is an extra clearance while a ball is inside it (NOTES item 7): a ball
    # that crosses one outer race spall once gives the record of one inner race spall that the
    # same ball enters and leaves at the same instants, with the same drop.
    m = study.Mirrors(tiny_spec(), "S2", threads=1)  # outer spalls, mirrored on the inner race
    assert m.race == "inner"
    _, case, start, a, a0 = _visible(m, range(10))
    d2, *_ = m.search(case, start, a, a0, a.var(axis=0) / 100.0)
    assert np.sqrt(d2) < 0.5


def test_the_study_checks_that_the_simulation_gives_the_stored_window(study, tmp_path):
    spec = _with_inner_angles(tiny_spec())
    path = tmp_path / "tiny.h5"
    build_dataset(spec, path, threads=1, chunk=8)
    data = load_dataset(path)
    m = study.Mirrors(spec, "S1", threads=1)
    i, *_ = _visible(m, range(12))
    stored = data.subsets["S1"].signals[[i]].astype(float)
    (row,) = study.study(m, np.array([i]), stored)
    assert row["case"] == i and np.isfinite(row["dprime"]) and row["dprime"] >= 0
    assert row["mismatch_db"] <= 0.5  # the best mirror is no worse than no spall at all
    with pytest.raises(SystemExit, match="does not give the stored record"):
        study.study(m, np.array([i]), 1.01 * stored)
    out = {"subsets": {"S1": {"read right": {"summary": study.summary([row]), "rows": [row]}}}}
    study.plot(out, str(tmp_path / "mirror.png"))
    assert (tmp_path / "mirror.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
