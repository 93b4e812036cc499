"""``antpoint predict`` on CSV records cut from the synthetic dataset, and its errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from scipy.signal import resample_poly  # noqa: E402

from antpoint.cli.app import main  # noqa: E402
from antpoint.ml.predict import cut_windows, predict_record  # noqa: E402
from antpoint.physics.pointing import delta_a_exact_arcsec, delta_e_arcsec  # noqa: E402
from ml_fixtures import FS, N_SAMPLES, write_csv  # noqa: E402


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _test_cases(trained_model, n=5):
    """(signal of the model's channel, label) of the first n test cases of S1."""
    model, _, data = trained_model
    s = data.subsets["S1"]
    return [(s.signals[i, :, 0].astype(float), float(s.labels[i, 0])) for i in s.test[:n]]


def _tolerance(model_evaluation) -> float:
    """Four test RMSEs of S1. The model's test errors on this learnable set are small and
    roughly normal (R^2 > 0.9 is checked first, so the RMSE is well below the label spread);
    a single case is then within 4 RMSE with probability > 99.99 %."""
    m = model_evaluation.subsets["S1"].metrics()
    assert m["r2"] > 0.9
    return 4.0 * m["rmse_arcsec"]


def test_predict_on_a_csv_recovers_the_label(capsys, tmp_path, trained_model, model_evaluation):
    model, path, _ = trained_model
    tol = _tolerance(model_evaluation)
    for k, (x, label) in enumerate(_test_cases(trained_model)):
        csv = write_csv(tmp_path / f"case{k}.csv", x)
        code, out, err = run(
            capsys,
            "predict",
            csv,
            "--model",
            path,
            "--json",
            "--elevation-deg",
            "10,30,60",
            "--rpm",
            "300",
        )
        assert code == 0, err
        d = json.loads(out)
        a = d["axis_error_arcsec"]
        assert set(a) == {"median", "p05", "p95", "interval_90"} and d["windows"] == 1
        low, high = a["interval_90"]
        assert 0.0 <= low <= a["median"] <= high
        # The CSV path gives what the model gives on the stored case (same numbers in).
        assert a["median"] == pytest.approx(
            float(model.predict_windows(x[None, :, None])[0, 0]), rel=1e-6
        )
        assert abs(a["median"] - label) < tol, (a["median"], label, tol)
        assert d["warnings"] == [] and d["in_distribution"] is True
        assert [r["elevation_deg"] for r in d["rows"]] == [10.0, 30.0, 60.0]
        for r in d["rows"]:
            assert r["delta_a_arcsec"] == pytest.approx(
                float(delta_a_exact_arcsec(a["median"], r["elevation_deg"]))
            )
            assert r["delta_e_arcsec"] == pytest.approx(
                float(delta_e_arcsec(a["median"], r["elevation_deg"]))
            )


def test_a_longer_record_gives_several_windows_and_a_spread(trained_model):
    model, _, _ = trained_model
    cases = _test_cases(trained_model, 3)
    x = np.concatenate([c[0] for c in cases])
    p = predict_record(model, x, FS)
    assert p.per_window.shape[0] == 1 + (x.size - N_SAMPLES) // (N_SAMPLES // 2) == 5
    s = p.summary()
    assert s["p05"] <= s["median"] <= s["p95"]
    # Windows 0, 2 and 4 are exactly the three cases.
    direct = model.predict_windows(np.stack([c[0] for c in cases])[:, :, None])[:, 0]
    assert np.allclose(p.axis_error[[0, 2, 4]], direct)
    assert cut_windows(x[:, None], N_SAMPLES, 50).shape == (
        1 + (x.size - N_SAMPLES) // 50,
        N_SAMPLES,
        1,
    )


def test_a_record_at_another_rate_is_resampled(capsys, tmp_path, trained_model, model_evaluation):
    model, path, _ = trained_model
    x, label = _test_cases(trained_model, 1)[0]
    # Three cases in a row at 20 kHz: resampling back to 10 kHz must give nearly the same input.
    x3 = np.concatenate([c[0] for c in _test_cases(trained_model, 3)])
    fast = resample_poly(x3, 2, 1)
    code, out, err = run(
        capsys,
        "predict",
        write_csv(tmp_path / "fast.csv", fast, fs=2 * FS),
        "--model",
        path,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["fs_in_hz"] == pytest.approx(2 * FS) and d["fs_model_hz"] == FS
    direct = predict_record(model, x3, FS).summary()["median"]
    assert d["axis_error_arcsec"]["median"] == pytest.approx(
        direct, abs=_tolerance(model_evaluation)
    )


def test_out_of_distribution_input_is_flagged(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    x, _ = _test_cases(trained_model, 1)[0]
    code, out, err = run(
        capsys, "predict", write_csv(tmp_path / "loud.csv", 100 * x), "--model", path, "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["in_distribution"] is False and d["out_of_distribution_windows"] == 1
    assert any("outside the training distribution" in w for w in d["warnings"])
    assert "warning:" in err and "outside the training distribution" in err


def test_table_output(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    x, _ = _test_cases(trained_model, 1)[0]
    code, out, err = run(
        capsys,
        "predict",
        write_csv(tmp_path / "c.csv", x),
        "--model",
        path,
        "--elevation-deg",
        "45",
    )
    assert code == 0, err
    assert "axis error" in out and "45" in out and "ΔA" in out


def _bad_model(tmp_path, kind, trained_model):
    from ml_fixtures import rewrite_checkpoint

    p = tmp_path / f"{kind}.pt"
    if kind == "future":
        rewrite_checkpoint(trained_model[1], p, header=lambda h: h.update(format_version=3))
    else:
        p.write_bytes(b"\x00\x01 not a checkpoint")
    return p


@pytest.mark.parametrize(
    "case,match",
    [
        ("empty", "empty"),
        ("missing-column", "no column 'vib'"),
        ("channel-on-csv", "map a CSV file's columns with --column"),
        ("non-numeric", "is not a number"),
        ("nan", "NaN"),
        ("too-short", "shorter than one window"),
        ("future-model", "format version"),
        ("corrupt-model", "not a readable antpoint model"),
        ("no-fs", "pass --fs"),
        ("zenith", "elevation 90"),
    ],
)
def test_bad_inputs_are_one_clear_line(capsys, tmp_path, case, match, trained_model):
    _, path, _ = trained_model
    x, _ = _test_cases(trained_model, 1)[0]
    csv = tmp_path / "c.csv"
    extra = []
    model = path
    if case == "empty":
        csv.write_text("")
    elif case == "missing-column":
        write_csv(csv, x)
        extra = ["--column", "vib"]
    elif case == "channel-on-csv":  # --channel names HDF5 channels; a CSV's are --column
        write_csv(csv, x)
        extra = ["--channel", "x"]
    elif case == "non-numeric":
        write_csv(csv, x)
        lines = csv.read_text().splitlines()
        lines[5] = lines[5].split(",")[0] + ",abc"
        csv.write_text("\n".join(lines) + "\n")
    elif case == "nan":
        y = x.copy()
        y[7] = np.nan
        write_csv(csv, y)
    elif case == "too-short":
        write_csv(csv, x[: N_SAMPLES // 2])
    elif case in ("future-model", "corrupt-model"):
        write_csv(csv, x)
        model = _bad_model(tmp_path, case.split("-")[0], trained_model)
    elif case == "no-fs":
        np.savetxt(csv, x, header="accel", comments="")
    elif case == "zenith":
        write_csv(csv, x)
        extra = ["--elevation-deg", "90"]
    code, out, err = run(capsys, "predict", csv, "--model", model, "--json", *extra)
    assert code == 1
    assert out == ""
    assert err.startswith("error:") and match in err and "Traceback" not in err, err


def test_noise_at_the_training_level_is_flagged_by_its_features(trained_model):
    model, _, _ = trained_model
    x, _ = _test_cases(trained_model, 1)[0]
    # Same RMS as a real case, so only the features (kurtosis, spectrum...) can tell it apart.
    noise = np.random.default_rng(3).normal(size=20 * N_SAMPLES) * x.std()
    p = predict_record(model, noise, FS)
    assert p.flagged.mean() > 0.5
    assert any("unlike every training window" in w for w in p.warnings)
    d = p.as_dict()
    assert not d["in_distribution"] and d["out_of_distribution_reasons"]


@pytest.mark.parametrize("feature_set", ["ap10-v1", "ap10-v2"])
@pytest.mark.parametrize("log_rms", [False, True])
def test_a_records_windows_get_the_inputs_build_inputs_gives_them(log_rms, feature_set):
    """predict computes each frame of a record once (half-overlapping windows share half their
    frames): the inputs are those of build_inputs on the cut windows, whatever the input
    options of the model."""
    from antpoint.ml.inputs import InputSpec, build_inputs
    from antpoint.ml.predict import n_windows, window_inputs

    spec = InputSpec(
        kind="features",
        fs=FS,
        window_samples=N_SAMPLES,
        channels=("a", "b"),
        log_rms=log_rms,
        feature_set=feature_set,
    )
    # An offset, so that the DC factor of ap10-v2 is not 1 everywhere.
    y = np.random.default_rng(3).normal(size=(5 * N_SAMPLES, 2)) + 0.3
    hop = N_SAMPLES // 2
    count = n_windows(y.shape[0], N_SAMPLES, hop)
    windows = cut_windows(y, N_SAMPLES, hop, 0, count)
    fast = window_inputs(spec, y, windows, hop, 0, count)
    np.testing.assert_array_equal(fast, build_inputs(windows, spec))
