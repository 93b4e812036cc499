"""The calibrated intervals (split conformal), the out-of-distribution detector, the spectral
check of a long record, and the fall-back for checkpoints without them."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from antpoint.ml.calibration import Calibration, coverage, fit_calibration
from antpoint.ml.data import carve_calibration, carve_validation
from antpoint.ml.ood import (
    NOISE_RECORD_FRACTION,
    RECORD_FRACTION,
    WindowDetector,
    WindowVerdict,
    describe,
    fit_detector,
    noise_warning,
    record_out_of_distribution,
    spectral_flatness,
)
from antpoint.ml.spectral_check import spectral_check, spectral_minimum_s


def test_split_conformal_covers_ninety_percent():
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 1, 4000)
    y = p + rng.normal(size=p.size) * (0.02 + 0.1 * p)  # the error grows with the value
    cal = fit_calibration(p[:2000], y[:2000], "total_arcsec", clip_at_zero=True)
    assert cal is not None and len(cal.low) == 4  # Mondrian bins of the predicted value
    c = coverage(cal, p[2000:], y[2000:])
    assert 0.87 <= c <= 0.93
    # Per bin too: the narrow errors near zero get a narrow interval.
    widths = np.diff(cal.interval(np.array([0.05, 0.95])), axis=-1).ravel()
    assert widths[0] < widths[1] / 2
    assert (cal.interval(np.array([0.0, 0.001])) >= 0).all()  # never below zero
    assert fit_calibration(p[:5], y[:5], "t", True) is None  # too few for a finite interval


def test_the_calibration_part_is_apart_from_validation_and_fit():
    train = np.arange(100, 300)
    rest, cal = carve_calibration(train, 0.1, seed=3)
    fit, val = carve_validation(rest, 0.15, seed=3)
    assert cal.size == 20 and not set(cal) & set(rest)
    assert not set(cal) & (set(fit) | set(val))
    assert np.array_equal(carve_calibration(train, 0.1, seed=3)[1], cal)
    assert carve_calibration(train[:2], 0.1)[1].size == 0


def test_the_detector_threshold_and_its_measured_rate():
    rng = np.random.default_rng(1)
    # Frame features (n, frames, channels, 10), positive where the features are.
    ref = np.abs(rng.normal(1.0, 0.2, size=(600, 7, 1, 10)))
    held = np.abs(rng.normal(1.0, 0.2, size=(400, 7, 1, 10)))
    det = fit_detector(ref, held)
    windows = np.zeros((2000, 200, 1))  # a detector without the noise test never reads them
    v = det.verdict(np.abs(rng.normal(1.0, 0.2, size=(2000, 7, 1, 10))), windows)
    assert v.method == "knn+level" and v.noise is None
    assert v.flagged.mean() < 0.03
    assert det.info["window_false_alarm"] < 0.03 and det.info["n_reference"] == 600
    loud = np.abs(rng.normal(1.0, 0.2, size=(200, 7, 1, 10)))
    loud[..., 0] *= 9.80665  # only the level changes: the ratio features are the same
    v = det.verdict(loud, windows[:200])
    assert v.level is not None and v.level_offset is not None
    assert v.level.mean() > 0.9
    assert np.median(v.level_offset) == pytest.approx(math.log10(9.80665), 0.1)


def _rings(n: int, rng, noise) -> np.ndarray:
    """(n, 200, 2) windows of the fixtures' decaying 3 kHz impacts every 5 ms from a random
    start, with white noise of this RMS (one figure, or one per window) on each channel."""
    from ml_fixtures import impact_train

    rms = np.broadcast_to(noise, (n,))
    out = np.empty((n, 200, 2))
    for i in range(n):
        out[i] = impact_train(1.0, 50, rng)[:, None] + rms[i] * rng.normal(size=(200, 2))
    return out


def test_spectral_flatness_is_that_of_noise_for_noise_and_low_for_a_machine():
    rng = np.random.default_rng(3)
    white = spectral_flatness(rng.normal(size=(2000, 200, 1)))
    assert np.mean(white) == pytest.approx(math.exp(-np.euler_gamma), abs=0.01)
    struck = spectral_flatness(_rings(200, rng, noise=0.01))
    assert np.median(struck) < 0.05
    # The smallest over the channels: one clean channel is enough to show the vibration.
    ring = _rings(50, rng, 0.01)[..., :1]
    both = np.concatenate([rng.normal(size=(50, 200, 1)), ring], 2)
    assert np.allclose(spectral_flatness(both), spectral_flatness(ring))
    # A silent channel is no evidence of noise; a constant offset is not either.
    assert (spectral_flatness(np.full((3, 200, 1), 2.0)) == 0).all()


def test_the_noise_test_flags_windows_buried_in_noise_at_its_measured_rate():
    rng = np.random.default_rng(5)
    ref = np.abs(rng.normal(1.0, 0.2, size=(600, 7, 2, 10)))
    held_windows = _rings(400, rng, noise=rng.uniform(0.0, 0.1, 400))
    held = np.abs(rng.normal(1.0, 0.2, size=(400, 7, 2, 10)))
    det = fit_detector(ref, held, heldout_flatness=spectral_flatness(held_windows))
    assert det.method == "knn+level+flatness" and det.noise_threshold is not None
    held_flatness = spectral_flatness(held_windows)
    assert det.noise_threshold == pytest.approx(np.quantile(held_flatness, 0.9975), rel=0.1)
    assert det.info["noise_false_alarm"] < 0.02
    features = np.abs(rng.normal(1.0, 0.2, size=(300, 7, 2, 10)))
    like = det.verdict(features, _rings(300, rng, noise=rng.uniform(0.0, 0.1, 300)))
    buried = det.verdict(features, _rings(300, rng, noise=10.0))  # about 30 dB under the rings
    assert like.noise is not None and buried.noise is not None
    assert like.noise.mean() < 0.02
    assert buried.noise.mean() > 0.95
    # Counted apart from the first two tests, with a share of its own in the record rule.
    assert np.array_equal(buried.flagged, like.flagged)  # the same features, the same flags
    assert record_out_of_distribution(buried.flagged, buried.noise)
    assert any("mostly noise" in r for r in describe(buried))
    assert noise_warning(buried) is None  # the verdict says it: no warning besides
    assert noise_warning(like) is None
    # Stored and read back: the checkpoint's header carries the threshold.
    header, arrays = det.to_extension()
    assert header["version"] == 3 and header["noise_threshold_flatness"] == det.noise_threshold
    back = WindowDetector.from_model(SimpleNamespace(extensions={"ood": header}, arrays=arrays))
    assert back is not None and back.noise_threshold == det.noise_threshold


def test_a_version_1_detector_loads_without_the_noise_test():
    rng = np.random.default_rng(6)
    det = fit_detector(
        np.abs(rng.normal(1.0, 0.2, size=(100, 7, 1, 10))),
        np.abs(rng.normal(1.0, 0.2, size=(100, 7, 1, 10))),
        heldout_flatness=rng.uniform(0, 0.1, 100),
    )
    header, arrays = det.to_extension()
    header["version"] = 1
    del header["noise_threshold_flatness"]
    old = WindowDetector.from_model(SimpleNamespace(extensions={"ood": header}, arrays=arrays))
    assert old is not None and old.noise_threshold is None and old.method == "knn+level"
    header["version"] = 4  # a later format this version cannot read: the box check instead
    later = SimpleNamespace(extensions={"ood": header}, arrays=arrays)
    assert WindowDetector.from_model(later) is None


def test_the_record_rule():
    assert not record_out_of_distribution(np.array([True] + [False] * 9))
    assert record_out_of_distribution(np.array([True] * 3 + [False] * 7))
    assert record_out_of_distribution(np.array([True]))
    assert RECORD_FRACTION == 0.25
    # Windows buried in noise count on their own, from more than 90 % of the record.
    clean = np.zeros(20, dtype=bool)
    assert not record_out_of_distribution(clean, np.array([True] * 18 + [False] * 2))
    assert record_out_of_distribution(clean, np.array([True] * 19 + [False]))
    assert NOISE_RECORD_FRACTION == 0.9


def test_a_record_with_most_of_its_windows_buried_is_warned_not_refused():
    """An intermittent fault's quiet stretches under noise set by its strikes."""
    buried = np.array([True] * 10 + [False] * 2)
    verdict = WindowVerdict(np.zeros(12, dtype=bool), [], "knn+level+flatness", noise=buried)
    assert not record_out_of_distribution(verdict.flagged, verdict.noise)
    assert "10 of 12 window(s) are mostly noise" in str(noise_warning(verdict))
    few = WindowVerdict(verdict.flagged, [], "knn+level+flatness", noise=~buried & buried)
    assert noise_warning(few) is None
    assert noise_warning(WindowVerdict(verdict.flagged, [], "knn+level")) is None  # version 1


