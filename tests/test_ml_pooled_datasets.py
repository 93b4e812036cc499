"""Training on several dataset files of one spec (``antpoint train --dataset a --dataset b``).

Two files built from one spec with different seeds hold different cases of the same machine
and conditions, so pooling them is simply more data. Each file keeps its own split: a case of
either file's test part must never reach training. Files that are not two draws of one spec
(the same seed, another spec, other subsets) are refused before anything is trained.
"""

from __future__ import annotations

import json
import zipfile

import h5py
import numpy as np
import pytest

from antpoint.errors import DatasetError
from antpoint.ml.data import TRAINING_COPIES, load_dataset, load_datasets, signals_size
from ml_fixtures import write_dataset


@pytest.fixture(scope="module")
def two_draws(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pool")
    a = write_dataset(folder / "a.h5", seed=0)
    b = write_dataset(folder / "b.h5", n_cases={"S1": 90, "S2": 70}, seed=1)
    return a, b


def test_pooled_subsets_hold_each_files_cases_and_keep_each_files_split(two_draws):
    a, b = two_draws
    pooled = load_datasets([a, b])
    alone = [load_dataset(a), load_dataset(b)]
    assert pooled.paths == (str(a), str(b))
    assert pooled.attrs["seeds"] == [0, 1]
    for name, sub in pooled.subsets.items():
        first, second = (d.subsets[name] for d in alone)
        n_first = first.signals.shape[0]
        assert sub.signals.shape[0] == n_first + second.signals.shape[0]
        # The train part is each file's train part, the second file's shifted past the first's
        # cases: the very same records and labels, and no file's test case among them.
        assert sub.train.size == first.train.size + second.train.size
        np.testing.assert_array_equal(sub.signals[sub.train[: first.train.size]],
                                      first.signals[first.train])  # fmt: skip
        np.testing.assert_array_equal(sub.signals[sub.train[first.train.size :]],
                                      second.signals[second.train])  # fmt: skip
        np.testing.assert_array_equal(sub.labels[sub.test[first.test.size :]],
                                      second.labels[second.test])  # fmt: skip
        assert np.intersect1d(sub.train, sub.test).size == 0
        for key, values in first.params.items():
            np.testing.assert_array_equal(sub.params[key][n_first:], second.params[key])
            np.testing.assert_array_equal(sub.params[key][:n_first], values)


def test_the_pooled_machine_spans_both_files_training_speeds(two_draws):
    a, b = two_draws
    pooled = load_datasets([a, b])
    speeds = np.concatenate(
        [s.params["operation.speed_rpm"][s.train] for d in (a, b)
         for s in load_dataset(d).subsets.values()]
    )  # fmt: skip
    assert pooled.machine["speed_rpm_range"] == [speeds.min(), speeds.max()]
    assert pooled.machine["config_sha256"] == load_dataset(a).machine["config_sha256"]


def test_one_file_is_load_dataset_itself(two_draws):
    a, _ = two_draws
    one, direct = load_datasets([a]), load_dataset(a)
    assert one.paths == (str(a),) and one.subsets.keys() == direct.subsets.keys()
    np.testing.assert_array_equal(one.subsets["S1"].train, direct.subsets["S1"].train)


def _edited_copy(src, dst, edit):
    dst.write_bytes(src.read_bytes())
    with h5py.File(dst, "r+") as f:
        edit(f)
    return dst


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("same-file", "given twice"),
        ("same-seed", "same seed as .* so it holds the same cases"),
        ("other-spec", r"another spec .*noise_snr_db: 10 against absent"),
        ("other-subsets", "holds subsets S1 but"),
        ("other-kind", "subset S2 is wear, but .*'s is outer"),
        ("other-window", "100 samples at 10000 Hz, but"),
    ],
)
def test_files_that_are_not_draws_of_one_spec_are_refused(tmp_path, two_draws, case, match):
    a, b = two_draws
    other = tmp_path / "other.h5"
    if case == "same-file":
        other = a
    elif case == "same-seed":
        other = write_dataset(other, n_cases={"S1": 40, "S2": 40}, seed=0)
    elif case == "other-spec":
        spec = 'name = "synthetic"\npreset = "antenna"\nseed = 1\nnoise_snr_db = 10\n'
        _edited_copy(b, other, lambda f: f.attrs.__setitem__("spec", spec))
    elif case == "other-subsets":
        _edited_copy(b, other, lambda f: f.__delitem__("S2"))
    elif case == "other-kind":
        _edited_copy(b, other, lambda f: f["S2"].attrs.__setitem__("fault_kind", "wear"))
    elif case == "other-window":

        def halve(f):
            for name in ("S1", "S2"):
                short = f[f"{name}/signals"][:, :100, :]
                del f[f"{name}/signals"]
                f[f"{name}/signals"] = short

        _edited_copy(b, other, halve)
    with pytest.raises(DatasetError, match=match):
        load_datasets([a, other])


