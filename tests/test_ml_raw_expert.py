"""Raw-window experts (antpoint.ml.raw_expert, ``train --raw-experts``): a fault kind's expert
that reads the window's samples, not the features; trained with torch, stored in the experts
section, read back and run with numpy alone, with its own interval for ``predict --kind``."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("torch")

from antpoint.cli.app import main  # noqa: E402
from antpoint.errors import ModelError  # noqa: E402
from antpoint.ml.raw_expert import RawExpert, level_inputs  # noqa: E402

EPOCHS = 4
RAW_EPOCHS = 3
RAW_KINDS = ("wear", "outer")


def test_the_level_inputs_carry_the_level_and_the_mean_that_the_waveform_loses():
    from antpoint.ml.race import race_inputs

    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 200, 3)) + np.array([0.5, -1.0, 0.0])
    louder = 10.0 * x
    np.testing.assert_allclose(race_inputs(louder), race_inputs(x), rtol=1e-5, atol=1e-6)
    a, b = level_inputs(x), level_inputs(louder)
    np.testing.assert_allclose(b[:, :3] - a[:, :3], np.log(10.0), rtol=1e-9)  # the log RMS
    np.testing.assert_allclose(b[:, 3:], a[:, 3:], rtol=1e-9)  # the mean over the RMS
    z = x - x.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(a[:, 0], np.log(z[:, :, 0].std(axis=1)), rtol=1e-9)
    rms = np.sqrt((z**2).mean(axis=(1, 2)))
    np.testing.assert_allclose(a[:, 4], x[:, :, 1].mean(axis=1) / rms, rtol=1e-9)
    assert np.all(np.isfinite(level_inputs(np.zeros((1, 200, 3)))))  # a silent window


def _torch_reference(seed: int = 4):
    """A torch RawExpertNet with its initial weights, and the numpy expert of the same."""
    import torch

    from antpoint.ml.race import CONV_LAYERS
    from antpoint.ml.raw_expert_training import RawExpertNet

    torch.manual_seed(seed)
    net = RawExpertNet(3, 2).eval()
    weights = {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}
    rng = np.random.default_rng(seed)
    stats = dict(
        level_mean=rng.normal(size=6),
        level_sd=rng.uniform(0.5, 2.0, 6),
        target_mean=np.array([3.0, -1.0]),
        target_sd=np.array([0.5, 2.0]),
    )
    return net, RawExpert(weights, tuple(s for _, _, s in CONV_LAYERS), **stats)


def test_the_numpy_forward_pass_is_the_torch_networks():
    import torch

    from antpoint.ml.race import race_inputs

    net, expert = _torch_reference()
    windows = np.random.default_rng(1).normal(size=(5, 200, 3)) * [1.0, 3.0, 0.2] + 0.3
    level = (level_inputs(windows) - expert.level_mean) / expert.level_sd
    with torch.no_grad():
        z = net(torch.from_numpy(race_inputs(windows)), torch.from_numpy(level.astype(np.float32)))
    expected = z.numpy() * expert.target_sd + expert.target_mean
    np.testing.assert_allclose(expert.read(windows), expected, rtol=1e-4, atol=1e-5)
    # In batches, the same: each window is read alone.
    np.testing.assert_allclose(expert.read(windows, batch_size=2), expert.read(windows))


def test_a_raw_expert_asks_for_the_windows_its_inputs_came_from():
    _, expert = _torch_reference()
    with pytest.raises(ModelError, match="reads the signal windows"):
        expert.predict(np.zeros((3, 7, 10)))
    with pytest.raises(ModelError, match="reads the signal windows"):
        expert.predict(np.zeros((3, 7, 10)), np.zeros((2, 200, 3)))


def _noise_by_level(n: int, seed: int):
    """Windows of white noise whose label is their log level: only the level inputs hold it."""
    rng = np.random.default_rng(seed)
    level = rng.uniform(-1.0, 1.0, n)
    return rng.normal(size=(n, 200, 3)) * np.exp(level)[:, None, None], level[:, None]


def test_the_network_learns_what_only_the_level_inputs_tell_it():
    from antpoint.ml.evaluate import r2
    from antpoint.ml.raw_expert_training import RawExpertConfig, fit_raw_expert

    x, y = _noise_by_level(1500, 0)
    xv, yv = _noise_by_level(200, 1)
    expert, record, _ = fit_raw_expert((x, y), (xv, yv), RawExpertConfig(epochs=12), "t")
    xt, yt = _noise_by_level(300, 2)
    assert r2(yt[:, 0], expert.read(xt)[:, 0]) > 0.9
    assert record["epochs_run"] == 12 and 1 <= record["best_epoch"] <= 12


def test_a_training_is_the_same_for_the_same_seed():
    from antpoint.ml.raw_expert_training import RawExpertConfig, fit_raw_expert

    x, y = _noise_by_level(300, 3)
    config = RawExpertConfig(epochs=1, seed=3)
    a, b = (fit_raw_expert((x, y), (x[:50], y[:50]), config, "t")[0] for _ in range(2))
    np.testing.assert_array_equal(a.read(x[:20]), b.read(x[:20]))


@pytest.fixture(scope="module")
def raw_model(kind_dataset, tmp_path_factory):
    """(trained model, checkpoint path, dataset, config): experts, wear and outer raw."""
    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    config = TrainConfig(
        epochs=EPOCHS,
        patience=EPOCHS,
        seed=0,
        threads=1,
        experts=True,
        raw_experts=RAW_KINDS,
        raw_expert_epochs=RAW_EPOCHS,
    )
    model = train(data, config)
    path = save_model(model, tmp_path_factory.mktemp("raw_experts") / "raw.pt")
    return model, path, data, config


def test_the_kinds_asked_for_get_raw_window_experts_and_the_checkpoint_says_so(raw_model):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.experts import Expert

    model, path, _, _ = raw_model
    kinds = model.extensions["experts"]["kinds"]
    assert {k: v.get("network", "gru") for k, v in kinds.items()} == {
        "inner": "gru",
        "outer": "raw_window",
        "wear": "raw_window",
    }
    assert kinds["wear"]["training"]["epochs_run"] == RAW_EPOCHS
    loaded = load_model(path)
    assert loaded.experts is not None
    assert isinstance(loaded.experts.experts["inner"], Expert)
    assert all(isinstance(loaded.experts.experts[k], RawExpert) for k in RAW_KINDS)


def _parts(data, name: str, config):
    """The fit, validation and calibration parts of one subset, as training carves them."""
    from antpoint.ml.data import carve_calibration, carve_validation

    sub = data.subsets[name]
    rest, cal = carve_calibration(sub.train, config.calibration_fraction, config.seed)
    fit, val = carve_validation(rest, config.validation_fraction, config.seed)
    return sub, fit, val, cal


def test_the_checkpoint_mixes_raw_experts_trained_on_their_kind_alone(raw_model):
    """Each raw expert is the network fit_raw_expert gives on its subset's fit part, early
    stopped on its validation part (the same seed, so the same weights on the CPU); the
    loaded checkpoint mixes it by the tempered kind probability, as it mixes a GRU expert."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.kinds import KIND_HEAD, KINDS
    from antpoint.ml.predictor import REGRESSION_HEAD
    from antpoint.ml.raw_expert_training import RawExpertConfig, fit_raw_expert
    from antpoint.ml.temperature import tempered

    model, path, data, config = raw_model
    loaded = load_model(path)
    windows = np.concatenate([s.signals[s.test] for s in data.subsets.values()])
    inputs = build_inputs(windows, loaded.spec)
    raw = loaded.heads(inputs)
    p = tempered(raw[KIND_HEAD], model.extensions["experts"]["temperature"])
    pooled = loaded.norm.unscale_targets(raw[REGRESSION_HEAD])
    expected = pooled.copy()
    assert loaded.experts is not None
    inner = loaded.experts.experts["inner"].predict(inputs)
    expected += p[:, [KINDS.index("inner")]] * (inner - pooled)
    for kind, name in (("outer", "S2"), ("wear", "S3")):
        sub, fit, val, _ = _parts(data, name, config)
        alone, _, _ = fit_raw_expert(
            (sub.signals[fit], sub.labels[fit]),
            (sub.signals[val], sub.labels[val]),
            RawExpertConfig(epochs=RAW_EPOCHS, seed=config.seed),
            kind,
        )
        expected += p[:, [KINDS.index(kind)]] * (alone.read(windows) - pooled)
    got = loaded.predict_inputs(inputs, windows=windows)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(model.predict_inputs(inputs, windows=windows), got, rtol=1e-6)
    with pytest.raises(ModelError, match="reads the signal windows"):
        loaded.predict_inputs(inputs)


