"""``antpoint train`` and ``antpoint evaluate`` end to end on the synthetic dataset file."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("torch")
pytest.importorskip("sklearn")

import torch  # noqa: E402

from antpoint.cli.app import main  # noqa: E402
from antpoint.ml.checkpoint import load_model  # noqa: E402


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_train_then_evaluate_json_and_plot(capsys, tmp_path, synthetic_dataset):
    model_path, png = tmp_path / "m.pt", tmp_path / "eval.png"
    code, out, err = run(
        capsys,
        "train",
        "--dataset",
        synthetic_dataset,
        "--subset",
        "S1",
        "--out",
        model_path,
        "--epochs",
        3,
        "--seed",
        1,
        "--threads",
        1,
        "--device",
        "cpu",
    )
    assert code == 0, err
    # One progress line per epoch on stderr; the summary, the result, on stdout.
    assert err.count("val_loss") == 3 and "val_loss" not in out
    assert "epochs run" in out and "3 of 3" in out
    assert load_model(model_path).subsets == ("S1",)

    code, out, err = run(
        capsys,
        "evaluate",
        "--model",
        model_path,
        "--dataset",
        synthetic_dataset,
        "--json",
        "--plot",
        png,
        "--threads",
        1,
    )
    assert code == 0, err
    d = json.loads(out)
    assert list(d["subsets"]) == ["S1"] and d["target"] == "total_arcsec"
    s1 = d["subsets"]["S1"]
    assert {"rmse_arcsec", "r2", "n_test", "baseline"} <= set(s1)
    assert {"rmse_arcsec", "r2"} <= set(s1["baseline"])
    assert s1["rmse_arcsec"] > 0 and s1["baseline"]["rmse_arcsec"] > 0
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000


def test_train_on_the_second_feature_set_and_predict_with_it(capsys, tmp_path, synthetic_dataset):
    from antpoint.ml.data import load_dataset
    from ml_fixtures import write_csv

    model_path = tmp_path / "v2.pt"
    code, out, err = run(capsys, "train", "--dataset", synthetic_dataset, "--out", model_path,
                         "--channel", "left_outer_y", "--epochs", 2, "--threads", 1,
                         "--features", "ap10-v2")  # fmt: skip
    assert code == 0, err
    assert load_model(model_path).spec.feature_set == "ap10-v2"
    code, out, err = run(capsys, "model", "info", model_path, "--json")
    assert code == 0, err
    assert json.loads(out)["feature_set"] == "ap10-v2"
    sub = load_dataset(synthetic_dataset, "S1", channels=("left_outer_y",)).subsets["S1"]
    csv = write_csv(tmp_path / "r.csv", sub.signals[sub.test[0], :, 0].astype(float))
    code, out, err = run(capsys, "predict", csv, "--model", model_path, "--json")
    assert code == 0, err
    assert json.loads(out)["axis_error_arcsec"]["median"] >= 0.0


def test_train_with_the_weights_average_says_so_in_its_summary_and_the_checkpoint(
    capsys, tmp_path, synthetic_dataset
):
    model_path = tmp_path / "avg.pt"
    common = ["--dataset", synthetic_dataset, "--subset", "S1", "--epochs", 2, "--threads", 1]
    code, out, err = run(capsys, "train", *common, "--out", model_path, "--average-epochs", 1.5)
    assert code == 0, err
    assert "averaged over 1.5 epochs" in out
    code, out, err = run(capsys, "model", "info", model_path)
    assert code == 0, err
    assert "weights averaged over 1.5 epochs" in out
    code, out, err = run(capsys, "model", "info", model_path, "--json")
    assert json.loads(out)["training"]["average_epochs"] == 1.5
    assert json.loads(out)["mix_temperature"] is None  # no experts to mix
    plain = tmp_path / "plain.pt"
    code, out, err = run(capsys, "train", *common, "--out", plain, "--json")
    assert code == 0, err
    assert json.loads(out)["average_epochs"] == 0.0


def test_evaluate_table_on_both_subsets(capsys, synthetic_dataset, trained_model):
    _, path, _ = trained_model
    code, out, err = run(
        capsys,
        "evaluate",
        "--model",
        path,
        "--dataset",
        synthetic_dataset,
        "--threads",
        1,
        "--no-baseline",
    )
    assert code == 0, err
    assert "S1" in out and "S2" in out and "R²" in out


@pytest.mark.parametrize(
    "case,match",
    [
        ("no-folder", "does not exist"),
        ("bad-subset", "no subset 'S7'"),
        ("not-a-dataset", "not a readable HDF5"),
        ("epochs", "--epochs"),
        ("device", "--device"),
        ("features-of-raw", "--features ap10-v2: the raw input reads no features"),
        ("features-unknown", "'ap10-v9' is not one of"),
        ("average-negative", "--average-epochs: must be zero or positive"),
    ],
)
def test_train_errors_are_one_line_and_write_nothing(
    capsys, tmp_path, case, match, synthetic_dataset
):
    out_path = tmp_path / "m.pt"
    args = [
        "train",
        "--dataset",
        synthetic_dataset,
        "--out",
        out_path,
        "--epochs",
        1,
        "--threads",
        1,
    ]
    if case == "no-folder":
        out_path = tmp_path / "nope" / "m.pt"
        args[4] = out_path
    elif case == "bad-subset":
        args += ["--subset", "S7"]
    elif case == "not-a-dataset":
        bad = tmp_path / "bad.h5"
        bad.write_text("nothing")
        args[2] = bad
    elif case == "epochs":
        args[6] = 0
    elif case == "features-of-raw":
        args += ["--input", "raw", "--features", "ap10-v2"]
    elif case == "features-unknown":
        args += ["--features", "ap10-v9"]
    elif case == "average-negative":
        args += ["--average-epochs", "-1"]
    elif case == "device":
        args += ["--device", "cuda" if not torch.cuda.is_available() else "tpu"]
        match = "no CUDA device" if not torch.cuda.is_available() else "--device"
    code, out, err = run(capsys, *args)
    assert code == 1
    assert err.startswith("error:") and match in err and "Traceback" not in err, err
    assert not out_path.exists()
    assert not any(p.name.endswith(".tmp") for p in tmp_path.iterdir())


def test_evaluate_rejects_a_dataset_of_other_windows(capsys, tmp_path, trained_model):
    import h5py

    from ml_fixtures import write_dataset

    _, path, _ = trained_model
    other = write_dataset(tmp_path / "o.h5", {"S1": 20, "S2": 20})
    with h5py.File(other, "r+") as f:
        for g in ("S1", "S2"):
            f[g].attrs["fs"] = 20_000.0
    code, out, err = run(capsys, "evaluate", "--model", path, "--dataset", other)
    assert code == 1 and "20000 Hz" in err and "Traceback" not in err