def test_train_pools_repeated_datasets_and_the_checkpoint_names_them(
    capsys, tmp_path, two_draws, monkeypatch
):
    pytest.importorskip("torch")
    monkeypatch.setenv("COLUMNS", "400")  # the table's rows unwrapped
    from antpoint.cli.app import main

    a, b = two_draws
    out = tmp_path / "m.pt"
    args = ["train", "--dataset", a, "--dataset", b, "--out", out, "--epochs", 1, "--threads", 1]
    assert main([str(x) for x in args]) == 0
    err = " ".join(capsys.readouterr().err.split())
    assert f"{a} + {b}: " in err
    for n, s in load_datasets([a, b]).subsets.items():
        assert f"{n}: {s.train.size} train / {s.test.size} test" in err
    with zipfile.ZipFile(out) as z:
        header = json.loads(z.read("header.json"))
    assert header["dataset"]["paths"] == [str(a), str(b)]
    assert header["dataset"]["seeds"] == [0, 1]
    assert main(["model", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["datasets"] == [{"path": str(a), "seed": 0}, {"path": str(b), "seed": 1}]
    assert main(["model", "info", str(out)]) == 0
    assert f"{a} (seed 0) + {b} (seed 1)" in capsys.readouterr().out


def test_train_refuses_the_same_draw_twice_in_one_line(capsys, tmp_path, two_draws):
    from antpoint.cli.app import main

    a, _ = two_draws
    same = write_dataset(tmp_path / "same.h5", n_cases={"S1": 40, "S2": 40}, seed=0)
    out = tmp_path / "m.pt"
    code = main([str(x) for x in ["train", "--dataset", a, "--dataset", same, "--out", out]])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("error:") and err.count("\n") == 1, err
    assert "same seed" in err and not out.exists()


# ------------------------------------------------------------------------- memory


def test_the_signals_size_is_read_from_the_shapes_for_the_chosen_subsets_and_channels(two_draws):
    a, b = two_draws
    loaded = load_datasets([a, b], ["S1"], channels=["left_outer_x"])
    sub = loaded.subsets["S1"]
    chosen = signals_size([a, b], ["S1"], ["left_outer_x"])
    assert chosen == (sub.signals.shape[0], sub.signals.nbytes)
    every = load_datasets([a, b])
    assert signals_size([a, b]) == (
        sum(s.signals.shape[0] for s in every.subsets.values()),
        sum(s.signals.nbytes for s in every.subsets.values()),
    )


def test_train_refuses_files_larger_than_the_free_memory_before_reading_them(
    capsys, tmp_path, two_draws, monkeypatch
):
    from antpoint import limits
    from antpoint.cli.app import main

    a, b = two_draws
    _, size = signals_size([a, b])
    # Free memory for the signals once, but not for training's copies of them as well.
    monkeypatch.setattr(limits, "machine_memory", lambda: (int(1.5 * size), 8 * size))
    out = tmp_path / "m.pt"
    code = main([str(x) for x in ["train", "--dataset", a, "--dataset", b, "--out", out]])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("error:") and err.count("\n") == 1, err
    assert f"{a} + {b}: the signals of" in err
    assert f"held {TRAINING_COPIES:g} times over would need" in err
    assert not out.exists()
    # The same files fit where training's copies of their signals are free.
    monkeypatch.setattr(
        limits, "machine_memory", lambda: (int((TRAINING_COPIES + 0.5) * size), 8 * size)
    )
    load_datasets([a, b], copies=TRAINING_COPIES)