MACHINE = {
    "bearing": {
        "n_balls": 22,
        "ball_diameter_mm": 38.1,
        "pitch_diameter_mm": 380.0,
        "contact_angle_deg": 0.0,
    },
    "speed_rpm_range": [300.0, 300.0],
}


def _impacts(rate_hz: float, fs: float, seconds: float, rng, shaft_hz: float = 5.0):
    n = int(fs * seconds)
    t = np.arange(n) / fs
    x = 0.05 * rng.normal(size=n) + 0.2 * np.sin(2 * np.pi * shaft_hz * t)
    k = np.arange(60)
    ring = np.exp(-k / 8.0) * np.sin(2 * np.pi * 2500.0 * k / fs)
    for start in np.arange(0, seconds, 1 / rate_hz):
        i = int(start * fs)
        x[i : i + k.size] += ring[: n - i]
    return x[:, None]


def test_the_spectral_check_knows_its_machine():
    rng = np.random.default_rng(2)
    fs = 10_000.0
    assert spectral_minimum_s(MACHINE) == pytest.approx(1.0)  # five turns at 300 r/min
    assert spectral_check(_impacts(49.49, fs, 0.5, rng), fs, MACHINE) is None  # too short
    own = spectral_check(_impacts(49.49, fs, 2.0, rng), fs, MACHINE)  # the antenna's BPFO
    assert own is not None and own.consistent and own.explained[0] == "bpfo"
    other = spectral_check(_impacts(107.4, fs, 2.0, rng, shaft_hz=29.95), fs, MACHINE)
    assert other is not None and not other.consistent  # the CWRU drive end's BPFO
    assert "not the lines of the model's machine" in str(other.reason)
    noise = spectral_check(rng.normal(size=(20_000, 1)), fs, MACHINE)
    assert noise is not None and not noise.consistent and "no line" in str(noise.reason)
    # The unbalance floor: the shaft line 9.8 times below the machine's.
    ref = {"speed_rpm": 300.0, "amplitude_m_s2": [0.2]}
    quiet = spectral_check(_impacts(49.49, fs, 2.0, rng) / 9.80665, fs, MACHINE, None, ref)
    assert quiet is not None and not quiet.consistent and "--units g" in str(quiet.reason)


