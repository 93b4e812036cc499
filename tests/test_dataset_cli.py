"""``antpoint dataset build`` and ``antpoint dataset info`` from the command line."""

from __future__ import annotations

import json

import h5py

from antpoint.cli.app import main
from dataset_fixtures import TINY_SPEC, write_tiny_spec


def test_build_then_info_json(tmp_path, capsys):
    spec = write_tiny_spec(tmp_path)
    out = tmp_path / "d.h5"
    assert main(["dataset", "build", "--spec", str(spec), "--out", str(out), "--chunk", "8"]) == 0
    captured = capsys.readouterr()
    assert "31 cases simulated" in captured.out

    assert main(["dataset", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["complete"] is True
    assert set(info["subsets"]) == {"S1", "S2", "S3"}
    assert {k: v["cases"] for k, v in info["subsets"].items()} == {"S1": 12, "S2": 10, "S3": 9}
    for s in info["subsets"].values():
        assert s["ok"] + s["dropped"] == s["cases"] and s["train"] + s["test"] == s["ok"]
        total = s["labels"]["total_arcsec"]
        assert total["min"] <= total["mean"] <= total["max"]
    assert 'name = "tiny"' in info["spec"]

    assert main(["dataset", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "S3" in text and "total_arcsec" in text and "complete" in text


def test_paper_spec_at_a_tiny_scale_with_a_seed(tmp_path, capsys):
    out = tmp_path / "p.h5"
    argv = [
        "dataset",
        "build",
        "--out",
        str(out),
        "--scale",
        "0.0005",
        "--seed",
        "3",
        "--threads",
        "2",
    ]
    assert main(argv) == 0
    with h5py.File(out, "r") as h5:
        assert [h5[s].attrs["n_cases"] for s in ("S1", "S2", "S3")] == [4, 4, 8]
        assert h5.attrs["seed"] == 3 and h5["S1/signals"].shape == (4, 200, 3)
    capsys.readouterr()
    # A second build must not overwrite it ...
    assert main(argv) == 1
    assert "--force" in capsys.readouterr().err
    # ... nor may another scale resume it.
    assert main([*argv[:5], "0.001", *argv[6:], "--resume"]) == 1
    assert "different spec" in capsys.readouterr().err


def test_subset_builds_those_subsets_alone_with_the_cases_of_the_whole_spec(tmp_path, capsys):
    spec = write_tiny_spec(tmp_path)
    whole, part = tmp_path / "whole.h5", tmp_path / "part.h5"
    assert main(["dataset", "build", "--spec", str(spec), "--out", str(whole)]) == 0
    argv = ["dataset", "build", "--spec", str(spec), "--out", str(part), "--subset", "S3,S1"]
    assert main(argv) == 0
    with h5py.File(whole, "r") as a, h5py.File(part, "r") as b:
        assert sorted(k for k in b if k.startswith("S")) == ["S1", "S3"]
        assert "[subsets.S2]" not in b.attrs["spec"]  # the file says what it holds
        for name in ("S1", "S3"):  # each case as the whole spec builds it
            assert (a[f"{name}/signals"][:] == b[f"{name}/signals"][:]).all()
    capsys.readouterr()
    for names, message in (("S1,S9", "no such subset; the spec has S1, S2, S3"),
                           ("S1,S1", "named twice"), (" , ", "at least one")):  # fmt: skip
        assert main([*argv[:-1], names, "--force"]) == 1
        assert message in capsys.readouterr().err


def test_bad_input_is_one_line_and_leaves_no_file(tmp_path, capsys):
    out = tmp_path / "d.h5"
    bad = write_tiny_spec(tmp_path, TINY_SPEC.replace("cases = 12", "cases = -3"))
    cases = [
        (["--spec", str(bad)], "subsets.S1.cases"),
        (["--spec", str(tmp_path / "nope.toml")], "not found"),
        (["--scale", "0"], "--scale"),
        (["--chunk", "0"], "--chunk"),
    ]
    for extra, message in cases:
        assert main(["dataset", "build", "--out", str(out), *extra]) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_info_on_a_missing_or_foreign_file(tmp_path, capsys):
    assert main(["dataset", "info", str(tmp_path / "none.h5")]) == 1
    assert "no such file" in capsys.readouterr().err
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as h5:
        h5["x"] = [1, 2]
    assert main(["dataset", "info", str(foreign)]) == 1
    assert "not an antpoint dataset" in capsys.readouterr().err


def test_an_interrupted_build_exits_130_and_resumes(tmp_path, capsys, monkeypatch):
    import antpoint.dataset as dataset

    real = dataset.build_dataset

    def ctrl_c_after_first_chunk(*args, progress, **kw):
        def relay(p):
            progress(p)
            if p.computed:
                raise KeyboardInterrupt

        return real(*args, progress=relay, **kw)

    spec, out = write_tiny_spec(tmp_path), tmp_path / "d.h5"
    argv = ["dataset", "build", "--spec", str(spec), "--out", str(out), "--chunk", "8"]
    monkeypatch.setattr(dataset, "build_dataset", ctrl_c_after_first_chunk)
    assert main(argv) == 130
    last = capsys.readouterr().err.strip().splitlines()[-1]  # below the progress bar
    assert last.startswith("interrupted: 8 of 31 cases are saved") and "--resume" in last
    assert not out.exists() and (tmp_path / "d.h5.partial").exists()
    monkeypatch.setattr(dataset, "build_dataset", real)
    assert main([*argv, "--resume"]) == 0
    assert "23 cases simulated" in capsys.readouterr().out
    assert out.exists() and not (tmp_path / "d.h5.partial").exists()