def test_each_raw_expert_carries_the_interval_of_its_own_predictions(raw_model):
    from antpoint.ml.calibration import calibrate_predictions
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.ood import frame_features

    model, path, data, config = raw_model
    loaded = load_model(path)
    assert loaded.experts is not None
    for kind, name in (("outer", "S2"), ("wear", "S3")):
        sub, fit, _, cal = _parts(data, name, config)
        header = model.extensions["experts"]["kinds"][kind]["calibration"]
        expert = loaded.experts.experts[kind]
        assert expert.calibration is not None and expert.calibration.n.sum() == cal.size
        refit = calibrate_predictions(
            expert.read(sub.signals[cal]),
            sub.labels[cal],
            loaded.targets,
            sub.labels[fit].min(axis=0) >= 0,
            frame_features(sub.signals[cal], loaded.spec),
        )
        assert refit is not None
        assert refit.to_extension(f"experts/{kind}/calibration")[0] == header


def test_predict_with_the_kind_given_is_the_raw_experts_answer(capsys, tmp_path, raw_model):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.predict import cut_windows
    from ml_fixtures import case_signals

    _, path, _, _ = raw_model
    loaded = load_model(path)
    x = case_signals(1.0, 0.5, np.random.default_rng(3), n=2000)
    record = tmp_path / "r.csv"
    np.savetxt(record, x, delimiter=",", header=",".join(loaded.spec.channels), comments="")
    code = main(["predict", "--model", str(path), str(record), "--fs", "10000", "--json",
                 "--allow-extrapolation", "--kind", "wear"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    given = json.loads(captured.out)
    assert loaded.experts is not None
    windows = cut_windows(x, loaded.spec.window_samples, loaded.spec.window_samples // 2)
    alone = np.median(np.maximum(loaded.experts.experts["wear"].read(windows), 0.0))
    assert given["axis_error_arcsec"]["median"] == pytest.approx(alone, rel=1e-6)
    assert "the wear expert's" in given["calibration"]["calibrated_for"]


def test_evaluate_scores_a_raw_experts_subset_with_its_kind_given(capsys, raw_model):
    """evaluate --json: subsets.<S>.kind_given of a raw kind is the raw expert's own reading
    of the test windows, and the model's R^2 is its mixture's, which reads them too."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.evaluate import r2
    from ml_fixtures import evaluate_json

    _, path, data, _ = raw_model
    loaded = load_model(path)
    assert loaded.experts is not None
    out = evaluate_json(capsys, path, data.path)
    for name, kind in (("S2", "outer"), ("S3", "wear")):
        sub = data.subsets[name]
        windows, truth = sub.signals[sub.test], sub.labels[sub.test, 0]
        alone = loaded.experts.experts[kind].read(windows)[:, 0]
        assert out["subsets"][name]["kind_given"]["r2"] == pytest.approx(r2(truth, alone))
        mixed = loaded.predict_windows(windows)[:, 0]
        assert out["subsets"][name]["r2"] == pytest.approx(r2(truth, mixed))


def test_model_info_says_which_experts_read_the_window(capsys, monkeypatch, raw_model):
    monkeypatch.setenv("COLUMNS", "400")  # the table's cells on one line each
    _, path, _, _ = raw_model
    assert main(["model", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["expert_networks"] == {"inner": "gru", "outer": "raw_window", "wear": "raw_window"}
    assert main(["model", "info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "outer (S2; raw window;" in text and "wear (S3; raw window;" in text
    assert "inner (S1; raw" not in text


@pytest.mark.parametrize("workers", [1, 2], ids=["in-turn", "in-a-worker"])
def test_a_raw_expert_trains_to_the_same_weights_in_a_worker(raw_model, workers):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import train

    model, _, data, config = raw_model
    wear_only = load_dataset(data.path, subsets=["S1", "S3"])
    again = train(wear_only, dataclasses.replace(config, raw_experts=("wear",), workers=workers))
    prefix = "experts/wear/"
    mine = {k: v for k, v in again.arrays.items() if k.startswith(prefix)}
    assert mine and all(np.array_equal(v, model.arrays[k]) for k, v in mine.items())


def test_a_checkpoint_whose_raw_expert_is_broken_is_refused(raw_model, tmp_path):
    from antpoint.ml.checkpoint import load_model
    from ml_fixtures import rewrite_checkpoint

    _, path, _, _ = raw_model

    def drop(arrays):
        del arrays["experts/wear/weights/head.2.weight"]

    p = tmp_path / "broken.pt"
    rewrite_checkpoint(path, p, arrays=drop)
    with pytest.raises(ModelError, match="the wear expert: incomplete"):
        load_model(p)


def test_train_raw_experts_on_the_command_line(capsys, tmp_path, kind_dataset):
    """The README recipe's choice: the outer expert on the raw window, the others GRUs."""
    from antpoint.ml.checkpoint import load_model

    out = tmp_path / "m.pt"
    code = main(["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "1",
                 "--experts", "--raw-experts", "outer", "--raw-expert-epochs", "1",
                 "--threads", "1", "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary["expert_networks"] == {"inner": "gru", "outer": "raw_window", "wear": "gru"}
    loaded = load_model(out)
    assert loaded.experts is not None and isinstance(loaded.experts.experts["outer"], RawExpert)


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--raw-experts", "wear"], "add --experts"),
        (["--experts", "--raw-experts", "rust"], "'rust' is no fault kind"),
        (["--experts", "--raw-experts", "wear,wear"], "wear is given twice"),
        (["--experts", "--raw-experts", "wear,"], "give kinds such as wear,outer"),
        (["--raw-expert-epochs", "3"], "add --raw-experts"),
        (["--experts", "--raw-experts", "wear", "--raw-expert-epochs", "0"], "--raw-expert-epochs"),
    ],
)
def test_a_raw_expert_option_that_cannot_be_met_is_one_line(
    capsys, tmp_path, kind_dataset, args, says
):
    out = tmp_path / "m.pt"
    code = main(["train", "--dataset", str(kind_dataset), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 1 and says in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
