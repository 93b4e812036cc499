"""A model knows its machine (issue 12): ``antpoint model info``, and predict checking a
record's speed and channels against what the model learnt."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from antpoint.cli.app import main  # noqa: E402
from ml_fixtures import write_csv  # noqa: E402


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _record(trained_model, tmp_path, header="time,left_outer_y"):
    _, _, data = trained_model
    s = data.subsets["S1"]
    x = np.concatenate([s.signals[i, :, 0] for i in s.test[:4]]).astype(float)
    return write_csv(tmp_path / "rec.csv", x, header=header)


def test_model_info_gives_the_machine(capsys, trained_model):
    _, path, data = trained_model
    code, out, _ = run(capsys, "model", "info", path, "--json")
    assert code == 0
    info = json.loads(out)
    # The keys the issue spells out, at the top level.
    assert info["channels"] == ["left_outer_y"] and info["channel_units"] == ["m/s^2"]
    assert info["fs_hz"] == 10_000.0 and info["targets"] == ["total_arcsec"]
    assert (
        info["config_sha256"] == data.machine["config_sha256"] and len(info["config_sha256"]) == 64
    )
    assert info["spec"] == "synthetic" and info["antpoint_version"]
    low, high = info["speed_rpm_range"]
    train_speeds = np.concatenate(
        [s.params["operation.speed_rpm"][s.train] for s in data.subsets.values()]
    )
    assert (low, high) == (train_speeds.min(), train_speeds.max())
    assert 280 <= low < high <= 320
    assert info["bearing"]["n_balls"] == 22  # the antenna preset's bearing
    assert info["input"] == "features" and info["log_rms"] is False
    assert info["feature_set"] == "ap10-v1"
    assert info["datasets"] == [{"path": data.path, "seed": data.attrs["seed"]}]
    detector = info["detector"]
    assert detector["method"] == "knn+level+flatness" and detector["version"] == 3
    assert 0 <= detector["noise_false_alarm"] <= 1 and detector["n_heldout"] > 0
    code, out, _ = run(capsys, "model", "info", path)
    assert code == 0 and "speeds seen" in out and "left_outer_y (m/s^2)" in out
    assert "buried in noise" in out
    assert "the ten ap10-v1 features per frame" in out


def test_a_speed_outside_the_trained_range_is_refused(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    csv = _record(trained_model, tmp_path)
    code, out, err = run(capsys, "predict", csv, "--model", path, "--rpm", "600", "--json")
    assert code == 1 and out == ""
    assert "600 r/min lies outside" in err and "--allow-extrapolation" in err
    assert len(err.strip().splitlines()) == 1


def test_extrapolation_is_allowed_when_asked_and_said(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    csv = _record(trained_model, tmp_path)
    args = ["predict", csv, "--model", path, "--json"]
    code, out, err = run(capsys, *args, "--rpm", "600", "--allow-extrapolation")
    assert code == 0
    d = json.loads(out)
    assert d["in_distribution"] is False and d["speed_in_range"] is False
    assert d["speed_rpm"] == 600 and d["speed_source"] == "--rpm"
    assert "extrapolation" in err
    # Inside the range (and its 2 % margin): checked and in range.
    code, out, _ = run(capsys, *args, "--rpm", "300")
    d = json.loads(out)
    assert d["speed_checked"] is True and d["speed_in_range"] is True
    code, out, _ = run(capsys, *args, "--rpm", str(0.99 * 280))  # within the margin
    assert json.loads(out)["speed_in_range"] is True


def test_without_a_speed_the_output_says_it_was_not_checked(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    csv = _record(trained_model, tmp_path)
    code, out, err = run(capsys, "predict", csv, "--model", path, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["speed_checked"] is False and d["speed_rpm"] is None
    assert any("not checked" in w for w in d["warnings"]) and "not checked" in err


def test_columns_are_mapped_onto_the_models_channels(capsys, tmp_path, trained_model):
    _, path, _ = trained_model
    csv = _record(trained_model, tmp_path, header="time,acc_y")
    base = ["predict", csv, "--model", path, "--json", "--rpm", "300"]
    code, out, _ = run(capsys, *base, "--column", "acc_y=left_outer_y")
    assert code == 0
    mapped = json.loads(out)["axis_error_arcsec"]
    code, out, _ = run(capsys, *base, "--column", "acc_y")  # the one column of a 1-channel model
    assert json.loads(out)["axis_error_arcsec"] == mapped
    code, _, err = run(capsys, *base, "--column", "acc_y=left_outer_x")
    assert code == 1 and "is not a channel of the model" in err


def test_a_record_without_the_models_channels_says_how_to_map_them(tmp_path):
    from antpoint.cli.records import read_channels
    from antpoint.errors import ConfigError, InputFileError

    csv = tmp_path / "r.csv"
    t = np.arange(500) / 10_000.0
    np.savetxt(csv, np.column_stack([t, t, t]), delimiter=",", header="time,ax,ay", comments="")
    channels = ("left_outer_x", "left_outer_y")
    with pytest.raises(InputFileError, match="map the record's columns onto them with --column"):
        read_channels(csv, channels, None, [], None)
    x, fs, _, _ = read_channels(csv, channels, None, ["ax=left_outer_x", "ay=left_outer_y"], None)
    assert x.shape == (500, 2) and fs == pytest.approx(10_000.0)
    with pytest.raises(ConfigError, match="map each with --column NAME=CHANNEL"):
        read_channels(csv, channels, None, ["ax"], None)
    with pytest.raises(ConfigError, match="mapped twice"):
        read_channels(csv, channels, None, ["ax=left_outer_x", "ay=left_outer_x"], None)


def test_without_a_speed_a_wide_trained_range_says_the_spectral_check_is_loose():
    from types import SimpleNamespace

    from antpoint.ml.predict import check_speed

    wide = SimpleNamespace(machine={"speed_rpm_range": [225.0, 375.0]})
    narrow = SimpleNamespace(machine={"speed_rpm_range": [300.0, 300.0]})
    assert "so wide a range" in str(check_speed(wide, None, "r.csv")[1])
    assert "so wide a range" not in str(check_speed(narrow, None, "r.csv")[1])
    assert check_speed(wide, 300.0, "r.csv") == (True, None)
