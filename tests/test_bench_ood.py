"""The out-of-distribution benchmark's held-out records: each at its own shaft speed and with
the noise its spec gives a case, drawn per record where a domain-randomised spec draws it (a
record checked at the nominal speed fails the spectral check for the wrong reason)."""

from types import SimpleNamespace

import numpy as np
import pytest

from antpoint.signal.units import STANDARD_GRAVITY
from bench_modules import bench_module


@pytest.fixture(scope="module")
def bench():
    yield from bench_module("bench_ood")


def _model(spec: str):
    return SimpleNamespace(machine={"spec": spec}, spec=SimpleNamespace(channels=["left_outer_y"]))


def test_records_of_a_drawn_spec_carry_their_own_speed_and_noise(bench):
    records = bench.heldout_records(_model("paper-robust"), 2, 0.02, seed=3)
    assert len(records) == 8  # S0-S3, two each
    speeds = [r["speed"] for r in records]
    assert len(set(speeds)) == len(speeds) and all(225.0 <= s <= 375.0 for s in speeds)
    assert all(0.0 <= r["snr_db"] <= 60.0 and 0.0 <= r["floor_g"] <= 5e-5 for r in records)
    assert len({r["snr_db"] for r in records}) == len(records)
    assert all(r["signal"].shape == (200, 1) for r in records)


def test_records_of_a_fixed_spec_keep_its_speed_and_noise(bench):
    records = bench.heldout_records(_model("paper"), 2, 0.02, seed=3)
    assert {r["speed"] for r in records} == {300.0}
    assert {r["snr_db"] for r in records} == {20.0} and {r["floor_g"] for r in records} == {None}


def test_the_local_noise_holds_the_floor_and_the_snr(bench):
    rng = np.random.default_rng(0)
    silent = np.zeros((20_000, 2))
    floor = bench.local_noise(silent, None, 200, rng, floor_g=1e-3)
    assert floor.std(axis=0) == pytest.approx(1e-3 * STANDARD_GRAVITY, rel=0.03)
    tone = np.sin(2 * np.pi * np.arange(20_000) / 20)[:, None]  # power 0.5 in every 200 samples
    noisy = bench.local_noise(tone, 20.0, 200, rng)
    assert (noisy - tone)[200:-200].var() == pytest.approx(0.5 / 100, rel=0.05)
    assert bench.local_noise(tone, None, 200, rng) is tone  # nothing to add
