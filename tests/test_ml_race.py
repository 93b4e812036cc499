"""The race network (antpoint.ml.race): inner against outer from the raw window. Its numpy
forward pass against torch's, how it splits the kind head's spall probability, and a model
trained with it: stored, loaded without torch, and telling the races apart."""

from __future__ import annotations

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

pytest.importorskip("torch")

import torch  # noqa: E402

from antpoint.cli.app import main  # noqa: E402
from antpoint.errors import ModelError  # noqa: E402
from antpoint.ml.kinds import KIND_HEAD, KINDS, softmax  # noqa: E402
from antpoint.ml.race import RaceNetwork, race_inputs  # noqa: E402
from antpoint.ml.race_training import (  # noqa: E402
    RACE_NETWORK,
    RaceConfig,
    RaceNet,
    fit_race_network,
)

INNER, OUTER = KINDS.index("inner"), KINDS.index("outer")


def _numpy_network(net: RaceNet) -> RaceNetwork:
    weights = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    return RaceNetwork(weights, tuple(m.stride[0] for m in net.features if hasattr(m, "stride")))


@pytest.mark.parametrize("channels, samples", [(3, 200), (1, 57), (4, 8)])
def test_the_numpy_forward_pass_is_torchs(channels, samples):
    torch.manual_seed(channels)
    net = RaceNet(channels).eval()
    x = np.random.default_rng(samples).normal(size=(5, channels, samples)).astype(np.float32)
    with torch.no_grad():
        expected = net(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(_numpy_network(net).logits(x), expected, rtol=1e-4, atol=1e-5)


def test_the_input_is_the_shape_of_the_window_not_its_level_or_offset():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(2, 200, 3))
    a = race_inputs(w)
    b = race_inputs(7.5 * w + np.array([1.0, -2.0, 30.0]))  # louder, and each channel offset
    np.testing.assert_allclose(a, b, atol=1e-5)
    assert a.shape == (2, 3, 200) and a.dtype == np.float32
    np.testing.assert_allclose(np.sqrt((a.astype(float) ** 2).mean(axis=(1, 2))), 1.0, rtol=1e-5)
    assert not race_inputs(np.zeros((1, 200, 3))).any()  # an all-zero window stays zero


class _Fixed(RaceNetwork):
    """A race network that reads every window as the given (inner, outer) probabilities."""

    def __init__(self, q):
        object.__setattr__(self, "q", np.asarray(q, dtype=float))
        object.__setattr__(self, "rows", 0)

    def probabilities(self, windows, batch_size=1024):
        object.__setattr__(self, "rows", self.rows + len(windows))
        return np.tile(self.q, (len(windows), 1))


def test_the_split_shares_the_spall_probability_as_the_race_network_reads_it():
    p = np.array([[0.1, 0.6, 0.2, 0.1], [0.5, 0.1, 0.3, 0.1]])
    split = softmax(_Fixed([0.9, 0.1]).split(np.log(p), np.zeros((2, 200, 3))))
    np.testing.assert_allclose(split.sum(axis=1), 1.0)
    np.testing.assert_allclose(split[:, [0, 3]], p[:, [0, 3]])  # none and wear keep theirs
    np.testing.assert_allclose(split[:, INNER], 0.9 * (p[:, INNER] + p[:, OUTER]))
    np.testing.assert_allclose(split[:, OUTER], 0.1 * (p[:, INNER] + p[:, OUTER]))


def test_a_window_without_a_spall_skips_the_race_network():
    race = _Fixed([0.0, 1.0])
    p = np.array([[1.0 - 2e-9, 1e-9, 1e-9, 1e-12], [0.2, 0.7, 0.05, 0.05]])
    split = softmax(race.split(np.log(p), np.zeros((2, 200, 3))))
    assert race.rows == 1
    np.testing.assert_allclose(split[0], p[0], rtol=1e-6)
    assert split[1, INNER] < 1e-200 and split[1, OUTER] == pytest.approx(0.75)