WIDE = {**MACHINE, "speed_rpm_range": [225.0, 375.0]}  # a domain-randomised model's machine


@pytest.mark.parametrize("rpm", [226.0, 300.0, 374.0])
def test_a_record_of_the_machine_at_any_trained_speed_fits_one_speed(rpm):
    rng = np.random.default_rng(int(rpm))
    bpfo = 49.49 * rpm / 300.0
    verdict = spectral_check(_impacts(bpfo, 10_000.0, 2.0, rng, shaft_hz=rpm / 60.0), 1e4, WIDE)
    assert verdict is not None and verdict.consistent
    assert verdict.speed_rpm is not None and 225.0 * 0.98 <= verdict.speed_rpm <= 375.0 * 1.02


def _antenna_machine(speeds, eccentricity=None):
    from antpoint.physics.config import load_config
    from antpoint.physics.simulate import bearing_summary

    config = load_config("antenna")
    ranges = {"structure.unbalance_eccentricity": eccentricity} if eccentricity else {}
    return config, {
        "config": config,
        "bearing": bearing_summary(config),
        "speed_rpm_range": speeds,
        "config_ranges": ranges,
    }


def _healthy_record(config, rpm: float, eccentricity: float, seconds: float = 2.0):
    from antpoint.physics.dofs import DOF_NAMES
    from antpoint.physics.simulate import simulate

    cfg = {
        **config,
        "faults": [],
        "wear": {**config.get("wear", {}), "hours": 0.0},
        "operation": {**config["operation"], "speed_rpm": rpm},
        "structure": {**config["structure"], "unbalance_eccentricity": eccentricity},
        "simulation": {**config["simulation"], "duration": seconds, "fs": 10_000.0},
    }
    return simulate(cfg, threads=1).acceleration[:, [DOF_NAMES.index("left_outer_y")]]


