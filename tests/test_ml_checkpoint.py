"""Checkpoints (format version 2): what they carry, a round trip with identical predictions,
inference without torch, the numpy network against torch, and clear refusals."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import numpy as np
import pytest

pytest.importorskip("torch")

import torch  # noqa: E402

from antpoint import __version__  # noqa: E402
from antpoint.errors import ConfigError, ModelError  # noqa: E402
from antpoint.ml.checkpoint import FORMAT_VERSION, load_model, read_header, save_model  # noqa: E402
from antpoint.ml.gru import NumpyGRU  # noqa: E402
from antpoint.ml.model import GRURegressor  # noqa: E402
from antpoint.ml.train import TrainConfig  # noqa: E402
from antpoint.signal.features import FEATURE_SET  # noqa: E402
from ml_fixtures import FS, N_SAMPLES, rewrite_checkpoint  # noqa: E402


@pytest.mark.parametrize("layers,hidden,n_inputs", [(1, 7, 3), (2, 50, 10), (3, 16, 30)])
def test_the_numpy_forward_pass_is_torchs_to_1e6(layers, hidden, n_inputs):
    torch.manual_seed(layers)
    net = GRURegressor(n_inputs, 2, hidden, layers).eval()
    x = np.random.default_rng(0).normal(size=(64, 9, n_inputs)).astype(np.float32)
    with torch.no_grad():
        expected = net(torch.from_numpy(x)).numpy()
    weights = {k: v.numpy() for k, v in net.state_dict().items()}
    got = NumpyGRU(weights, layers, ("head",)).forward(x)["head"]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


def test_round_trip_gives_the_same_predictions(tmp_path, trained_model):
    model, path, data = trained_model
    loaded = load_model(path)
    x = data.subsets["S1"].signals[data.subsets["S1"].test]
    # numpy (float64) against torch (float32): the same network to round-off.
    np.testing.assert_allclose(
        loaded.predict_windows(x), model.predict_windows(x), rtol=1e-5, atol=1e-6
    )
    assert loaded.spec == model.spec and loaded.targets == model.targets
    assert loaded.history == {k: [float(v) for v in vs] for k, vs in model.history.items()}
    # Saving the loaded model again changes nothing, bit for bit.
    again = load_model(save_model(loaded, tmp_path / "again.pt"))
    assert np.array_equal(again.predict_windows(x), loaded.predict_windows(x))
    assert again.header == loaded.header


def test_the_checkpoint_carries_what_predict_and_the_user_need(trained_model):
    _, path, data = trained_model
    h = read_header(path)
    assert h["format"] == "antpoint-model" and h["format_version"] == FORMAT_VERSION == 2
    assert h["antpoint_version"] == __version__
    assert h["input"]["feature_set"] == FEATURE_SET and h["input"]["kind"] == "features"
    assert h["input"]["fs"] == FS == h["fs_hz"] and h["input"]["window_samples"] == N_SAMPLES
    assert h["channels"] == ["left_outer_y"] and h["channel_units"] == ["m/s^2"]
    assert h["targets"] == ["total_arcsec"] and h["subsets"] == ["S1", "S2"]
    assert h["network"]["heads"] == {"head": {"outputs": 1, "of": "targets"}}
    assert (h["network"]["layers"], h["network"]["hidden"]) == (2, TrainConfig().hidden)
    assert len(h["history"]["loss"]) == h["training"]["epochs_run"]
    machine = h["machine"]
    assert machine == data.machine
    assert {"config", "config_sha256", "bearing", "speed_rpm_range", "spec", "noise"} <= set(
        machine
    )
    # Issue 13's sections: the calibrated interval and the out-of-distribution detector.
    assert set(h["extensions"]) == {"calibration", "ood"}
    assert h["extensions"]["ood"]["method"] == "knn+level+flatness"
    assert 0 < h["extensions"]["ood"]["noise_threshold_flatness"] < 1
    with zipfile.ZipFile(path) as z:  # everything an array, nothing pickled
        names = z.namelist()
    assert "header.json" in names and all(n.endswith(".npy") for n in names if n != "header.json")
    assert "arrays/weights/gru.weight_ih_l0.npy" in names
    assert "arrays/normalisation/x_mean.npy" in names
    assert "arrays/ood/joint_reference.npy" in names


def test_a_checkpoint_predicts_without_torch(trained_model, tmp_path):
    _, path, data = trained_model
    x = data.subsets["S1"].signals[data.subsets["S1"].test[:3]]
    np.save(tmp_path / "x.npy", x)
    code = (
        "import sys, numpy as np\n"
        "from antpoint.ml.checkpoint import load_model\n"
        f"m = load_model({str(path)!r})\n"
        f"print(m.predict_windows(np.load({str(tmp_path / 'x.npy')!r})).ravel().tolist())\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    got = np.array(eval(out.stdout))  # noqa: S307 - our own subprocess's list of floats
    np.testing.assert_allclose(got, load_model(path).predict_windows(x).ravel())


def test_a_version_1_checkpoint_says_to_retrain(tmp_path, trained_model):
    model, _, _ = trained_model
    old = tmp_path / "v1.pt"
    torch.save({"format": "antpoint-model", "format_version": 1, "state_dict": {}}, old)
    with pytest.raises(ModelError, match="format version 1.*retrain the model"):
        load_model(old)


def test_an_unknown_format_version_is_refused(tmp_path, trained_model):
    _, path, _ = trained_model
    future = rewrite_checkpoint(
        path, tmp_path / "future.pt", header=lambda h: h.update(format_version=3)
    )
    with pytest.raises(ModelError, match="format version 3"):
        load_model(future)


def _drop_weights(arrays):
    del arrays["weights/head.bias"]


def _cut_weights(arrays):
    arrays["weights/gru.weight_hh_l0"] = arrays["weights/gru.weight_hh_l0"][:, :3]


@pytest.mark.parametrize(
    "kind, match",
    [
        ("garbage", "not a readable antpoint model checkpoint"),
        ("text", "a text file"),
        ("hdf5", "an HDF5 file"),
        ("no-header", "no header.json"),
        ("missing-weights", "lacks the weights"),
        ("bad-weights", "do not fit"),
        ("nan-fs", "sample rate"),
        ("nan-normalisation", "NaN"),
    ],
)
def test_non_antpoint_or_corrupt_files_are_model_errors(tmp_path, kind, match, trained_model):
    _, path, _ = trained_model
    p = tmp_path / "m.pt"
    if kind == "garbage":
        p.write_bytes(b"PK\x03\x04" + np.random.default_rng(0).bytes(2000))
    elif kind == "text":
        p.write_text("this is not a model\n")
    elif kind == "hdf5":
        p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    elif kind == "no-header":
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("something.txt", "hello")
    elif kind == "missing-weights":
        rewrite_checkpoint(path, p, arrays=_drop_weights)
    elif kind == "bad-weights":
        rewrite_checkpoint(path, p, arrays=_cut_weights)
    elif kind == "nan-fs":
        rewrite_checkpoint(path, p, header=lambda h: h["input"].update(fs=float("nan")))
    elif kind == "nan-normalisation":
        rewrite_checkpoint(
            path,
            p,
            arrays=lambda a: a.update({"normalisation/x_std": a["normalisation/x_std"] * np.nan}),
        )
    with pytest.raises(ModelError, match=match):
        load_model(p)


def test_save_refuses_a_missing_folder_and_leaves_nothing(tmp_path, trained_model):
    model, _, _ = trained_model
    with pytest.raises(ConfigError, match="does not exist"):
        save_model(model, tmp_path / "nope" / "m.pt")
    save_model(model, tmp_path / "m.pt")
    assert [p.name for p in tmp_path.iterdir()] == ["m.pt"]  # no temporary left behind