def _two_shapes(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Windows of the same level: a decaying ring at 2 kHz (label 0) or at 3 kHz (label 1)."""
    t = np.arange(200) / 10_000.0
    y = rng.integers(0, 2, n)
    start = rng.uniform(0.002, 0.015, n)
    f = np.where(y == 0, 2000.0, 3000.0)
    tau = t[None, :] - start[:, None]
    ring = np.where(tau > 0, np.exp(-tau / 0.002) * np.sin(2 * np.pi * f[:, None] * tau), 0.0)
    w = ring[:, :, None] * rng.uniform(0.5, 1.5, (n, 1, 3)) + 0.05 * rng.normal(size=(n, 200, 3))
    return w.astype(np.float32), y


def test_training_learns_two_waveforms_of_the_same_level():
    rng = np.random.default_rng(3)
    torch.set_num_threads(1)
    epochs: list = []
    batches: list = []
    weights, record = fit_race_network(_two_shapes(600, rng), _two_shapes(200, rng),
                                       RaceConfig(epochs=4, seed=0), epochs.append,
                                       batches.append)  # fmt: skip
    x, y = _two_shapes(300, rng)
    q = RaceNetwork(weights, (1, 2, 2, 1)).probabilities(x)
    assert (np.argmax(q, axis=1) == y).mean() > 0.95
    assert record["best_epoch"] >= 1 and record["val_accuracy"] > 0.95
    assert record["n_fit"]["inner"] + record["n_fit"]["outer"] == 600
    # Its progress comes as every network's does, named, with the accuracy it classifies at.
    assert [r.epoch for r in epochs] == [1, 2, 3, 4]
    assert {r.network for r in epochs} | {b.network for b in batches} == {RACE_NETWORK}
    assert epochs[-1].val_accuracy == record["history"]["val_accuracy"][-1]
    assert batches[-1].batch == batches[-1].batches and batches[-1].epoch == 4


@pytest.fixture(scope="module")
def race_model(tmp_path_factory):
    """(model, checkpoint path, dataset): a model with a race network, trained on the kind
    dataset made four times larger (its inner impacts come every 40 samples, its outer ones
    every 23; at 150 cases a subset the race network has 78 spall windows, too few to learn)."""
    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train
    from ml_fixtures import write_kind_dataset

    where = tmp_path_factory.mktemp("race")
    data = load_dataset(write_kind_dataset(where / "kinds600.h5", n=600))
    config = TrainConfig(epochs=2, patience=2, seed=0, threads=1, race=True, race_epochs=10)
    model = train(data, config)
    return model, save_model(model, where / "race.pt"), data


def test_a_trained_race_network_tells_the_races_apart(race_model):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.kinds import kind_labels

    _, path, data = race_model
    race = load_model(path).race
    assert race is not None
    for name, label in (("S1", 0), ("S2", 1)):
        sub = data.subsets[name]
        shows = kind_labels(sub.fault_kind, sub.all_labels)[sub.test] >= 1
        q = race.probabilities(sub.signals[sub.test][shows])
        assert (np.argmax(q, axis=1) == label).mean() > 0.9, name


def test_the_loaded_model_splits_as_the_trained_one_and_needs_the_windows(race_model):
    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.predictor import predict_with_heads

    model, path, data = race_model
    loaded = load_model(path)
    w = data.subsets["S2"].signals[:20]
    inputs = build_inputs(w, loaded.spec)
    got = predict_with_heads(loaded, inputs, windows=w)
    want = predict_with_heads(model, inputs, windows=w)
    np.testing.assert_allclose(softmax(got[1][KIND_HEAD]), softmax(want[1][KIND_HEAD]), atol=1e-5)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-5, atol=1e-6)
    plain = softmax(loaded.heads(inputs)[KIND_HEAD])
    split = softmax(got[1][KIND_HEAD])
    np.testing.assert_allclose(split[:, [0, 3]], plain[:, [0, 3]], rtol=1e-6, atol=1e-12)
    assert not np.allclose(split[:, INNER], plain[:, INNER])  # the race network had its say
    with pytest.raises(ModelError, match="race network reads the signal windows"):
        predict_with_heads(loaded, inputs)
    from antpoint.ml.kinds import fault_outputs

    with pytest.raises(ModelError, match="pass raw from predict_with_heads"):
        fault_outputs(loaded, inputs)  # the kind head alone would not say it skipped the split
    split_faults = fault_outputs(loaded, inputs, got[1])
    np.testing.assert_allclose(split_faults.probabilities, split)


def test_a_race_checkpoint_predicts_without_torch(race_model, tmp_path):
    _, path, data = race_model
    w = data.subsets["S1"].signals[:4]
    np.save(tmp_path / "w.npy", w)
    code = (
        "import sys, numpy as np\n"
        "from antpoint.ml.checkpoint import load_model\n"
        f"m = load_model({str(path)!r})\n"
        "assert m.race is not None\n"
        f"print(m.race.probabilities(np.load({str(tmp_path / 'w.npy')!r})).ravel().tolist())\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    from antpoint.ml.checkpoint import load_model

    got = np.array(eval(out.stdout))  # noqa: S307 - our own subprocess's list of floats
    np.testing.assert_allclose(got, load_model(path).race.probabilities(w).ravel(), atol=1e-6)


def test_a_race_network_whose_arrays_do_not_fit_is_refused(race_model):
    from dataclasses import replace

    from antpoint.ml.checkpoint import load_model

    loaded = load_model(race_model[1])
    cut = {k: v for k, v in loaded.arrays.items() if k != "race/weights/head.2.bias"}
    with pytest.raises(ModelError, match="race network is incomplete"):
        RaceNetwork.from_model(replace(loaded, arrays=cut))


def test_the_cli_refuses_a_race_dataset_without_race_and_another_window(
    kind_dataset, tmp_path, capsys
):
    from ml_fixtures import write_dataset

    out = tmp_path / "m.pt"
    args = ["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "1"]
    assert main([*args, "--race-dataset", str(kind_dataset)]) == 1
    assert "--race-dataset: only the race network reads it; add --race" in capsys.readouterr().err
    shorter = tmp_path / "shorter.h5"
    shutil.copy(kind_dataset, shorter)
    with h5py.File(shorter, "r+") as f:  # the same cases, half the window
        for name in ("S1", "S2", "S3"):
            half = f[f"{name}/signals"][:, :100]
            del f[f"{name}/signals"]
            f[f"{name}/signals"] = half
            f[name].attrs["duration"] = f[name].attrs["duration"] / 2
    assert main([*args, "--race", "--race-dataset", str(shorter)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "its window differs from the training data's" in err
    unlabelled = write_dataset(tmp_path / "unlabelled.h5")
    assert main([*args, "--race", "--race-dataset", str(unlabelled)]) == 1
    assert "it lacks the kind labels" in capsys.readouterr().err
    assert main([*args, "--race", "--no-kinds"]) == 1
    assert "--race --no-kinds" in capsys.readouterr().err
    assert not out.exists()


def test_evaluate_draws_the_confusion_matrix_of_the_split_kinds(race_model, tmp_path, capsys):
    import json

    _, path, data = race_model
    image = tmp_path / "confusion.png"
    args = ["evaluate", "--model", str(path), "--dataset", data.path, "--no-baseline"]
    assert main([*args, "--json", "--confusion", str(image)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    counts = np.array(out["classification"]["confusion_matrix"]["counts"])
    spalls = counts[INNER].sum() + counts[OUTER].sum()
    # The races are the race network's reading: it confuses almost none of them.
    assert counts[INNER, OUTER] + counts[OUTER, INNER] <= 0.02 * spalls
    assert main([*args, "--confusion", str(image)]) == 1  # it exists: --force to overwrite
    assert "exists" in capsys.readouterr().err


def test_evaluate_refuses_a_confusion_matrix_without_a_kind_head(trained_model, tmp_path, capsys):
    _, path, data = trained_model
    image = tmp_path / "confusion.png"
    assert main(["evaluate", "--model", str(path), "--dataset", data.path,
                 "--confusion", str(image)]) == 1  # fmt: skip
    assert "has no kind head" in capsys.readouterr().err and not image.exists()


def test_a_race_network_that_reads_worse_than_the_kind_head_is_left_out(kind_dataset):
    """150 cases a subset: 78 spall windows, too few for the race network, while the kind head
    reads the impacts' spacing from its features."""
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    lines: list[str] = []
    config = TrainConfig(epochs=40, patience=40, seed=0, threads=1, kind_weight=1.0, race=True,
                         race_epochs=3)  # fmt: skip
    model = train(load_dataset(kind_dataset), config, on_stage=lines.append)
    verdict = model.meta["training"]["race"]
    assert verdict["attached"] is False
    assert verdict["val_accuracy"] <= verdict["val_accuracy_kind_head"]
    assert model.race is None and "race" not in model.extensions
    assert not any(k.startswith("race/") for k in model.arrays)
    assert any(line.startswith("race network left out") for line in lines)


def test_each_epoch_is_one_line_of_the_log_at_80_columns(
    kind_dataset, tmp_path, capsys, monkeypatch
):
    # The race network's lines, the longest (with the validation accuracy), are not wrapped.
    monkeypatch.setenv("COLUMNS", "80")
    out = tmp_path / "m.pt"
    args = ["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "2",
            "--race", "--race-epochs", "2", "--threads", "1", "--workers", "1"]  # fmt: skip
    assert main(args) == 0
    lines = capsys.readouterr().err.splitlines()
    race = [line for line in lines if line.startswith(f"{RACE_NETWORK}: epoch")]
    assert len(race) == 2
    for line in race:
        assert len(line) > 80 and "val_accuracy" in line, line
        assert line.endswith((" s", "*best")), line
    assert len([line for line in lines if line.startswith("epoch ")]) == 2