def test_the_shaft_line_reference_is_the_weakest_unbalance_at_each_speed():
    """Below the support's first resonance the unbalance's 1x acceleration is e w^4: the
    force m e w^2 over a stiffness, times w^2. The reference holds the weakest drawn
    unbalance at both ends of the speeds the check accepts."""
    from antpoint.ml.spectral_check import SPEED_MARGIN, _weakest_line, shaft_line_reference

    config, wide = _antenna_machine([225.0, 375.0], [5e-5, 2e-4])
    ref = shaft_line_reference(wide, ["left_outer_y"], 10_000.0)
    assert ref is not None and ref["spans"] == {"structure.unbalance_eccentricity": [5e-5, 2e-4]}
    assert ref["speeds_rpm"] == pytest.approx(
        [225.0 * (1 - SPEED_MARGIN), 375 * (1 + SPEED_MARGIN)]
    )
    (a0,), (a1,) = ref["weakest_m_s2"]
    exponent = math.log(a1 / a0) / math.log(ref["speeds_rpm"][1] / ref["speeds_rpm"][0])
    assert exponent == pytest.approx(4.0, abs=0.2)
    # Linear in the eccentricity: the machine at its config's 0.1 mm gives twice the weakest.
    _, fixed = _antenna_machine([225.0, 375.0])
    nominal = shaft_line_reference(fixed, ["left_outer_y"], 10_000.0)
    assert nominal is not None
    assert nominal["weakest_m_s2"][1][0] / a1 == pytest.approx(2.0, rel=0.02)
    assert _weakest_line(ref, 300.0)[0] == pytest.approx(
        a0 * (300 / ref["speeds_rpm"][0]) ** exponent, rel=1e-9
    )


def test_the_machine_records_the_configuration_its_spec_drew(tmp_path):
    """Each drawn ``section.key`` of the training cases, over the training split only: the
    machines the shaft line's reference must span (the speed has its own range)."""
    import h5py

    from antpoint.ml.data import load_dataset
    from ml_fixtures import write_dataset

    path = write_dataset(tmp_path / "drawn.h5")
    rng = np.random.default_rng(0)
    with h5py.File(path, "a") as f:
        for name in ("S1", "S2"):
            n = f[name].attrs["n_cases"]
            f[f"{name}/params/structure.unbalance_eccentricity"] = rng.uniform(5e-5, 2e-4, n)
    data = load_dataset(path, "all", channels=("left_outer_y",))
    drawn = np.concatenate(
        [s.params["structure.unbalance_eccentricity"][s.train] for s in data.subsets.values()]
    )
    assert data.machine["config_ranges"] == {
        "structure.unbalance_eccentricity": [drawn.min(), drawn.max()]
    }  # tone_amplitude and the other plain parameters are not configuration keys


