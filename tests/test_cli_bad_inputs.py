"""Every command answers a bad input the same way: exit status 1, one line on stderr that says
what is wrong, and no file written or changed (issue 16).

One row per mistake, grouped by the kind of the issue: an output that would overwrite a file
or an input, a size that does not fit, a rate ``predict`` would have to invent, a malformed
file, a number out of its range. Each row names the command line (``{fx}``: the shared
fixtures, ``{out}``: the row's own empty folder), the words the error line must hold, and the
files that must not exist afterwards; every file of both folders must be unchanged. The larger
sweep of the same promise is ``benches/sweep_bad_inputs.py``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from antpoint.cli.app import main
from antpoint.physics.dofs import N_DOF
from dataset_fixtures import TINY_SPEC

TINY = TINY_SPEC.replace("cases = 12", "cases = 4").replace("cases = 10", "cases = 4")
FAST = ["--duration", "0.01", "--settle", "0.005"]
SIM = ["simulate", *FAST]


@pytest.fixture(scope="module")
def fx(tmp_path_factory, synthetic_dataset) -> Path:
    """Inputs shared by the rows: a simulation, records, malformed HDF5, a dataset, TOML."""
    fx = tmp_path_factory.mktemp("fixtures")
    assert main([*SIM, "--out", str(fx / "sim.h5")]) == 0
    shutil.copy(synthetic_dataset, fx / "d.h5")
    (fx / "tiny.toml").write_text(TINY)
    (fx / "latin1.toml").write_bytes(b'preset = "rig"\ndescription = "\xff\xfe"\n')
    (fx / "rig.toml").write_text('preset = "rig"\n')
    (fx / "afile").write_text("a file, not a folder")
    fs, n = 10_000.0, 4000
    rng = np.random.default_rng(1)
    x = np.sin(2 * np.pi * 300 * np.arange(n) / fs) + 0.1 * rng.standard_normal(n)
    t = np.arange(n) / fs
    np.savetxt(fx / "idx.csv", np.column_stack([np.arange(n), x]), delimiter=",",
               header="time,acc", comments="")  # fmt: skip
    np.savetxt(fx / "nots.csv", x, header="acc", comments="")
    huge = x.copy()
    huge[10] = 1e308
    np.savetxt(fx / "huge.csv", np.column_stack([t, huge]), delimiter=",", header="time,acc",
               comments="")  # fmt: skip
    (fx / "text.pt").write_text("time,acc\n0,1\n")
    m = 12_000  # 1.2 s of noise: a record the envelope analysis can resolve to 1 Hz
    np.savetxt(fx / "env.csv", np.column_stack([np.arange(m) / fs, rng.standard_normal(m)]),
               delimiter=",", header="time,acc", comments="")  # fmt: skip
    with h5py.File(fx / "acc_group.h5", "w") as f:
        f.create_group("acceleration")
        f.attrs["fs"] = fs
    with h5py.File(fx / "acc_str.h5", "w") as f:
        f["acceleration"] = np.array([[b"a"] * 12] * 100)
        f.attrs["fs"] = fs
    with h5py.File(fx / "fs_str.h5", "w") as f:
        f["acceleration"] = np.zeros((1000, N_DOF))
        f.attrs["fs"] = "fast"
    with h5py.File(fx / "zero_ch.h5", "w") as f:
        f["acceleration"] = np.zeros((1000, 0))
        f.attrs["fs"] = fs

    def variant(name: str, change) -> None:
        shutil.copy(synthetic_dataset, fx / name)
        with h5py.File(fx / name, "r+") as f:
            change(f)

    def str_labels(f) -> None:
        del f["S1/labels/total_arcsec"]
        f["S1/labels/total_arcsec"] = np.array([b"x"] * f["S1/status"].shape[0])

    variant("d_strlabels.h5", str_labels)
    variant("d_incomplete.h5", lambda f: f.attrs.__setitem__("complete", False))
    variant("d_nosignals.h5", lambda f: f["S2"].__delitem__("signals"))
    return fx


@pytest.fixture(scope="module")
def model(fx, trained_model) -> Path:
    """The session's trained checkpoint, and one whose sample rate is NaN."""
    from ml_fixtures import rewrite_checkpoint

    path = fx / "m.pt"
    shutil.copy(trained_model[1], path)
    rewrite_checkpoint(path, fx / "m_nanfs.pt", header=lambda h: h["input"].update(fs=float("nan")))
    return path


EXISTING = {"old.h5": "old", "old.png": "old", "old.pt": "old"}

ENV = ["envelope", "{fx}/env.csv", "--bearing", "antenna", "--rpm", "300"]
ENV_GEOMETRY = ["envelope", "{fx}/env.csv", "--n-balls", "9", "--ball-diameter-mm", "7.94",
                "--pitch-diameter-mm", "39.04", "--rpm", "1800"]  # fmt: skip

