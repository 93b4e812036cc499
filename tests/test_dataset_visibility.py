"""What a record can show, stored by the build: ``labels/fault_visibility_db`` (the energy a
spall adds against the same case without it) and ``labels/wear_depth_um``."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from antpoint.dataset.build import build_dataset
from antpoint.dataset.chunk import native_cases
from antpoint.dataset.spec import load_spec, scaled
from antpoint.dataset.visibility import FLOOR_DB, twin_without_spall, wear_depth_um
from antpoint.physics.simulate import DOF_NAMES, simulate_batch
from dataset_fixtures import tiny_spec


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    path = tmp_path_factory.mktemp("vis") / "vis.h5"
    spec = tiny_spec()
    build_dataset(spec, path, threads=1, chunk=8)
    return spec, path


def test_the_labels_are_written_for_every_subset(built):
    _, path = built
    with h5py.File(path, "r") as h5:
        for name in ("S1", "S2", "S3"):
            g = h5[name]
            vis, depth = g["labels/fault_visibility_db"][:], g["labels/wear_depth_um"][:]
            assert vis.shape == depth.shape == (g.attrs["n_cases"],)
            assert np.isfinite(vis).all() and np.isfinite(depth).all()
            assert (vis >= FLOOR_DB).all() and (vis <= -FLOOR_DB).all()
        assert (h5["S3/labels/fault_visibility_db"][:] == FLOOR_DB).all()  # no spall there
        assert (h5["S1/labels/wear_depth_um"][:] == 0).all()
        hours, depth = h5["S3/params/wear_hours"][:], h5["S3/labels/wear_depth_um"][:]
        worn = hours > 0
        # Under continuous rotation at one speed the depth grows in proportion to the hours.
        rate = depth[worn] / hours[worn]
        np.testing.assert_allclose(rate, rate[0], rtol=1e-6)
        assert depth[~worn].tolist() == [0.0] * int((~worn).sum())


def test_the_visibility_is_the_energy_the_spall_adds(built):
    spec, path = built
    cols = [DOF_NAMES.index(c) for c in spec.channels]
    with h5py.File(path, "r") as h5:
        for name in ("S1", "S2"):
            labels = h5[f"{name}/labels/fault_visibility_db"][:]
            subset = spec.subset(name)
            for i in (int(np.argmin(labels)), int(np.argmax(labels))):
                cases, _ = native_cases(spec, subset, np.array([i]))
                run = simulate_batch([], native_cases=[cases[0], twin_without_spall(cases[0])])
                a, a0 = run.acceleration[0][:, cols], run.acceleration[1][:, cols]
                d = (a - a0) - (a - a0).mean(axis=0)
                h = a0 - a0.mean(axis=0)
                energy = np.sum(d**2) / np.sum(h**2)
                if energy == 0:  # untouched: the record is the healthy one, bit for bit
                    assert labels[i] == FLOOR_DB
                else:
                    assert labels[i] == pytest.approx(10 * np.log10(energy), abs=1e-9)
                assert wear_depth_um(cases[0]) == 0.0


def test_paper_robust_is_a_builtin_spec_the_core_accepts(tmp_path):
    from antpoint.dataset.build import check_against_core

    spec = load_spec("paper-robust")
    assert spec.names == ("S0", "S1", "S2", "S3")
    assert spec.subset("S0").ranges == {"wear_hours": (0.0, 0.0)}
    for key in ("operation.speed_rpm", "structure.unbalance_eccentricity", "slip",
                "noise_snr_db", "noise_floor_g"):  # fmt: skip
        low, high = spec.random[key]
        assert low < high, key
    check_against_core(spec)
    small = scaled(spec, 0.00025)  # 1 + 4 + 4 + 8 cases
    build_dataset(small, tmp_path / "robust.h5", threads=1)
    with h5py.File(tmp_path / "robust.h5", "r") as h5:
        assert (h5["S0/labels/wear_depth_um"][:] == 0).all()
        speeds = h5["S3/params/operation.speed_rpm"][:]
        assert ((speeds >= 225) & (speeds <= 375)).all() and np.ptp(speeds) > 0
        floors = h5["S1/params/noise_floor_g"][:]
        assert ((floors >= 0) & (floors <= 5e-5)).all()
