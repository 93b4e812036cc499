"""A dataset of one's own antenna (issue 12): the machine from a config file, any numeric config
key drawn per case, an absolute noise floor, the contact stiffness of a changed geometry."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

from antpoint.dataset.build import build_dataset
from antpoint.dataset.chunk import base_config, case_config, native_cases
from antpoint.dataset.sampling import case_parameters
from antpoint.dataset.spec import load_spec, spec_from_toml, spec_to_toml
from antpoint.errors import ConfigError
from antpoint.physics.config import load_config
from antpoint.physics.hertz import bearing_stiffness
from antpoint.physics.simulate import (
    STANDARD_GRAVITY,
    add_noise,
    bearing_frequencies,
    noise_variance,
)
from dataset_fixtures import read_all

#: Another antenna: a bigger, slower bearing on a longer span (not a built-in preset).
AXIS_TOML = """
preset = "antenna"
description = "18 m dish: 18 balls of 1.25 in on a 300 mm pitch circle, L = 5 m"

[bearing]
n_balls = 18
ball_diameter = 31.75e-3
pitch_diameter = 300.0e-3

[structure]
support_distance = 5.0
rotor_mass = 12000.0

[operation]
speed_rpm = 240.0
"""

SPEC_TOML = """
name = "my-axis"
config = "axis.toml"
seed = 3
duration = 0.01
fs = 10000.0
settle = 0.002
channels = ["left_outer_y", "left_pedestal_y"]
noise_floor_g = 0.002
train_fraction = 0.7

[random]
"operation.speed_rpm" = [220.0, 260.0]
"structure.unbalance_eccentricity" = [5e-5, 2e-4]
noise_snr_db = [15.0, 25.0]

[subsets.S2]
kind = "outer"
cases = 8
sampling = "lhs"
[subsets.S2.ranges]
defect_angle_deg = [200.0, 340.0]
defect_width_mm = [0.5, 4.0]
defect_depth_mm = [0.05, 0.5]