# (id, command line, words the one error line holds, files that must not exist afterwards)
ROWS: list[tuple[str, list[str], str, list[str]]] = [
    # 1. An existing output needs --force; an output is never an input, nor another output.
    ("simulate --out exists", [*SIM, "--out", "{out}/old.h5"], "exists; pass --force", []),
    ("simulate --plot exists", [*SIM, "--plot", "{out}/old.png"], "exists; pass --force", []),
    ("simulate --out is --plot", [*SIM, "--out", "{out}/x.h5", "--plot", "{out}/x.h5"],
     "is also --out", ["x.h5"]),
    ("simulate --out is --config", [*SIM, "--config", "{out}/c.h5", "--out", "{out}/c.h5"],
     "is the input --config", []),
    ("train --out is --dataset", ["train", "--dataset", "{fx}/d.h5", "--out", "{fx}/d.h5"],
     "is the input --dataset", []),
    ("train --out exists", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/old.pt"],
     "exists; pass --force", []),
    ("pointing --plot exists", ["pointing", "--axis-error-arcsec", "1", "--plot",
                                "{out}/old.png"], "exists; pass --force", []),
    ("pointing --plot is the input", ["pointing", "{fx}/sim.h5", "--plot", "{fx}/sim.h5"],
     "is the input SIMULATION", []),
    ("wear --plot exists", ["wear", "--plot", "{out}/old.png"], "exists; pass --force", []),
    ("wear --plot is --config", ["wear", "--config", "{out}/c.png", "--plot", "{out}/c.png"],
     "is the input --config", []),
    ("evaluate --plot exists", ["evaluate", "--model", "{fx}/m.pt", "--dataset", "{fx}/d.h5",
                                "--plot", "{out}/old.png"], "exists; pass --force", []),
    ("dataset build --out is --spec", ["dataset", "build", "--spec", "{out}/s.h5", "--out",
                                       "{out}/s.h5"], "is the input --spec", []),
    ("dataset build --out exists", ["dataset", "build", "--spec", "{fx}/tiny.toml", "--out",
                                    "{out}/old.h5"], "exists; pass --force", []),
    ("envelope --plot exists", [*ENV, "--plot", "{out}/old.png"], "exists; pass --force", []),
    ("envelope --plot is the input", [*ENV, "--plot", "{fx}/env.csv"], "is the input FILE", []),
    # 6. Nonsense numbers of the envelope analysis.
    ("envelope --threshold-db nan", [*ENV, "--threshold-db", "nan"], "--threshold-db nan", []),
    ("envelope --threshold-db -1000", [*ENV, "--threshold-db", "-1000"], "--threshold-db", []),
    ("envelope --resolution inf", [*ENV, "--resolution", "inf"], "--resolution inf", []),
    ("envelope --tolerance 2", [*ENV, "--tolerance", "2"], "--tolerance", []),
    ("envelope a 0.001 Hz band", [*ENV, "--band", "1000,1000.001"], "narrower than twice", []),
    ("envelope --contact-angle-deg 90", [*ENV_GEOMETRY, "--contact-angle-deg", "90"],
     "--contact-angle-deg 90", []),
    # 6. ... and an output has the type its suffix says.
    ("simulate --out x.csv", [*SIM, "--out", "{out}/x.csv"], "expected .h5 or .hdf5", ["x.csv"]),
    ("train --out x.h5", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/x.h5"],
     "expected .pt or .pth", ["x.h5"]),
    ("dataset build --out x.csv", ["dataset", "build", "--spec", "{fx}/tiny.toml", "--out",
                                   "{out}/x.csv"], "expected .h5", ["x.csv"]),
    # 8. Every output is checked before the work: nothing is written when one is wrong.
    ("simulate --out ok, --plot x.xyz", [*SIM, "--out", "{out}/x.h5", "--plot", "{out}/x.xyz"],
     "unknown image type", ["x.h5", "x.xyz"]),
    ("simulate --out in a missing folder", [*SIM, "--out", "{out}/no/x.h5"], "does not exist",
     []),
    # 5. A folder that cannot hold the output is one line, not a traceback.
    ("simulate --out under a file", [*SIM, "--out", "{fx}/afile/x.h5"], "is not a folder", []),
    ("train --out under a file", ["train", "--dataset", "{fx}/d.h5", "--out",
                                  "{fx}/afile/m.pt"], "is not a folder", []),
    ("dataset build --out a folder", ["dataset", "build", "--spec", "{fx}/tiny.toml", "--out",
                                      "{out}"], "is a folder", []),
    # 2. Sizes are estimated and refused before anything is allocated or run.
    ("simulate --duration 1e9", [*SIM, "--duration", "1e9"], "PB of memory", []),
    ("simulate --duration 1e30", [*SIM, "--duration", "1e30"], "of memory", []),
    ("simulate --step 1e-30", [*SIM, "--step", "1e-30"], "RK4 steps", []),
    ("simulate --settle 1e9", [*SIM, "--settle", "1e9"], "RK4 steps", []),
    ("simulate --fs 1e30", [*SIM, "--fs", "1e30"], "simulation.step", []),
    ("simulate --threads 100000", [*SIM, "--threads", "100000"], "threads per core", []),
    ("wear --increments 1e9", ["wear", "--increments", "1000000000"], "from 1 to 1000", []),
    ("wear --increments x hours", ["wear", "--increments", "1000", "--hours",
                                   "1,2,3,4,5,6,7,8,9,10,11"], "load distribution", []),
    ("dataset build --scale 1e6", ["dataset", "build", "--scale", "1e6", "--out",
                                   "{out}/p.h5"], "of memory", ["p.h5", "p.h5.partial"]),
    ("dataset build spec duration 1e6", ["dataset", "build", "--spec", "{out}/long.toml",
                                         "--out", "{out}/p.h5"], "of memory",
     ["p.h5", "p.h5.partial"]),
    ("dataset build spec cases 1e11", ["dataset", "build", "--spec", "{out}/many.toml",
                                       "--out", "{out}/p.h5"], "of memory",
     ["p.h5", "p.h5.partial"]),
    ("dataset build --threads 100000", ["dataset", "build", "--spec", "{fx}/tiny.toml",
                                        "--out", "{out}/p.h5", "--threads", "100000"],
     "threads per core", ["p.h5"]),
    ("train --threads 100000", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/m.pt",
                                "--threads", "100000"], "threads per core", ["m.pt"]),
    ("evaluate --threads 0", ["evaluate", "--model", "{fx}/m.pt", "--dataset", "{fx}/d.h5",
                              "--threads", "0"], "positive number of threads", []),
    # 4. predict refuses a rate it would have to invent.
    ("predict, time column = sample index", ["predict", "--model", "{fx}/m.pt",
                                             "{fx}/idx.csv"], "1 Hz (inferred from the time "
     "column of idx.csv)", []),
    ("predict --fs 1", ["predict", "--model", "{fx}/m.pt", "{fx}/nots.csv", "--fs", "1"],
     "1 Hz (given by --fs)", []),
    ("predict --fs 1e-30", ["predict", "--model", "{fx}/m.pt", "{fx}/nots.csv", "--fs",
                            "1e-30"], "not that of a vibration record", []),
    ("predict --fs 1000", ["predict", "--model", "{fx}/m.pt", "{fx}/nots.csv", "--fs", "1000"],
     "upsampled more than 8 times", []),
    # 5. Ordinary mistakes are one line: seeds, noise, encodings, malformed files.
    ("simulate --seed -1", [*SIM, "--seed", "-1"], "expected a seed", []),
    ("simulate --seed 2**64", [*SIM, "--seed", str(2**64)], "expected a seed", []),
    ("train --seed -1", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/m.pt", "--seed",
                         "-1"], "expected a seed", ["m.pt"]),
    ("dataset build --seed 2**64", ["dataset", "build", "--spec", "{fx}/tiny.toml", "--out",
                                    "{out}/p.h5", "--seed", str(2**64)], "expected a seed",
     ["p.h5"]),
    ("simulate --noise-snr-db 1e30", [*SIM, "--noise-snr-db", "1e30"], "from -60 to 200", []),
    ("simulate --noise-snr-db -1e30", [*SIM, "--noise-snr-db", "-1e30"], "from -60 to 200", []),
    ("simulate --config latin1", [*SIM, "--config", "{fx}/latin1.toml"], "not UTF-8", []),
    ("wear --config latin1", ["wear", "--config", "{fx}/latin1.toml"], "not UTF-8", []),
    ("predict acceleration a group", ["predict", "--model", "{fx}/m.pt", "{fx}/acc_group.h5"],
     "is a group", []),
    ("predict string samples", ["predict", "--model", "{fx}/m.pt", "{fx}/acc_str.h5"],
     "expected numbers", []),
    ("predict a string fs", ["predict", "--model", "{fx}/m.pt", "{fx}/fs_str.h5"],
     "must be one number", []),
    ("predict zero channels", ["predict", "--model", "{fx}/m.pt", "{fx}/zero_ch.h5"],
     "holds no samples", []),
    ("train string labels", ["train", "--dataset", "{fx}/d_strlabels.h5", "--out",
                             "{out}/m.pt"], "expected numbers", ["m.pt"]),
    ("predict, a NaN-rate model", ["predict", "--model", "{fx}/m_nanfs.pt", "{fx}/nots.csv",
                                   "--fs", "1e4"], "sample rate must be positive", []),
    # 6. Nonsense is refused, not computed.
    ("wear --hours 1e30", ["wear", "--hours", "1e30"], "from 0 to 1e+06", []),
    ("train --subset S1,S1", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/m.pt",
                              "--subset", "S1,S1"], "given twice", ["m.pt"]),
    ("train a channel twice", ["train", "--dataset", "{fx}/d.h5", "--out", "{out}/m.pt",
                               "--channel", "left_outer_x", "--channel", "left_outer_x"],
     "given twice", ["m.pt"]),
    ("evaluate --subset ''", ["evaluate", "--model", "{fx}/m.pt", "--dataset", "{fx}/d.h5",
                              "--subset", ""], "--subset", []),
    ("train an incomplete dataset", ["train", "--dataset", "{fx}/d_incomplete.h5", "--out",
                                     "{out}/m.pt"], "not complete", ["m.pt"]),
    ("evaluate an incomplete dataset", ["evaluate", "--model", "{fx}/m.pt", "--dataset",
                                        "{fx}/d_incomplete.h5"], "not complete", []),
    ("train a subset without signals", ["train", "--dataset", "{fx}/d_nosignals.h5", "--out",
                                        "{out}/m.pt"], "no dataset 'signals'", ["m.pt"]),
    ("predict a 1e308 sample", ["predict", "--model", "{fx}/m.pt", "{fx}/huge.csv", "--json"],
     "too large for the features", []),
    # 9. A file that is not a model says what it is, and never advises weights_only=False.
    ("predict, an HDF5 model", ["predict", "--model", "{fx}/d.h5", "{fx}/nots.csv"],
     "it is an HDF5 file", []),
    ("predict, a CSV model", ["predict", "--model", "{fx}/text.pt", "{fx}/nots.csv"],
     "a text file", []),
]  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "words", "absent"), [r[1:] for r in ROWS], ids=[r[0] for r in ROWS]
)
def test_a_bad_input_is_one_line_exit_1_and_no_file(
    capsys, tmp_path, fx, model, argv, words, absent
):
    out = tmp_path / "out"
    out.mkdir()
    for name, text in EXISTING.items():
        (out / name).write_text(text)
    (out / "c.h5").write_text('preset = "rig"\n')
    (out / "c.png").write_text('preset = "rig"\n')
    (out / "s.h5").write_text(TINY)
    (out / "long.toml").write_text(TINY.replace("duration = 0.01", "duration = 1e6"))
    (out / "many.toml").write_text(TINY.replace("cases = 4", "cases = 100000000000", 1))
    before = _snapshot(out) | _snapshot(fx)
    args = [a.format(fx=fx, out=out) for a in argv]

    code = main(args)

    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 1, err
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert words in lines[0], err
    assert "weights_only" not in err and "Traceback" not in err
    for name in absent:
        assert not (out / name).exists(), name
    assert _snapshot(out) | _snapshot(fx) == before  # nothing written, changed or left hidden


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_force_overwrites_an_existing_output(capsys, tmp_path):
    out, png = tmp_path / "run.h5", tmp_path / "run.png"
    out.write_text("old")
    png.write_text("old")
    assert main([*SIM, "--out", str(out), "--plot", str(png), "--force"]) == 0
    assert h5py.is_hdf5(out) and png.read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5", "run.png"]