@pytest.mark.parametrize("rpm", [230.0, 370.0])
def test_a_record_read_in_the_wrong_unit_has_too_weak_a_shaft_line(rpm):
    """A healthy record of the weakest unbalance at either end of a wide speed range is the
    machine's; the same record in g read as m/s^2 is 9.8 times too weak at its speed. Scaled
    from the slowest speed by w^2 only (the version-1 reference), the fast one would pass."""
    from antpoint.ml.spectral_check import shaft_line_reference

    config, wide = _antenna_machine([225.0, 375.0], [5e-5, 2e-4])
    ref = shaft_line_reference(wide, ["left_outer_y"], 10_000.0)
    x = _healthy_record(config, rpm, 5e-5)
    own = spectral_check(x, 1e4, wide, rpm, ref)
    assert own is not None and own.consistent, own and own.reason
    assert own.shaft_line_ratio is not None and 0.9 < own.shaft_line_ratio < 1.5
    wrong = spectral_check(x / 9.80665, 1e4, wide, rpm, ref)
    assert wrong is not None and not wrong.consistent and "--units g" in str(wrong.reason)
    old = {"speed_rpm": ref["speed_rpm"], "amplitude_m_s2": ref["amplitude_m_s2"]}
    before = spectral_check(x / 9.80665, 1e4, wide, rpm, old)
    assert before is not None and before.consistent == (rpm > 300.0)


def test_lines_that_need_two_shaft_speeds_are_not_the_machines():
    """CWRU 130 (an outer race fault on a motor rig at 1797 r/min): over 225-375 r/min its
    strongest line passes for 2xBPFO at one speed and another line for a fundamental at
    another; no one speed explains both."""
    from antpoint.signal.readers import read_signal
    from cwru_data import CWRU_FS, cwru_dir

    path = cwru_dir() / "130.mat"
    parts = [read_signal(path, fs=1.2e4, channel=f"X130_{p}_time").signal for p in ("DE", "FE")]
    x = np.stack([parts[0], parts[1], parts[0]], axis=1)  # drive end, fan end, drive end
    verdict = spectral_check(x, CWRU_FS["130"], WIDE)
    assert verdict is not None and not verdict.consistent
    assert "different shaft speeds" in str(verdict.reason) and verdict.explained[0] is not None
    given = spectral_check(x, CWRU_FS["130"], WIDE, speed_rpm=300.0)
    assert given is not None and not given.consistent


pytest.importorskip("torch")


def _run(capsys, *args):
    from antpoint.cli.app import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_the_checkpoint_carries_the_calibration_and_the_detector(trained_model):
    from antpoint.ml.checkpoint import load_model

    _, path, _ = trained_model
    p = load_model(path)
    cal = Calibration.from_model(p)
    assert cal is not None and cal.target == "total_arcsec" and cal.level == 0.9
    ood = p.extensions["ood"]
    assert ood["n_heldout"] > 0 and ood["joint_threshold"] > 0
    assert p.arrays["ood/joint_reference"].shape[0] == ood["n_reference"]
    # The healthy machine's unbalance line, from a simulation of the checkpoint's machine at
    # both ends of the speeds the check accepts (its dataset draws 280-320 r/min).
    shaft = ood["shaft_line"]
    low, high = p.machine["speed_rpm_range"]
    assert shaft["speeds_rpm"] == pytest.approx([low * 0.98, high * 1.02])
    assert 0 < shaft["weakest_m_s2"][0][0] < shaft["weakest_m_s2"][1][0]
    assert p.machine["config_ranges"] == {} and shaft["spans"] == {}


