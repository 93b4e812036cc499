"""The calibrated intervals (split conformal), the out-of-distribution detector, the spectral
check of a long record, and the fall-back for checkpoints without them."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from antpoint.ml.calibration import Calibration, coverage, fit_calibration
from antpoint.ml.data import carve_calibration, carve_validation
from antpoint.ml.ood import (
    RECORD_FRACTION,
    fit_detector,
    record_out_of_distribution,
    spectral_check,
    spectral_minimum_s,
)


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
    unlike, level, _ = det.flags(np.abs(rng.normal(1.0, 0.2, size=(2000, 7, 1, 10))))
    assert (unlike | level).mean() < 0.03
    assert det.info["window_false_alarm"] < 0.03 and det.info["n_reference"] == 600
    loud = np.abs(rng.normal(1.0, 0.2, size=(200, 7, 1, 10)))
    loud[..., 0] *= 9.80665  # only the level changes: the ratio features are the same
    unlike, level, offset = det.flags(loud)
    assert level.mean() > 0.9 and np.median(offset) == pytest.approx(math.log10(9.80665), 0.1)


def test_the_record_rule():
    assert not record_out_of_distribution(np.array([True] + [False] * 9))
    assert record_out_of_distribution(np.array([True] * 3 + [False] * 7))
    assert record_out_of_distribution(np.array([True]))
    assert RECORD_FRACTION == 0.25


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
    # The healthy machine's unbalance line, from a simulation of the checkpoint's machine.
    assert ood["shaft_line"]["amplitude_m_s2"][0] > 0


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