def test_a_fast_record_is_downsampled_without_complaint(capsys, tmp_path, model):
    fs = 400_000.0
    x = np.sin(2 * np.pi * 300 * np.arange(160_000) / fs)
    np.savetxt(tmp_path / "fast.csv", x, header="acc", comments="")
    code = main(["predict", "--model", str(model), str(tmp_path / "fast.csv"), "--fs", str(fs)])
    assert code == 0, capsys.readouterr().err


def test_an_output_folder_that_refuses_writing_is_one_line(capsys, tmp_path, monkeypatch):
    """Checked with os.access before the work (a root user passes it, so the folder's refusal
    is simulated); the atomic writer's own temporary file would fail the same way."""
    import os

    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == tmp_path else real(p, m))
    assert main([*SIM, "--out", str(tmp_path / "x.h5")]) == 1
    assert "is not writable" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["train", "evaluate"])
def test_a_dataset_larger_than_the_free_memory_is_refused_before_it_is_read(
    capsys, tmp_path, fx, model, monkeypatch, command
):
    from antpoint import limits

    monkeypatch.setattr(limits, "machine_memory", lambda: (1000, 10**9))
    args = {
        "train": ["train", "--dataset", str(fx / "d.h5"), "--out", str(tmp_path / "m.pt")],
        "evaluate": ["evaluate", "--model", str(model), "--dataset", str(fx / "d.h5"),
                     "--json"],
    }[command]  # fmt: skip
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1, err
    assert "of memory; this machine has 1 kB available" in err
    assert list(tmp_path.iterdir()) == []