def test_an_all_zero_record_is_never_a_negative_error(capsys, tmp_path, trained_model):
    from ml_fixtures import write_csv

    _, path, _ = trained_model
    csv = write_csv(tmp_path / "zero.csv", np.zeros(400))
    code, out, err = _run(capsys, "predict", csv, "--model", path, "--json")
    assert code == 0, err
    d = json.loads(out)
    a = d["axis_error_arcsec"]
    assert min(a["median"], a["p05"], a["interval_90"][0]) >= 0.0
    assert d["in_distribution"] is False
    assert all(r["delta_a_arcsec"] >= 0 for r in d["rows"])


def test_white_noise_is_flagged_with_its_reasons(trained_model):
    from antpoint.ml.predict import predict_record

    model, _, data = trained_model
    s = data.subsets["S1"]
    level = float(np.std(s.signals[s.test[0], :, 0]))
    noise = np.random.default_rng(4).normal(size=20_000) * level  # 2 s: the spectral check too
    p = predict_record(model, noise, 10_000.0)
    d = p.as_dict()
    assert d["in_distribution"] is False
    assert d["out_of_distribution"]["spectral_check"]["run"] is True
    assert any("unlike every training window" in r for r in d["out_of_distribution_reasons"])
    assert any("envelope spectrum" in r for r in d["out_of_distribution_reasons"])
    # Noise alone: nearly every window is as flat as noise, and the reasons say so.
    assert d["out_of_distribution"]["windows_buried_in_noise"] >= 0.9 * d["windows"]
    assert 0 < d["out_of_distribution"]["noise_false_alarm"] < 0.2
    assert any("mostly noise" in r for r in d["out_of_distribution_reasons"])


def test_the_models_own_test_windows_are_rarely_buried_in_noise(trained_model):
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import check_windows

    model, _, data = trained_model
    windows = np.concatenate([s.signals[s.test] for s in data.subsets.values()])
    verdict = check_windows(model, windows, build_inputs(windows, model.spec))
    assert verdict.method == "knn+level+flatness" and verdict.noise is not None
    assert verdict.noise.mean() <= 0.05


def _predict_with_rewritten_model(capsys, tmp_path, trained_model, header, arrays) -> dict:
    """predict --json of one test record of S1 by the trained model with its checkpoint's
    header and arrays rewritten."""
    from ml_fixtures import rewrite_checkpoint, write_csv

    _, path, data = trained_model
    model = rewrite_checkpoint(path, tmp_path / "rewritten.pt", header=header, arrays=arrays)
    s = data.subsets["S1"]
    csv = write_csv(tmp_path / "c.csv", s.signals[s.test[0], :, 0].astype(float))
    code, out, err = _run(capsys, "predict", csv, "--model", model, "--json")
    assert code == 0, err
    return json.loads(out)


def test_a_checkpoint_without_the_extensions_falls_back_to_the_box(capsys, tmp_path, trained_model):
    d = _predict_with_rewritten_model(
        capsys,
        tmp_path,
        trained_model,
        header=lambda h: h.update(extensions={}),
        arrays=lambda a: [a.pop(k) for k in list(a) if k.startswith("ood/")],
    )
    assert d["out_of_distribution"]["method"] == "box"
    assert d["axis_error_arcsec"]["interval_90"] is None
    assert any("no out-of-distribution detector" in w for w in d["warnings"])
    assert any("no calibrated interval" in w for w in d["warnings"])


def test_a_model_too_small_to_calibrate_says_so_not_that_it_is_old(capsys, tmp_path, trained_model):
    """A model trained with the calibration step on too few cases carries the detector but no
    interval: the warning says why, rather than asking to retrain a current checkpoint."""
    d = _predict_with_rewritten_model(
        capsys,
        tmp_path,
        trained_model,
        header=lambda h: h["extensions"].pop("calibration"),
        arrays=lambda a: [a.pop(k) for k in list(a) if k.startswith("calibration/")],
    )
    assert d["axis_error_arcsec"]["interval_90"] is None
    assert d["out_of_distribution"]["method"] != "box"
    warning = next(w for w in d["warnings"] if "no calibrated interval" in w)
    assert "too few calibration cases" in warning and "from before it" not in warning


