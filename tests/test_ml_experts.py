"""Per-kind experts (antpoint.ml.experts): one regression network per fault kind, mixed by the
kind head's probabilities; trained, stored, loaded without torch and calibrated on the mixture."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("torch")

from antpoint.cli.app import main  # noqa: E402
from antpoint.errors import ConfigError, ModelError  # noqa: E402
from antpoint.ml.experts import Experts  # noqa: E402
from antpoint.ml.kinds import KIND_HEAD, KINDS  # noqa: E402

EPOCHS = 6


class _Constant:
    """A stand-in expert that predicts one value for every window."""

    def __init__(self, value: float):
        self.value = value

    def predict(self, inputs: np.ndarray, windows: np.ndarray | None = None) -> np.ndarray:
        return np.full((inputs.shape[0], 1), self.value)


def _logits(kind_probabilities: list[list[float]]) -> np.ndarray:
    return np.log(np.asarray(kind_probabilities))


def test_the_mixture_weighs_each_expert_by_its_kind_probability():
    experts = Experts({"inner": _Constant(10.0), "outer": _Constant(20.0), "wear": _Constant(40.0)})
    pooled = np.array([[1.0], [1.0], [1.0], [1.0]])
    p = [
        [1.0 - 3e-12, 1e-12, 1e-12, 1e-12],  # none: the pooled network's own prediction
        [1e-12, 1.0 - 3e-12, 1e-12, 1e-12],  # inner: the inner expert's
        [0.25, 0.25, 0.25, 0.25],  # undecided: the plain average
        [0.5, 0.0 + 1e-300, 0.0 + 1e-300, 0.5],  # none or wear, half each
    ]
    mixed = experts.mix(pooled, _logits(p), np.zeros((4, 3, 2)))
    np.testing.assert_allclose(mixed[:, 0], [1.0, 10.0, (1 + 10 + 20 + 40) / 4, 20.5], atol=1e-9)


def test_an_expert_runs_only_on_the_windows_its_kind_weighs_in():
    class Counting(_Constant):
        rows = 0

        def predict(self, inputs, windows=None):
            Counting.rows += inputs.shape[0]
            return super().predict(inputs)

    experts = Experts({"inner": Counting(10.0)})
    sure_none = [1.0 - 1e-9, 1e-9 / 3, 1e-9 / 3, 1e-9 / 3]
    half = [0.5, 0.5 - 2e-12, 1e-12, 1e-12]
    mixed = experts.mix(np.ones((2, 1)), _logits([sure_none, half]), np.zeros((2, 3, 2)))
    assert Counting.rows == 1  # the window that is surely healthy skips the inner expert
    np.testing.assert_allclose(mixed[:, 0], [1.0, 5.5], atol=1e-8)


def test_a_kind_without_an_expert_keeps_the_pooled_prediction():
    experts = Experts({"inner": _Constant(10.0)})
    mixed = experts.mix(np.array([[3.0]]), _logits([[0.2, 0.2, 0.3, 0.3]]), np.zeros((1, 3, 2)))
    assert mixed[0, 0] == pytest.approx(0.8 * 3.0 + 0.2 * 10.0)


@pytest.fixture(scope="module")
def expert_model(kind_dataset, tmp_path_factory):
    """(trained model, checkpoint path, dataset, config): the kind dataset with experts."""
    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    config = TrainConfig(epochs=EPOCHS, patience=EPOCHS, seed=0, threads=1, experts=True)
    model = train(data, config)
    path = save_model(model, tmp_path_factory.mktemp("experts") / "experts.pt")
    return model, path, data, config


def test_every_fault_subset_gets_its_expert_and_the_checkpoint_says_so(expert_model):
    from antpoint.ml.checkpoint import load_model

    model, path, _, _ = expert_model
    section = model.extensions["experts"]
    assert section["mix"] == "kind_probability"
    assert {k: v["subsets"] for k, v in section["kinds"].items()} == {
        "inner": ["S1"],
        "outer": ["S2"],
        "wear": ["S3"],
    }
    loaded = load_model(path)
    assert loaded.experts is not None and set(loaded.experts.experts) == {"inner", "outer", "wear"}
    assert model.meta["training"]["experts"] is True


def test_the_checkpoint_predicts_the_mixture_of_independently_trained_experts(expert_model):
    """Each expert is the model ``train`` gives on its subset alone with the same settings (the
    same seed, so the same weights on the CPU): the loaded checkpoint, numpy only, predicts
    p_none * pooled + sum p_k * expert_k of those separately trained models, p the kind head's
    probabilities at the stored temperature."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.predictor import REGRESSION_HEAD
    from antpoint.ml.train import train

    model, path, data, config = expert_model
    loaded = load_model(path)
    windows = np.concatenate([s.signals[s.test] for s in data.subsets.values()])
    inputs = build_inputs(windows, loaded.spec)
    raw = loaded.heads(inputs)
    # The probabilities at the temperature fitted after training (test below).
    z = raw[KIND_HEAD] / model.extensions["experts"]["temperature"]
    z = z - z.max(axis=1, keepdims=True)
    p = np.exp(z) / np.exp(z).sum(axis=1, keepdims=True)
    expected = p[:, [0]] * loaded.norm.unscale_targets(raw[REGRESSION_HEAD])
    alone = dataclasses.replace(config, kinds=False, experts=False)
    for kind, name in (("inner", "S1"), ("outer", "S2"), ("wear", "S3")):
        separate = train(load_dataset(data.path, subsets=[name]), alone)
        expected += p[:, [KINDS.index(kind)]] * separate.predict_inputs(inputs)
    np.testing.assert_allclose(loaded.predict_inputs(inputs), expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(model.predict_inputs(inputs), expected, rtol=1e-5, atol=1e-6)


def test_the_mixture_weighs_by_the_probabilities_at_its_temperature():
    experts = Experts({"inner": _Constant(10.0)}, temperature=2.0)
    # At T = 2 the probabilities (0.2, 0.8, 0, 0) become proportional to their square roots.
    p = [[0.2, 0.8, 1e-300, 1e-300]]
    w = np.sqrt(0.8) / (np.sqrt(0.2) + np.sqrt(0.8))
    mixed = experts.mix(np.array([[0.0]]), _logits(p), np.zeros((1, 3, 2)))
    assert mixed[0, 0] == pytest.approx(10.0 * w)
    assert Experts({"inner": _Constant(10.0)}).mix(
        np.array([[0.0]]), _logits(p), np.zeros((1, 3, 2))
    )[0, 0] == pytest.approx(8.0)


def test_the_mixture_temperature_is_the_one_that_calibrates_the_kind_head_on_the_validation_part(
    expert_model,
):
    """Fitted by the log loss on the validation part, the cases early stopping watched and no
    network fitted; the calibration part stays for the intervals."""
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.temperature import fit_temperature
    from antpoint.ml.train import _pooled

    model, _, data, config = expert_model
    val = _pooled(
        data, "val", config.seed, config.validation_fraction, config.calibration_fraction,
        model.fault_heads.rule,
    )  # fmt: skip
    logits = model.heads(build_inputs(val["x"], model.spec))[KIND_HEAD]
    expected = fit_temperature(logits, val["kind"])
    section = model.extensions["experts"]
    assert expected is not None
    assert section["temperature"] == pytest.approx(expected.temperature)
    assert section["temperature_fit"] == {**expected.to_dict(), "part": "validation"}
    assert section["temperature_fit"]["n"] == int((val["kind"] >= 0).sum())


def test_without_tempering_the_mixture_weighs_by_the_heads_own_probabilities(
    expert_model, tmp_path
):
    """``--no-temper-mix`` and checkpoints from before the temperature: T = 1. The temperature
    is fitted after every network has trained, so the networks are the same either way."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.train import train
    from ml_fixtures import rewrite_checkpoint

    model, path, data, config = expert_model
    plain = train(load_dataset(data.path), dataclasses.replace(config, temper_mix=False))
    assert "temperature" not in plain.extensions["experts"]
    assert plain.experts is not None and plain.experts.temperature == 1.0
    windows = np.concatenate([s.signals[s.test] for s in data.subsets.values()])
    inputs = build_inputs(windows, model.spec)
    for name, weight in plain.net.state_dict().items():
        assert (weight == model.net.state_dict()[name]).all(), name

    def untempered(header):
        del header["extensions"]["experts"]["temperature"]

    older = load_model(rewrite_checkpoint(path, tmp_path / "older.pt", header=untempered))
    np.testing.assert_allclose(
        older.predict_inputs(inputs), plain.predict_inputs(inputs), rtol=1e-5
    )
    if model.extensions["experts"]["temperature"] != pytest.approx(1.0, abs=1e-3):
        assert not np.allclose(model.predict_inputs(inputs), plain.predict_inputs(inputs))


@pytest.mark.parametrize("temperature", [0, -1.0, "1.4", True, None])
def test_a_checkpoint_with_a_temperature_that_is_not_positive_is_refused(
    expert_model, tmp_path, temperature
):
    from antpoint.ml.checkpoint import load_model
    from ml_fixtures import rewrite_checkpoint

    def spoil(header):
        header["extensions"]["experts"]["temperature"] = temperature

    p = rewrite_checkpoint(expert_model[1], tmp_path / "bad.pt", header=spoil)
    with pytest.raises(ModelError, match="temperature must be a positive number"):
        load_model(p)


def test_the_intervals_are_calibrated_on_the_mixture(expert_model):
    """The stored calibration is the one fitted from the mixture's predictions (not the pooled
    network's) on each subset's calibration part, the cases no network fitted."""
    from antpoint.ml.calibration import fit_calibration, non_negative_targets
    from antpoint.ml.data import carve_calibration
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.ood import frame_features

    model, _, data, config = expert_model
    cal = [
        carve_calibration(s.train, config.calibration_fraction, config.seed)[1]
        for s in data.subsets.values()
    ]
    windows = np.concatenate([s.signals[i] for s, i in zip(data.subsets.values(), cal)])
    labels = np.concatenate([s.labels[i, 0] for s, i in zip(data.subsets.values(), cal)])
    inputs = build_inputs(windows, model.spec)
    features = frame_features(windows, model.spec, inputs)
    clip = bool(non_negative_targets(model)[0])

    def calibration_of(predicted):
        predicted = np.maximum(predicted, 0.0) if clip else predicted
        fitted = fit_calibration(predicted, labels, model.targets[0], clip, features=features)
        return fitted.to_extension()[0]

    mixed = model.predict_inputs(inputs)[:, 0]
    pooled = model.norm.unscale_targets(model.heads(inputs)["head"])[:, 0]
    stored = model.extensions["calibration"]
    assert stored["n_calibration"] == labels.size
    assert stored == calibration_of(mixed)
    assert stored != calibration_of(pooled)


def test_each_expert_carries_the_interval_of_its_own_predictions(expert_model):
    """For a record whose kind the user gives (predict --kind): fitted from the expert's own
    predictions on its subset's calibration part, which it did not fit, and read back from
    the checkpoint."""
    from antpoint.ml.calibration import calibrate
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.data import carve_calibration

    model, path, data, config = expert_model
    loaded = load_model(path)
    assert loaded.experts is not None
    for kind, name in (("inner", "S1"), ("outer", "S2"), ("wear", "S3")):
        sub = data.subsets[name]
        cal = carve_calibration(sub.train, config.calibration_fraction, config.seed)[1]
        header = model.extensions["experts"]["kinds"][kind]["calibration"]
        assert header["n_calibration"] == cal.size
        expert = loaded.experts.experts[kind]
        assert expert.calibration is not None and expert.calibration.n.sum() == cal.size
        # The expert as a model of its own: its predictions, the model's inputs.
        alone = SimpleNamespace(
            spec=loaded.spec,
            targets=loaded.targets,
            norm=expert.norm,
            predict_inputs=lambda inputs, windows=None, e=expert: e.predict(inputs),
        )
        refit = calibrate(alone, sub.signals[cal], sub.labels[cal])
        assert refit is not None
        prefix = f"experts/{kind}/calibration"
        assert refit.to_extension(prefix)[0] == header
    assert (
        model.extensions["experts"]["kinds"]["inner"]["calibration"]
        != (model.extensions["calibration"])
    )


def _predict_json(capsys, path, record, *extra):
    code = main(["predict", "--model", str(path), str(record), "--fs", "10000", "--json",
                 "--allow-extrapolation", *extra])  # fmt: skip
    captured = capsys.readouterr()
    return code, captured


def test_predict_with_the_kind_given_is_that_experts_answer(capsys, tmp_path, expert_model):
    """--kind wear: every window's axis error is the wear expert's, the interval the wear
    expert's own, and the kind head's reading is still reported beside it."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.predict import predict_record
    from ml_fixtures import case_signals

    _, path, _, _ = expert_model
    loaded = load_model(path)
    x = case_signals(1.0, 0.5, np.random.default_rng(3), n=2000)
    record = tmp_path / "r.csv"
    header = "left_outer_x,left_outer_y,left_pedestal_y"
    np.savetxt(record, x, delimiter=",", header=header, comments="")
    code, captured = _predict_json(capsys, path, record, "--kind", "wear")
    assert code == 0, captured.err
    given = json.loads(captured.out)
    code, captured = _predict_json(capsys, path, record)
    mixed = json.loads(captured.out)
    assert given["fault"]["kind_given"] == "wear" and mixed["fault"]["kind_given"] is None
    assert given["fault"]["probabilities"] == mixed["fault"]["probabilities"]
    direct = predict_record(loaded, x, 10_000.0, allow_extrapolation=True, kind="wear")
    assert given["axis_error_arcsec"]["median"] == pytest.approx(
        direct.as_dict()["axis_error_arcsec"]["median"]
    )
    assert loaded.experts is not None
    expert_alone = np.median(
        np.maximum(loaded.experts.experts["wear"].predict(_inputs(loaded, x)), 0.0)
    )
    assert given["axis_error_arcsec"]["median"] == pytest.approx(expert_alone, rel=1e-6)
    assert "the wear expert's" in given["calibration"]["calibrated_for"]


def test_predict_with_experts_imports_neither_torch_nor_scipy(tmp_path, expert_model):
    """A record at the model's rate needs no scipy (docs/trust.md, "Fast"): the mixture's
    temperature is fitted with scipy.optimize at training, and `predict` only divides by it.
    Imported at the top of its module, scipy.optimize took 0.31-0.46 s of every prediction."""
    from ml_fixtures import case_signals

    _, path, _, _ = expert_model
    record = tmp_path / "r.csv"
    x = case_signals(1.0, 0.5, np.random.default_rng(3), n=2000)
    header = "left_outer_x,left_outer_y,left_pedestal_y"
    np.savetxt(record, x, delimiter=",", header=header, comments="")
    code = (
        "import sys\n"
        "from antpoint.cli.app import main\n"
        f"code = main(['predict', {str(record)!r}, '--model', {str(path)!r}, '--fs', '10000',"
        " '--allow-extrapolation', '--json'])\n"
        "assert code == 0, code\n"
        "loaded = [m for m in ('torch', 'scipy') if m in sys.modules]\n"
        "assert not loaded, loaded\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["fault"]["kind"] in KINDS


def _inputs(model, x):
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.predict import cut_windows

    window = model.spec.window_samples
    return build_inputs(cut_windows(x, window, window // 2), model.spec)


@pytest.mark.parametrize(
    ("change", "why"),
    [
        ("too_few", "too few calibration cases"),  # trained so, the interval stored as null
        ("older", "a checkpoint from before it"),  # no such key at all
    ],
)
def test_an_expert_without_an_interval_of_its_own_says_why(expert_model, tmp_path, change, why):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.predict import predict_record
    from ml_fixtures import case_signals, rewrite_checkpoint

    _, path, _, _ = expert_model

    def header(head):
        section = head["extensions"]["experts"]["kinds"]["outer"]
        if change == "too_few":
            section["calibration"] = None
        else:
            del section["calibration"]

    def arrays(stored):
        for name in [n for n in stored if n.startswith("experts/outer/calibration/")]:
            del stored[name]

    p = rewrite_checkpoint(path, tmp_path / f"{change}.pt", header=header, arrays=arrays)
    x = case_signals(1.0, 0.5, np.random.default_rng(3), n=2000)
    result = predict_record(load_model(p), x, 10_000.0, allow_extrapolation=True, kind="outer")
    assert result.as_dict()["axis_error_arcsec"]["interval_90"] is None
    said = [w for w in result.warnings if "no calibrated interval of its own" in w]
    assert len(said) == 1 and why in said[0] and "outer expert" in said[0]


def test_the_report_gives_the_inner_experts_answer_where_the_envelope_shows_an_inner_line(
    capsys, tmp_path, expert_model
):
    """An inner race line in the envelope names the expert (the kind head may read an inner
    spall's quiet stretches as wear); the report then shows that expert's answer beside the
    mixture's, as predict --kind inner gives it, and not where the kind is given already."""
    _, path, _, _ = expert_model
    rec = tmp_path / "inner.h5"
    simulate = ["simulate", "--preset", "antenna", "--fault", "inner", "--defect-width-mm", "3",
                "--defect-depth-mm", "0.3", "--duration", "2", "--out", str(rec)]  # fmt: skip
    assert main(simulate) == 0
    capsys.readouterr()
    args = ["report", "--model", str(path), str(rec), "--rpm", "300", "--bearing", "antenna",
            "--allow-extrapolation", "--json"]  # fmt: skip
    assert main(args) == 0
    content = json.loads(capsys.readouterr().out)
    assert content["diagnosis"]["verdict"] == "inner"
    code, captured = _predict_json(capsys, path, rec, "--rpm", "300", "--kind", "inner")
    assert code == 0, captured.err
    given = json.loads(captured.out)["axis_error_arcsec"]
    assert content["envelope_kind"] == {"kind": "inner", "axis_error_arcsec": given}
    assert any("the inner expert estimates" in w for w in content["assessment"]["what_this_means"])
    assert main([*args, "--kind", "inner"]) == 0
    assert json.loads(capsys.readouterr().out)["envelope_kind"] is None


def test_evaluate_scores_each_subset_with_its_kind_given(capsys, expert_model):
    """evaluate --json: subsets.<S>.kind_given, the test split as predict --kind reads it:
    the subset's own expert's R^2 and RMSE, and the coverage of its own interval."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.evaluate import r2, rmse
    from antpoint.ml.inputs import build_inputs
    from ml_fixtures import evaluate_json

    _, path, data, _ = expert_model
    loaded = load_model(path)
    assert loaded.experts is not None
    out = evaluate_json(capsys, path, data.path)
    for name, kind in (("S1", "inner"), ("S2", "outer"), ("S3", "wear")):
        given = out["subsets"][name]["kind_given"]
        sub = data.subsets[name]
        truth = sub.labels[sub.test, 0]
        alone = loaded.experts.experts[kind].predict(
            build_inputs(sub.signals[sub.test], loaded.spec)
        )
        assert given["kind"] == kind
        assert given["r2"] == pytest.approx(r2(truth, alone[:, 0]), rel=1e-9)
        assert given["rmse_arcsec"] == pytest.approx(rmse(truth, alone[:, 0]), rel=1e-9)
        assert 0.0 <= given["coverage_90"] <= 1.0


def test_a_healthy_subset_gets_no_kind_given(expert_model):
    """A subset built as zero wear shows no wear: its kind is none, which has no expert."""
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.evaluate import kind_given_metrics

    _, path, data, _ = expert_model
    loaded = load_model(path)
    s3 = data.subsets["S3"]
    healthy = dataclasses.replace(
        s3,
        all_labels={
            **s3.all_labels,
            "wear_depth_um": np.zeros_like(s3.all_labels["wear_depth_um"]),
        },
    )
    r = SimpleNamespace(name="S3", y_true=s3.labels[s3.test], inputs=None)
    assert kind_given_metrics(loaded, healthy, r, s3.signals[s3.test]) is None
    assert kind_given_metrics(loaded, s3, r, s3.signals[s3.test]) is not None


def test_a_given_kind_the_kind_head_doubts_is_warned_about():
    from antpoint.ml.predict import KIND_DOUBT, kind_doubt

    fault = {"kind": "inner", "probability": 0.97, "probabilities": {"wear": 0.01}}
    assert "reads the record as inner (0.97)" in str(kind_doubt(fault, "wear"))
    assert kind_doubt({**fault, "probabilities": {"wear": KIND_DOUBT}}, "wear") is None
    assert kind_doubt(fault, None) is None


@pytest.mark.parametrize(
    ("kind", "model", "match"),
    [
        ("none", "experts", "has experts for inner, outer, wear"),
        ("spall", "experts", "has experts for inner, outer, wear"),
        ("wear", "plain", "no per-kind experts"),
    ],
)
def test_a_kind_the_model_has_no_expert_for_is_one_line(
    capsys, tmp_path, expert_model, trained_model, kind, model, match
):
    from ml_fixtures import write_csv

    path = expert_model[1] if model == "experts" else trained_model[1]
    channels = 3 if model == "experts" else 1
    x = np.random.default_rng(0).normal(size=(2000, channels))
    record = tmp_path / "r.csv"
    if channels == 1:
        write_csv(record, x[:, 0])
    else:
        header = "left_outer_x,left_outer_y,left_pedestal_y"
        np.savetxt(record, x, delimiter=",", header=header, comments="")
    code, captured = _predict_json(capsys, path, record, "--kind", kind)
    assert code == 1 and captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in captured.err


def _with_a_healthy_subset(data):
    """``data`` with an S0 built as zero wear (the robust spec's healthy subset): S3's
    windows, their wear depth zero."""
    s3 = data.subsets["S3"]
    healthy = dataclasses.replace(
        s3,
        name="S0",
        all_labels={**s3.all_labels, "wear_depth_um": np.zeros_like(s3.labels[:, 0])},
    )
    return dataclasses.replace(data, subsets={**data.subsets, "S0": healthy})


def test_a_healthy_subset_built_as_zero_wear_gets_no_expert(kind_dataset):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.kinds import KindRule
    from antpoint.ml.train import expert_subsets

    data = _with_a_healthy_subset(load_dataset(kind_dataset))
    assert expert_subsets(data, KindRule()) == {"inner": ["S1"], "outer": ["S2"], "wear": ["S3"]}
    # Asked to, the wear expert learns it too (after its own subsets); no other expert does.
    assert expert_subsets(data, KindRule(), healthy_to_wear=True) == {
        "inner": ["S1"],
        "outer": ["S2"],
        "wear": ["S3", "S0"],
    }


def test_the_wear_expert_that_learns_health_trains_on_both_subsets(kind_dataset):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = _with_a_healthy_subset(load_dataset(kind_dataset))
    config = TrainConfig(epochs=1, patience=1, seed=0, threads=1, experts=True)
    alone = train(data, config).extensions["experts"]["kinds"]["wear"]
    both = train(data, dataclasses.replace(config, wear_expert_healthy=True))
    wear = both.extensions["experts"]["kinds"]["wear"]
    assert alone["subsets"] == ["S3"] and wear["subsets"] == ["S3", "S0"]
    # The same S3 cases again as S0: twice the wear expert's fit part.
    assert wear["training"]["n_fit"] == 2 * alone["training"]["n_fit"]
    assert both.experts is not None and set(both.experts.experts) == {"inner", "outer", "wear"}


def test_the_wear_expert_learns_health_only_with_the_experts(capsys, tmp_path, kind_dataset):
    out = tmp_path / "e.pt"
    args = ["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "1",
            "--wear-expert-healthy"]  # fmt: skip
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--wear-expert-healthy: only the experts read it" in err
    assert not out.exists()


def test_experts_need_the_kind_head(kind_dataset):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    with pytest.raises(ConfigError, match="--experts --no-kinds: .* drop --no-kinds"):
        train(data, TrainConfig(epochs=1, threads=1, kinds=False, experts=True))


def test_a_checkpoint_with_a_broken_expert_is_refused(expert_model, tmp_path):
    from antpoint.ml.checkpoint import load_model
    from ml_fixtures import rewrite_checkpoint

    _, path, _, _ = expert_model

    def drop(arrays):
        del arrays["experts/outer/weights/gru.weight_hh_l0"]

    p = tmp_path / "broken.pt"
    rewrite_checkpoint(path, p, arrays=drop)
    with pytest.raises(ModelError, match="corrupt model checkpoint.*outer expert"):
        load_model(p)


def test_train_experts_on_the_command_line_then_predict(capsys, tmp_path, kind_dataset):
    from ml_fixtures import case_signals

    out = tmp_path / "e.pt"
    code = main(
        [
            "train",
            "--dataset",
            str(kind_dataset),
            "--out",
            str(out),
            "--epochs",
            "2",
            "--threads",
            "1",
            "--experts",
            "--json",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary["experts"] == {"inner": ["S1"], "outer": ["S2"], "wear": ["S3"]}
    assert "expert for outer (S2)" in captured.err
    assert main(["model", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["experts"] == summary["experts"]
    # The temperature they are mixed at, and the log loss it was fitted by.
    assert info["mix_temperature"] == summary["mix_temperature"]
    fit = summary["mix_temperature"]["fit"]
    assert summary["mix_temperature"]["temperature"] == pytest.approx(fit["temperature"])
    assert fit["part"] == "validation" and fit["log_loss_after"] <= fit["log_loss_before"]
    assert main(["model", "info", str(out)]) == 0
    assert f"validation windows: log loss {fit['log_loss_before']:.4f}" in capsys.readouterr().out
    # Each expert's own interval for --kind: the calibration cases the checkpoint holds for it
    # (training writes the key for every expert; null where its subsets held too few).
    from antpoint.ml.checkpoint import read_header

    kinds = read_header(out)["extensions"]["experts"]["kinds"]
    assert all("calibration" in k for k in kinds.values())
    assert info["expert_intervals"] == {
        kind: None if k["calibration"] is None else k["calibration"]["n_calibration"]
        for kind, k in kinds.items()
    }

    record = tmp_path / "r.csv"
    x = case_signals(1.0, 0.5, np.random.default_rng(3), n=2000)
    np.savetxt(
        record, x, delimiter=",", header="left_outer_x,left_outer_y,left_pedestal_y", comments=""
    )
    code = main(
        [
            "predict",
            "--model",
            str(out),
            str(record),
            "--fs",
            "10000",
            "--json",
            "--allow-extrapolation",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out)
    assert result["axis_error_arcsec"]["median"] >= 0.0
    assert result["fault"]["kind"] in KINDS

    page = tmp_path / "report.html"
    args = ["report", "--model", out, record, "--fs", "10000", "--rpm", "300", "--out", page]
    code = main([str(a) for a in [*args, "--allow-extrapolation"]])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "inner (S1), outer (S2), wear (S3), mixed by the kind" in page.read_text()
    # The kind given: the report's page and content say whose axis error it shows.
    given = tmp_path / "given.html"
    code = main([str(a) for a in [*args[:-1], given, "--allow-extrapolation", "--kind", "outer"]])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "the axis error below is the outer expert" in given.read_text()
    code = main(
        [str(a) for a in [*args[:-2], "--json", "--allow-extrapolation", "--kind", "outer"]]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert json.loads(captured.out)["prediction"]["fault"]["kind_given"] == "outer"


@pytest.mark.parametrize(
    ("which", "extra", "match"),
    [
        ("kind", ["--no-kinds"], "drop --no-kinds"),
        ("synthetic", [], "lacks the fault_visibility_db"),
    ],
)
def test_experts_without_the_kind_head_is_one_line_on_the_command_line(
    capsys, tmp_path, kind_dataset, synthetic_dataset, which, extra, match
):
    dataset = kind_dataset if which == "kind" else synthetic_dataset
    out = tmp_path / "e.pt"
    args = ["train", "--dataset", dataset, "--out", out, "--epochs", "1", "--experts", *extra]
    code = main([str(a) for a in args])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1 and match in err, err
    assert not out.exists()


def test_experts_need_a_subset_that_shows_a_fault(kind_dataset):
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    hidden = {
        name: dataclasses.replace(
            sub,
            all_labels={
                **sub.all_labels,
                "fault_visibility_db": np.full(sub.labels.shape[0], -200.0),
                "wear_depth_um": np.zeros(sub.labels.shape[0]),
            },
        )
        for name, sub in data.subsets.items()
    }
    data = dataclasses.replace(data, subsets=hidden)
    with pytest.raises(ConfigError, match="no subset of the dataset shows a fault"):
        train(data, TrainConfig(epochs=1, threads=1, experts=True))


@pytest.mark.parametrize("workers", [1, 2], ids=["in-turn", "in-a-worker"])
def test_the_experts_train_for_their_own_number_of_epochs(tmp_path, kind_dataset, workers):
    """--expert-epochs caps each expert, not the main network; patience still stops it."""
    from antpoint.ml.checkpoint import load_model

    out = tmp_path / "e.pt"
    args = ["train", "--dataset", kind_dataset, "--out", out, "--epochs", "2",
            "--patience", "100", "--threads", "1", "--experts", "--expert-epochs", "5",
            "--workers", workers]  # fmt: skip
    assert main([str(a) for a in args]) == 0
    header = load_model(out).header
    assert header["training"]["epochs_run"] == 2
    kinds = header["extensions"]["experts"]["kinds"]
    assert sorted(kinds) == ["inner", "outer", "wear"]
    for entry in kinds.values():
        assert entry["training"]["epochs_max"] == 5
        assert entry["training"]["epochs_run"] == 5


def test_expert_epochs_without_experts_is_one_line(capsys, tmp_path, kind_dataset):
    out = tmp_path / "e.pt"
    args = ["train", "--dataset", kind_dataset, "--out", out, "--epochs", "1",
            "--expert-epochs", "5"]  # fmt: skip
    assert main([str(a) for a in args]) == 1
    err = capsys.readouterr().err.strip()
    refusal = "--expert-epochs: only the experts read it; add --experts, or drop --expert-epochs"
    assert err == f"error: {refusal}"
    assert not out.exists()
    assert main([str(a) for a in [*args, "--experts", "--expert-epochs", "0"]]) == 1
    assert "--expert-epochs" in capsys.readouterr().err