[subsets.S3]
kind = "wear"
cases = 6
sampling = "uniform"
wear_side = "left"
[subsets.S3.ranges]
wear_hours = [1000.0, 15000.0]
"""


@pytest.fixture()
def spec_file(tmp_path):
    (tmp_path / "axis.toml").write_text(AXIS_TOML)
    path = tmp_path / "spec.toml"
    path.write_text(SPEC_TOML)
    return path


def test_a_spec_takes_its_machine_from_a_config_file_beside_it(spec_file):
    spec = load_spec(spec_file)
    assert spec.preset is None and spec.config == "axis.toml"
    assert spec.machine == load_config(path=spec_file.parent / "axis.toml")
    assert spec.machine["bearing"]["n_balls"] == 18
    # The canonical text names the file and fingerprints what it held.
    text = spec_to_toml(spec)
    assert 'config = "axis.toml"' in text and f'config_sha256 = "{spec.machine_sha256}"' in text
    # Read back against a changed config, the fingerprint catches it.
    (spec_file.parent / "axis.toml").write_text(AXIS_TOML.replace("240.0", "250.0"))
    with pytest.raises(ConfigError, match="not the configuration this spec was written with"):
        spec_from_toml(text, base_dir=spec_file.parent)


def test_a_changed_geometry_gets_its_own_contact_stiffness(spec_file):
    machine = load_spec(spec_file).machine
    b = machine["bearing"]
    # Not the antenna bearing's 1.903e10 N/m^1.5: the Hertz stiffness of 18 balls of 31.75 mm.
    expected = bearing_stiffness(b["ball_diameter"], b["pitch_diameter"], b["contact_angle_deg"])
    assert b["contact_stiffness"] == pytest.approx(expected, rel=1e-12)
    assert not math.isclose(b["contact_stiffness"], 1.903e10, rel_tol=0.01)
    assert "Hertz" in machine["derived"]["bearing.contact_stiffness"]
    # An explicit value wins.
    path = spec_file.parent / "explicit.toml"
    path.write_text(AXIS_TOML.replace("[bearing]\n", "[bearing]\ncontact_stiffness = 1.5e10\n"))
    explicit = load_config(path=path)
    assert explicit["bearing"]["contact_stiffness"] == 1.5e10 and "derived" not in explicit


def test_drawn_config_keys_land_in_params_within_their_ranges(spec_file, tmp_path):
    spec = load_spec(spec_file)
    out = tmp_path / "d.h5"
    build_dataset(spec, out, threads=1, chunk=4)
    with h5py.File(out, "r") as h5:
        assert json.loads(h5.attrs["config_json"])["bearing"]["n_balls"] == 18
        for name in ("S2", "S3"):
            g = h5[name]
            for key, (lo, hi) in spec.random.items():
                values = g[f"params/{key}"][:]
                assert np.all((values >= lo) & (values <= hi)), key
                if lo < hi:
                    assert np.ptp(values) > 0, key  # drawn, not fixed
            assert g.attrs["noise_floor_g"] == 0.002


def test_each_case_follows_its_own_drawn_values(spec_file):
    spec = load_spec(spec_file)
    s3 = spec.subset("S3")
    base = base_config(spec)
    params = case_parameters(spec, s3, np.arange(s3.cases))
    cases, _ = native_cases(spec, s3, np.arange(s3.cases))
    for i, case in enumerate(cases):
        p = {k: float(v[i]) for k, v in params.items()}
        cfg = case_config(base, s3.kind, p, s3)
        speed = p["operation.speed_rpm"]
        assert case["operation"]["shaft_speed"] == pytest.approx(speed * math.pi / 30)
        assert bearing_frequencies(cfg).shaft == pytest.approx(speed / 60)
        assert case["structure"]["unbalance_eccentricity"] == p["structure.unbalance_eccentricity"]
    # The wear of a case follows its speed: an hour of rotation at a faster speed is more
    # rolling, and wears deeper (per case, with the same hours).
    same_hours = {**{k: float(v[0]) for k, v in params.items()}, "wear_hours": 5000.0}
    slow = case_config(base, "wear", {**same_hours, "operation.speed_rpm": 220.0}, s3)
    fast = case_config(base, "wear", {**same_hours, "operation.speed_rpm": 260.0}, s3)
    from antpoint.physics.simulate import native_case

    depth = [max(native_case(c)["wear"]["left"]["outer_depth"]) for c in (slow, fast)]
    assert depth[1] > depth[0] * 1.1


def test_the_file_does_not_depend_on_threads_chunks_or_resume(spec_file, tmp_path):
    spec = load_spec(spec_file)
    a, b, c = tmp_path / "a.h5", tmp_path / "b.h5", tmp_path / "c.h5"
    build_dataset(spec, a, threads=1, chunk=3)
    build_dataset(spec, b, threads=2, chunk=16)

    def stop(p):
        if p.computed > 0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        build_dataset(spec, c, chunk=2, progress=stop)
    build_dataset(spec, c, chunk=5, resume=True)
    fa = read_all(a)
    for other in (b, c):
        fo = read_all(other)
        assert fa.keys() == fo.keys()
        for key in fa:
            np.testing.assert_array_equal(fa[key], fo[key], err_msg=key)


@pytest.mark.parametrize(
    "random, message",
    [
        ('"operation.colour" = [1.0, 2.0]', "random.operation.colour: unknown key"),
        ('"bearing.n_balls" = [17.0, 19.0]', "random.bearing.n_balls: an integer key"),
        ('"wear.duty" = [0.0, 1.0]', "random.wear.duty: not a numeric key"),
        ('slip = [0.0, 0.01]\n"operation.slip" = [0.0, 0.01]', "given twice"),
        ('"wear.coefficient" = [-1e-8, 1e-8]', "random.wear.coefficient: the simulator"),
        ('"structure.shaft_stiffness" = [0.0, 1e9]', "random.structure.shaft_stiffness"),
        ("noise_floor_g = [0.001, 0.003]", "noise_floor_g: fixed at 0.002 in the spec and drawn"),
    ],
)
def test_bad_random_keys_are_refused_before_any_file(spec_file, tmp_path, random, message):
    text = SPEC_TOML.replace("[random]\n", f"[random]\n{random}\n")
    path = spec_file.parent / "bad.toml"
    path.write_text(text)
    out = tmp_path / "never.h5"
    with pytest.raises(ConfigError, match=message):
        build_dataset(load_spec(path), out)
    assert not out.exists() and not (tmp_path / "never.h5.partial").exists()


def test_a_noise_floor_is_absolute_and_adds_in_power_to_the_snr_noise():
    rng = np.random.default_rng(0)
    quiet = np.zeros((20000, 2))
    floor = add_noise(quiet, None, rng, floor_g=0.002)
    assert floor.std(axis=0) == pytest.approx(0.002 * STANDARD_GRAVITY, rel=0.02)
    loud = np.sin(np.linspace(0, 400, 20000))[:, None] * np.array([1.0, 10.0])
    both = add_noise(loud, 20.0, np.random.default_rng(1), floor_g=0.002) - loud
    expected = np.sqrt(loud.var(axis=0) / 100.0 + (0.002 * STANDARD_GRAVITY) ** 2)
    np.testing.assert_allclose(both.std(axis=0), expected, rtol=0.03)
    # The variance add_noise draws with, as the race mirror study reads it.
    np.testing.assert_allclose(noise_variance(loud, 20.0, 0.002)[0], expected**2, rtol=1e-12)
    assert not noise_variance(loud, None, None).any()


def test_the_paper_spec_is_what_it_was():
    # Its canonical text (stored in every file, compared on resume) names no config, no noise
    # floor and only the four default random keys.
    text = spec_to_toml(load_spec("paper"))
    assert "config" not in text and "noise_floor_g" not in text
    assert list(load_spec("paper").random) == [
        "slip",
        "cage_phase_deg",
        "cage_phase_right_deg",
        "unbalance_phase_deg",
    ]
    assert load_spec("paper").machine == load_config("antenna")


def test_a_drawn_range_the_simulator_rejects_is_named(spec_file, tmp_path):
    path = spec_file.parent / "slow.toml"
    path.write_text(
        SPEC_TOML.replace(
            '"operation.speed_rpm" = [220.0, 260.0]', '"operation.speed_rpm" = [-10.0, 100.0]'
        )
    )
    with pytest.raises(ConfigError, match="random.operation.speed_rpm: the simulator rejects -10"):
        build_dataset(load_spec(path), tmp_path / "never.h5")
    assert list(tmp_path.glob("never*")) == []