def test_evaluate_reports_the_coverage(capsys, trained_model, synthetic_dataset):
    _, path, _ = trained_model
    code, out, err = _run(
        capsys, "evaluate", "--model", path, "--dataset", synthetic_dataset, "--json",
        "--no-baseline",
    )  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    for entry in d["subsets"].values():
        # A small synthetic set (a few dozen test cases): the coverage is near 0.9, not at it.
        assert 0.6 <= entry["coverage_90"] <= 1.0
        assert entry["interval_90_mean_width_arcsec"] > 0


def test_evaluates_coverage_is_that_of_the_intervals_predict_gives(tmp_path):
    """For a --log-rms model too, whose inputs hold the logarithm of the frame RMS: the
    localized interval evaluate scores is the one predict gives each test window (evaluate
    once read the features from the raw windows, and scored other intervals)."""
    from antpoint.ml.data import load_dataset
    from antpoint.ml.evaluate import calibration_metrics, evaluate
    from antpoint.ml.predict import predict_record
    from antpoint.ml.train import TrainConfig, train
    from ml_fixtures import write_dataset

    # Enough cases for more calibration windows than the localized interval's neighbours.
    path = write_dataset(tmp_path / "big.h5", {"S1": 1200, "S2": 1000})
    data = load_dataset(path, "all", channels=("left_outer_y",))
    config = TrainConfig(epochs=3, patience=3, seed=0, threads=1, log_rms=True)
    model = train(data, config)
    assert Calibration.from_model(model).localized
    result = evaluate(model, data, baseline=False)
    for name, r in result.subsets.items():
        r = dataclasses.replace(
            r,
            test_idx=r.test_idx[:80],
            y_true=r.y_true[:80],
            y_pred=r.y_pred[:80],
            inputs=r.inputs[:80],
        )
        windows = data.subsets[name].signals[r.test_idx]
        inside = []
        for w, truth in zip(windows, r.y_true[:, 0]):
            p = predict_record(model, w.astype(float), 10_000.0, allow_extrapolation=True)
            low, high = p.as_dict()["axis_error_arcsec"]["interval_90"]
            inside.append(low <= truth <= high)
        scored = calibration_metrics(model, r, windows)
        assert scored["coverage_90"] == pytest.approx(np.mean(inside), abs=1e-12)


def test_the_localized_interval_follows_the_kind_of_window():
    rng = np.random.default_rng(5)
    n = 3000
    kind = rng.integers(0, 2, n)  # two kinds of window, told apart by their features
    features = np.abs(rng.normal(1.0, 0.05, size=(n, 7, 1, 10)))
    features[kind == 1, :, :, 5:] += 1.0
    p = rng.uniform(0.2, 0.8, n)
    y = p + rng.normal(size=n) * np.where(kind == 1, 0.1, 0.01)  # ten times the error
    half = n // 2
    cal = fit_calibration(p[:half], y[:half], "total_arcsec", True, features=features[:half])
    assert cal is not None and cal.localized
    q = cal.local_quantiles(features[half:])
    test_kind = kind[half:]
    assert np.median(q[test_kind == 1]) > 5 * np.median(q[test_kind == 0])
    for k in (0, 1):
        m = test_kind == k
        c = coverage(cal, p[half:][m], y[half:][m], features[half:][m])
        assert 0.86 <= c <= 0.94, (k, c)
    # The global bins alone cover the two kinds unevenly.
    assert coverage(cal, p[half:][test_kind == 0], y[half:][test_kind == 0]) > 0.97


# ------------------------------------------------------------- a --log-rms model's level


@pytest.fixture(scope="module", params=["ap10-v1", "ap10-v2"])
def log_rms_model(request, synthetic_dataset, tmp_path_factory):
    """(model, checkpoint, dataset): the session's model again, trained with --log-rms, on
    either feature set (ap10-v2's DC factor is a positive ratio the summaries log, like the
    shape factor it replaces)."""
    pytest.importorskip("torch")
    from antpoint.ml.checkpoint import load_model, save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train
    from ml_fixtures import TRAIN_EPOCHS

    data = load_dataset(synthetic_dataset, "all", channels=("left_outer_y",))
    config = TrainConfig(epochs=TRAIN_EPOCHS, patience=TRAIN_EPOCHS, threads=1, log_rms=True,
                         features=request.param)  # fmt: skip
    path = save_model(train(data, config), tmp_path_factory.mktemp("logrms") / "m.pt")
    assert load_model(path).spec.feature_set == request.param
    return load_model(path), path, data


def _test_windows(data) -> np.ndarray:
    return np.concatenate([s.signals[s.test] for s in data.subsets.values()])


def test_a_log_rms_models_frame_features_are_those_of_its_windows(log_rms_model):
    """Its inputs hold log10 of the frame RMS; the summaries must read the RMS itself."""
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import frame_features

    model, _, data = log_rms_model
    windows = _test_windows(data)
    inputs = build_inputs(windows, model.spec)
    from_windows = frame_features(windows, model.spec)
    np.testing.assert_allclose(frame_features(windows, model.spec, inputs), from_windows,
                               rtol=1e-5, atol=1e-9)  # fmt: skip
    # What antpoint read before the fix: the logarithm as if it were the RMS.
    blind = frame_features(windows, model.spec, inputs, blind=True)
    np.testing.assert_allclose(blind[..., 0], np.log10(from_windows[..., 0]), atol=1e-5)


def test_a_log_rms_models_detector_sees_a_record_in_the_wrong_unit(log_rms_model):
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import check_windows, frame_features, level_blind, summaries

    model, _, data = log_rms_model
    assert model.extensions["ood"]["version"] == 3 and not level_blind(model)
    windows = _test_windows(data)
    # The level reference is the training windows' mean log10 RMS, not one value for all.
    _, _, levels = summaries(frame_features(windows, model.spec))
    reference = model.arrays["ood/level_reference"]
    assert reference.min() >= levels.min() - 1 and reference.max() <= levels.max() + 1
    assert np.unique(reference).size > reference.size // 2
    for factor, most in ((1.0, 0.2), (9.80665, None), (1 / 9.80665, None)):
        scaled = windows * factor
        v = check_windows(model, scaled, build_inputs(scaled, model.spec))
        assert v.level is not None
        if most is not None:
            assert v.level.mean() <= most
        else:  # a record in g read as m/s^2, or the reverse
            assert v.level.mean() > 0.5, factor


def test_a_log_rms_checkpoint_from_before_the_fix_is_read_as_fitted_and_says_so(
    capsys, tmp_path, log_rms_model
):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.ood import level_blind
    from ml_fixtures import rewrite_checkpoint, write_csv

    _, path, data = log_rms_model
    old = rewrite_checkpoint(path, tmp_path / "old.pt",
                             header=lambda h: h["extensions"]["ood"].update(version=2))  # fmt: skip
    assert level_blind(load_model(old))
    s = data.subsets["S1"]
    csv = write_csv(tmp_path / "c.csv", s.signals[s.test[0], :, 0].astype(float))
    code, out, err = _run(capsys, "predict", csv, "--model", old, "--json")
    assert code == 0, err
    warnings = json.loads(out)["warnings"]
    assert any("level test cannot see the level" in w and "retrain" in w for w in warnings)
    code, out, err = _run(capsys, "predict", csv, "--model", path, "--json")
    assert not any("cannot see the level" in w for w in json.loads(out)["warnings"])
