"""Sweep of careless and hostile inputs against every antpoint command (issue 16).

Each case runs ``python -m antpoint ARGS`` in a fresh folder, under a memory limit and a time
limit, and is *handled* when it ends as the README promises:

* a bad input ("error" cases): exit status 1, exactly one line on stderr and it starts with
  ``error:`` (no traceback, no Rust panic), no file created (not even a hidden temporary), no
  input or existing output changed, and an answer within the time limit;
* a good input ("ok" cases): exit status 0 and, with ``--json``, strict JSON (no NaN or
  Infinity), no file but the outputs asked for.

The fixtures (a simulation, a tiny dataset, a model, CSV records, malformed HDF5 files,
non-UTF-8 files) are made first, with the antpoint under test. Run::

    python benches/sweep_bad_inputs.py                      # every case, 2 at a time
    python benches/sweep_bad_inputs.py --only predict -v    # the cases whose name has 'predict'
    PYTHONPATH=/path/to/other/python python benches/sweep_bad_inputs.py   # another tree

It prints every case not handled, with why, and the totals (the envelope cases, whose fixes
belong to another change, are counted apart).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TIME_LIMIT_S = 45.0
MEMORY_LIMIT = 6 << 30  # address space per case: a memory bomb fails instead of swapping

#: Values no numeric option should accept. Each option lists which of them it is given.
NONFINITE = ["nan", "inf", "-inf"]


@dataclass
class Case:
    name: str
    args: list[str]
    expect: str = "error"  # "error" or "ok"
    words: str = ""  # a word the error line should hold (reported, not judged)
    setup: dict[str, str] = field(default_factory=dict)  # files to create in the case folder

    @property
    def command(self) -> str:
        return self.name.split(":")[0]


# ------------------------------------------------------------------------------- fixtures


TINY_SPEC = """
name = "tiny"
preset = "antenna"
seed = 3
duration = 0.02
fs = 10000.0
settle = 0.002
channels = ["left_outer_x", "left_outer_y", "left_pedestal_y"]
noise_snr_db = 20.0
train_fraction = 0.7

[subsets.S1]
kind = "inner"
cases = 24
[subsets.S1.ranges]
defect_width_mm = [0.5, 8.0]
defect_depth_mm = [0.01, 0.5]

[subsets.S2]
kind = "outer"
cases = 24
[subsets.S2.ranges]
defect_angle_deg = [180.0, 360.0]
defect_width_mm = [0.5, 8.0]
defect_depth_mm = [0.01, 0.5]
"""


def _antpoint(*args: str, cwd: Path) -> None:
    subprocess.run([sys.executable, "-m", "antpoint", *args], cwd=cwd, check=True, env=_env())


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["COLUMNS"] = "200"
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def make_fixtures(fx: Path) -> None:
    import h5py

    fx.mkdir(parents=True, exist_ok=True)
    (fx / "tiny.toml").write_text(TINY_SPEC)
    _antpoint("simulate", "--duration", "0.05", "--settle", "0.005", "--out", "sim.h5", cwd=fx)
    _antpoint("dataset", "build", "--spec", "tiny.toml", "--out", "d.h5", "--threads", "1", cwd=fx)
    _antpoint(
        "train",
        "--dataset",
        "d.h5",
        "--out",
        "m.pt",
        "--epochs",
        "2",
        "--threads",
        "1",
        "--channel",
        "left_outer_y",
        cwd=fx,
    )
    rng = np.random.default_rng(0)
    fs, n = 10_000.0, 4000
    t = np.arange(n) / fs
    x = np.sin(2 * np.pi * 300 * t) + 0.1 * rng.standard_normal(n)
    np.savetxt(fx / "rec.csv", np.column_stack([t, x]), delimiter=",", header="time,acc",
               comments="")  # fmt: skip
    np.savetxt(fx / "idx.csv", np.column_stack([np.arange(n), x]), delimiter=",",
               header="time,acc", comments="")  # fmt: skip
    np.savetxt(fx / "nots.csv", x, header="acc", comments="")
    fast = np.sin(2 * np.pi * 300 * np.arange(40 * n) / 400_000.0)
    np.savetxt(fx / "fast.csv", fast, header="acc", comments="")
    huge = x.copy()
    huge[100] = 1e308
    np.savetxt(fx / "huge.csv", np.column_stack([t, huge]), delimiter=",", header="time,acc",
               comments="")  # fmt: skip
    (fx / "latin1.csv").write_bytes(b"time,acc\n0,1\n0.0001,\xff\xfe\n")
    (fx / "latin1.toml").write_bytes(b'preset = "antenna"\ndescription = "\xff\xfe"\n')
    (fx / "binary.toml").write_bytes(bytes(range(256)))
    (fx / "text.pt").write_text("time,acc\n0,1\n")
    (fx / "empty.csv").write_text("")
    (fx / "afile").write_text("not a folder")

    def h5(name: str, fill) -> None:
        with h5py.File(fx / name, "w") as f:
            fill(f)

    h5("acc_group.h5", lambda f: (f.create_group("acceleration"), f.attrs.update(fs=1e4)))
    h5(
        "acc_str.h5",
        lambda f: (
            f.create_dataset("acceleration", data=np.array([[b"a"] * 12] * 100)),
            f.attrs.update(fs=1e4),
        ),  # fmt: skip
    )
    h5(
        "fs_str.h5",
        lambda f: (
            f.create_dataset("acceleration", data=np.zeros((1000, 12))),
            f.attrs.update(fs="fast"),
        ),  # fmt: skip
    )
    h5(
        "zero_ch.h5",
        lambda f: (
            f.create_dataset("acceleration", data=np.zeros((1000, 0))),
            f.attrs.update(fs=1e4),
        ),  # fmt: skip
    )
    h5(
        "rpm0.h5",
        lambda f: (
            f.create_dataset("acceleration", data=rng.standard_normal((20000, 12))),
            f.attrs.update(fs=1e4, speed_rpm=0.0),
        ),  # fmt: skip
    )

    def variant(name: str, change) -> None:
        shutil.copy(fx / "d.h5", fx / name)
        with h5py.File(fx / name, "r+") as f:
            change(f)

    def str_labels(f) -> None:
        del f["S1/labels/total_arcsec"]
        f["S1/labels/total_arcsec"] = np.array([b"x"] * f["S1/status"].shape[0])

    def group_signals(f) -> None:
        del f["S1/signals"]
        f.create_group("S1/signals")

    variant("d_strlabels.h5", str_labels)
    variant("d_incomplete.h5", lambda f: f.attrs.__setitem__("complete", False))
    variant("d_nosignals.h5", lambda f: f["S2"].__delitem__("signals"))
    variant("d_group.h5", group_signals)
    variant("d_fsnan.h5", lambda f: f["S1"].attrs.__setitem__("fs", np.nan))
    # A checkpoint (format 2: a zip of header.json and arrays) whose sample rate is NaN.
    with zipfile.ZipFile(fx / "m.pt") as src, zipfile.ZipFile(fx / "m_nanfs.pt", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "header.json":
                header = json.loads(data)
                header["input"]["fs"] = header["fs_hz"] = float("nan")
                data = json.dumps(header).encode()
            dst.writestr(item, data)


# ------------------------------------------------------------------------------- the cases


def numeric(command: list[str], option: str, values: list[str], extra=()) -> list[Case]:
    name = " ".join(command[:2]) if command[0] == "dataset" else command[0]
    return [Case(f"{name}:{option}={v}", [*command, *extra, option, v]) for v in values]


FAST = ["--duration", "0.01", "--settle", "0.005"]
SPEC_BASE = TINY_SPEC.replace("cases = 24", "cases = 4")


def spec_with(old: str, new: str) -> str:
    assert old in SPEC_BASE, old
    return SPEC_BASE.replace(old, new, 1)


def cases() -> list[Case]:
    c: list[Case] = []
    sim = ["simulate", *FAST]
    # --------------------------------------------------------------- simulate: numbers
    c += numeric(sim, "--speed-rpm", [*NONFINITE, "1e30", "-1e30", "abc"])
    c += numeric(["simulate", "--settle", "0.005"], "--duration",
                 [*NONFINITE, "0", "-1", "1e9", "1e30", "1e-30", ""])  # fmt: skip
    c += numeric(sim, "--fs", [*NONFINITE, "0", "-1", "1e30", "1e-30"])
    c += numeric(sim, "--step", [*NONFINITE, "0", "-1", "1e-30", "1"])
    c += numeric(["simulate", "--duration", "0.01"], "--settle",
                 [*NONFINITE, "-1", "1e9", "1e30"])  # fmt: skip
    c += numeric(sim, "--wear-hours", [*NONFINITE, "-1", "1e30"])
    c += numeric(sim, "--seed", ["-1", str(2**64), str(10**30), "1.5"])
    c += numeric(sim, "--noise-snr-db", [*NONFINITE, "1e30", "-1e30", "1e4", "-1000"])
    c += numeric(sim, "--threads", ["0", "-1", "100000", "1e3"])
    fault = ["--fault", "outer"]
    c += numeric(sim, "--defect-width-mm", [*NONFINITE, "0", "-1", "1e30"], fault)
    c += numeric(sim, "--defect-depth-mm", [*NONFINITE, "-1", "1e30"], fault)
    c += numeric(sim, "--defect-angle-deg", [*NONFINITE, "1e30"], fault)
    c += [
        Case("simulate:--defect-width-mm without --fault", [*sim, "--defect-width-mm", "1"]),
        Case("simulate:--fault bogus", [*sim, "--fault", "bogus"]),
        Case("simulate:--preset bogus", [*sim, "--preset", "bogus"]),
        Case("simulate:--side up", [*sim, "--fault", "inner", "--side", "up"]),
    ]
    # --------------------------------------------------------------- simulate: files
    c += [
        Case("simulate:--out exists", [*sim, "--out", "x.h5"], setup={"x.h5": "old"}),
        Case("simulate:--plot exists", [*sim, "--plot", "x.png"], setup={"x.png": "old"}),
        Case("simulate:--out same as --plot", [*sim, "--out", "x.png", "--plot", "x.png"]),
        Case(
            "simulate:--out same as --config",
            [*sim, "--config", "c.toml", "--out", "c.toml"],
            setup={"c.toml": 'preset = "rig"\n'},
        ),  # fmt: skip
        Case("simulate:--out x.csv", [*sim, "--out", "x.csv"]),
        Case("simulate:--out x.h5 --plot x.xyz", [*sim, "--out", "x.h5", "--plot", "x.xyz"]),
        Case("simulate:--out in a missing folder", [*sim, "--out", "nope/x.h5"]),
        Case("simulate:--out a folder", [*sim, "--out", "."]),
        Case("simulate:--out under a file", [*sim, "--out", "{fx}/afile/x.h5"]),
        Case("simulate:--plot under a file", [*sim, "--plot", "{fx}/afile/x.png"]),
        Case("simulate:--plot in a missing folder", [*sim, "--plot", "nope/x.png"]),
        Case("simulate:--config missing", [*sim, "--config", "nope.toml"]),
        Case("simulate:--config a folder", [*sim, "--config", "{fx}"]),
        Case("simulate:--config latin1", [*sim, "--config", "{fx}/latin1.toml"]),
        Case("simulate:--config binary", [*sim, "--config", "{fx}/binary.toml"]),
        Case("simulate:--config a csv", [*sim, "--config", "{fx}/rec.csv"]),
    ]
    for key, value in (
        ("duration", "1e6"),
        ("fs", '"fast"'),
        ("step", "1e-30"),
        ("settle", "1e12"),
        ("fs", "1e30"),
        ("duration", "nan"),
    ):
        c.append(
            Case(
                f"simulate:config simulation.{key} = {value}",
                ["simulate", "--config", "c.toml"],
                setup={"c.toml": f'preset = "rig"\n[simulation]\n{key} = {value}\n'},
            )  # fmt: skip
        )
    c += [
        Case(
            "simulate:config wear.hours = 1e30",
            ["simulate", *FAST, "--config", "c.toml"],
            setup={"c.toml": 'preset = "rig"\n[wear]\nhours = 1e30\n'},
        ),  # fmt: skip
        Case(
            "simulate:config an unknown section",
            ["simulate", "--config", "c.toml"],
            setup={"c.toml": 'preset = "rig"\n[nonsense]\na = 1\n'},
        ),  # fmt: skip
        Case(
            "simulate:config preset = 3",
            ["simulate", "--config", "c.toml"],
            setup={"c.toml": "preset = 3\n"},
        ),  # fmt: skip
    ]
    # --------------------------------------------------------------- pointing
    pt = ["pointing"]
    c += numeric(pt, "--axis-error-arcsec", [*NONFINITE, "-1", "1e30", "abc"])
    c += numeric(
        [*pt, "--axis-error-arcsec", "5"],
        "--elevation-deg",
        ["nan", "inf", "90", "100", "-100", "0:90:0", "0:1e9:1e-9", "", "a,b", "10,,20"],
    )
    c += [
        Case("pointing:no source", pt),
        Case("pointing:two sources", [*pt, "{fx}/sim.h5", "--axis-error-arcsec", "5"]),
        Case("pointing:--table bogus", [*pt, "--table", "bogus"]),
        Case("pointing:a missing file", [*pt, "nope.h5"]),
        Case("pointing:a csv", [*pt, "{fx}/rec.csv"]),
        Case("pointing:a dataset", [*pt, "{fx}/d.h5"]),
        Case("pointing:acceleration a group", [*pt, "{fx}/acc_group.h5"]),
        Case("pointing:a folder", [*pt, "{fx}"]),
        Case(
            "pointing:--plot exists",
            [*pt, "--axis-error-arcsec", "5", "--plot", "x.png"],
            setup={"x.png": "old"},
        ),  # fmt: skip
        Case("pointing:--plot x.xyz", [*pt, "--axis-error-arcsec", "5", "--plot", "x.xyz"]),
        Case("pointing:--plot is the input", [*pt, "{fx}/sim.h5", "--plot", "{fx}/sim.h5"]),
        Case("pointing:--plot a folder", [*pt, "--axis-error-arcsec", "5", "--plot", "."]),
        Case(
            "pointing:--plot under a file",
            [*pt, "--axis-error-arcsec", "5", "--plot", "{fx}/afile/p.png"],
        ),  # fmt: skip
    ]
    # --------------------------------------------------------------- wear
    c += numeric(["wear", "--preset", "rig"], "--hours",
                 ["nan", "inf", "-1", "1e30", "abc", "", "1,,2"])  # fmt: skip
    c += numeric(["wear", "--preset", "rig"], "--increments", ["0", "-1", "1000000000", "1.5"])
    c += [
        Case("wear:--plot exists", ["wear", "--plot", "x.png"], setup={"x.png": "old"}),
        Case("wear:--plot x.xyz", ["wear", "--plot", "x.xyz"]),
        Case("wear:--plot in a missing folder", ["wear", "--plot", "nope/x.png"]),
        Case(
            "wear:--plot is the config",
            ["wear", "--config", "c.png", "--plot", "c.png"],
            setup={"c.png": 'preset = "rig"\n'},
        ),  # fmt: skip
        Case("wear:--config latin1", ["wear", "--config", "{fx}/latin1.toml"]),
        Case("wear:--config missing", ["wear", "--config", "nope.toml"]),
        Case("wear:--preset bogus", ["wear", "--preset", "bogus"]),
    ]
    # --------------------------------------------------------------- envelope (issue 19)
    env = ["envelope", "{fx}/rec.csv", "--bearing", "cwru-6205", "--rpm", "1797",
           "--resolution", "5"]  # fmt: skip
    c += numeric(env, "--threshold-db", ["nan", "-1000", "inf"])
    c += numeric(env, "--band", ["1000,1000.001", "5,1", "nan,100", "0,1e9"])
    c += numeric(env, "--contact-angle-deg", ["90", "nan", "-100"])
    c += numeric(["envelope", "{fx}/rec.csv", "--bearing", "cwru-6205", "--rpm", "1797"],
                 "--resolution", ["inf", "nan", "0", "-1"])  # fmt: skip
    c += numeric(env, "--rpm", ["0", "nan", "-1", "1e30"])
    c += numeric(["envelope", "{fx}/nots.csv", "--bearing", "cwru-6205", "--rpm", "1797"],
                 "--fs", ["nan", "0", "-1", "1e-30"])  # fmt: skip
    c += numeric(env, "--tolerance", ["nan", "-1", "5"])
    c += [
        Case("envelope:--plot exists", [*env, "--plot", "x.png"], setup={"x.png": "old"}),
        Case(
            "envelope:file rpm 0",
            ["envelope", "{fx}/rpm0.h5", "--bearing", "cwru-6205"],
            words="file",
        ),  # fmt: skip
        Case("envelope:a latin1 csv", ["envelope", "{fx}/latin1.csv", "--fs", "1e4"]),
        Case("envelope:an empty csv", ["envelope", "{fx}/empty.csv", "--fs", "1e4"]),
        Case("envelope:--bearing bogus", [*env[:2], "--bearing", "bogus"]),
    ]
    # --------------------------------------------------------------- dataset build
    build = ["dataset", "build", "--spec", "{fx}/tiny.toml", "--out", "o.h5"]
    c += numeric(build, "--scale", [*NONFINITE, "0", "-1", "1e6"])
    c += numeric(build, "--seed", ["-1", str(2**64)])
    c += numeric(build, "--threads", ["0", "-1", "100000"])
    c += numeric(build, "--chunk", ["0", "-1"])
    c += numeric([*build, "--executor", "dask"], "--workers", ["0", "-1", "100000"])
    for old, new in (
        ("duration = 0.02", "duration = 1e6"),
        ("duration = 0.02", "duration = 1e30"),
        ("fs = 10000.0", "fs = 1e30"),
        ("fs = 10000.0", "fs = 1e-30"),
        ("settle = 0.002", "settle = 1e9"),
        ("cases = 4", "cases = 100000000000"),
        ("cases = 4", "cases = 1e11"),
        ("noise_snr_db = 20.0", "noise_snr_db = 1e30"),
        ("noise_snr_db = 20.0", "noise_snr_db = -1e30"),
        ("seed = 3", "seed = -1"),
        ("seed = 3", "seed = 100000000000000000000"),
        ('channels = ["left_outer_x",', 'channels = ["left_outer_x", "left_outer_x",'),
        ("defect_width_mm = [0.5, 8.0]", "defect_width_mm = [0.5, 1e30]"),
        ("defect_depth_mm = [0.01, 0.5]", "defect_depth_mm = [0.01, nan]"),
        ("train_fraction = 0.7", "train_fraction = 1.5"),
    ):
        c.append(
            Case(f"dataset build:spec {new}", ["dataset", "build", "--spec", "s.toml", "--out",
                                               "o.h5"], setup={"s.toml": spec_with(old, new)})
        )  # fmt: skip
    c += [
        Case("dataset build:--out exists", build, setup={"o.h5": "old"}),
        Case("dataset build:--out is the spec", ["dataset", "build", "--spec", "s.toml",
                                                 "--out", "s.toml"], setup={"s.toml": SPEC_BASE}),
        Case("dataset build:--out x.csv", ["dataset", "build", "--spec", "{fx}/tiny.toml",
                                           "--out", "x.csv"]),
        Case("dataset build:--out in a missing folder", [*build[:4], "--out", "nope/o.h5"]),
        Case("dataset build:--out a folder", [*build[:4], "--out", "."]),
        Case("dataset build:--out under a file", [*build[:4], "--out", "{fx}/afile/o.h5"]),
        Case("dataset build:--spec missing", ["dataset", "build", "--spec", "no.toml", "--out",
                                              "o.h5"]),
        Case("dataset build:--spec latin1", ["dataset", "build", "--spec", "{fx}/latin1.toml",
                                             "--out", "o.h5"]),
        Case("dataset build:--spec binary", ["dataset", "build", "--spec", "{fx}/binary.toml",
                                             "--out", "o.h5"]),
        Case("dataset build:--spec a folder", ["dataset", "build", "--spec", "{fx}", "--out",
                                               "o.h5"]),
        # Resuming a build that has not started yet simply starts it.
        Case("dataset build:ok --resume without a partial", [*build, "--resume"], expect="ok"),
        Case("dataset build:--executor bogus", [*build, "--executor", "bogus"]),
    ]  # fmt: skip
    # --------------------------------------------------------------- dataset info
    c += [
        Case(f"dataset info:{name}", ["dataset", "info", path])
        for name, path in (
            ("missing", "nope.h5"),
            ("a csv", "{fx}/rec.csv"),
            ("a simulation", "{fx}/sim.h5"),
            ("a folder", "{fx}"),
            ("acceleration a group", "{fx}/acc_group.h5"),
            ("signals a group", "{fx}/d_group.h5"),
            ("a model", "{fx}/m.pt"),
        )
    ]
    # --------------------------------------------------------------- train
    tr = ["train", "--dataset", "{fx}/d.h5", "--epochs", "1", "--threads", "1"]
    out = ["--out", "m2.pt"]
    c += numeric([*tr, *out], "--epochs", ["0", "-1"])
    c += numeric([*tr, *out], "--patience", ["0", "-1"])
    c += numeric([*tr, *out], "--seed", ["-1", str(2**64)])
    c += numeric(["train", "--dataset", "{fx}/d.h5", "--epochs", "1", *out], "--threads",
                 ["0", "-1", "100000"])  # fmt: skip
    c += numeric([*tr, *out], "--batch-size", ["0", "-1"])
    c += numeric([*tr, *out], "--subset", ["S1,S1", "", ",", "S9", "all,S1"])
    c += [
        Case("train:--out is the dataset", ["train", "--dataset", "d.h5", "--out", "d.h5"],
             setup={"d.h5": "@{fx}/d.h5"}),
        Case("train:--out exists", [*tr, "--out", "m.pt"], setup={"m.pt": "old"}),
        Case("train:--out x.h5", [*tr, "--out", "x.h5"]),
        Case("train:--out in a missing folder", [*tr, "--out", "nope/m.pt"]),
        Case("train:--out a folder", [*tr, "--out", "."]),
        Case("train:--out under a file", [*tr, "--out", "{fx}/afile/m.pt"]),
        Case("train:a channel twice", [*tr, *out, "--channel", "left_outer_x", "--channel",
                                       "left_outer_x"]),
        Case("train:--channel bogus", [*tr, *out, "--channel", "bogus"]),
        Case("train:--input bogus", [*tr, *out, "--input", "bogus"]),
        Case("train:--device bogus", [*tr, *out, "--device", "bogus"]),
    ]  # fmt: skip
    for name in ("d_incomplete", "d_nosignals", "d_strlabels", "d_group", "d_fsnan"):
        c.append(
            Case(
                f"train:dataset {name}",
                [
                    "train",
                    "--dataset",
                    f"{{fx}}/{name}.h5",
                    "--epochs",
                    "1",
                    "--threads",
                    "1",
                    *out,
                ],
            )
        )
    c += [
        Case(f"train:dataset {name}", ["train", "--dataset", path, "--epochs", "1", *out])
        for name, path in (("missing", "nope.h5"), ("a csv", "{fx}/rec.csv"),
                           ("a simulation", "{fx}/sim.h5"), ("a folder", "{fx}"))
    ]  # fmt: skip
    # --------------------------------------------------------------- evaluate
    ev = ["evaluate", "--model", "{fx}/m.pt", "--dataset", "{fx}/d.h5", "--no-baseline"]
    c += numeric(ev, "--threads", ["0", "-1", "100000"])
    c += numeric(ev, "--subset", ["", "S1,S1", "S9", ","])
    c += [
        Case("evaluate:--plot exists", [*ev, "--plot", "x.png"], setup={"x.png": "old"}),
        Case("evaluate:--plot is the model", [*ev[:1], "--model", "m.png", *ev[3:], "--plot",
                                              "m.png"], setup={"m.png": "@{fx}/m.pt"}),
        Case("evaluate:--plot x.xyz", [*ev, "--plot", "x.xyz"]),
        Case("evaluate:--plot in a missing folder", [*ev, "--plot", "nope/x.png"]),
    ]  # fmt: skip
    for name, model in (
        ("an HDF5 model", "{fx}/d.h5"),
        ("a CSV model", "{fx}/text.pt"),
        ("a csv as model", "{fx}/rec.csv"),
        ("a NaN-rate model", "{fx}/m_nanfs.pt"),
        ("a missing model", "nope.pt"),
        ("a folder model", "{fx}"),
    ):
        c.append(Case(f"evaluate:{name}", ["evaluate", "--model", model, "--dataset",
                                           "{fx}/d.h5", "--no-baseline"]))  # fmt: skip
    for name in ("d_incomplete", "d_strlabels", "d_group", "d_fsnan", "d_nosignals"):
        c.append(
            Case(
                f"evaluate:dataset {name}",
                [
                    "evaluate",
                    "--model",
                    "{fx}/m.pt",
                    "--dataset",
                    f"{{fx}}/{name}.h5",
                    "--no-baseline",
                    "--subset",
                    "S1,S2",
                ],
            )
        )
    # --------------------------------------------------------------- predict
    pr = ["predict", "--model", "{fx}/m.pt"]
    c += numeric([*pr, "{fx}/nots.csv"], "--fs",
                 [*NONFINITE, "0", "-1", "1", "1e-30", "1e30", "100"])  # fmt: skip
    c += numeric([*pr, "{fx}/rec.csv"], "--hop", ["0", "-1", str(10**12)])
    c += numeric([*pr, "{fx}/rec.csv"], "--elevation-deg", ["nan", "90", "100", "-100", "inf"])
    c += numeric([*pr, "{fx}/rec.csv"], "--column", ["99", "bogus", "time"])
    c += [
        Case("predict:time column is the sample index", [*pr, "{fx}/idx.csv"], words="1 Hz"),
        Case("predict:a 1e308 sample", [*pr, "{fx}/huge.csv", "--json"]),
        Case("predict:a latin1 csv", [*pr, "{fx}/latin1.csv"]),
        Case("predict:an empty csv", [*pr, "{fx}/empty.csv"]),
        Case("predict:a missing file", [*pr, "nope.csv"]),
        Case("predict:a folder", [*pr, "{fx}"]),
        Case("predict:an unknown suffix", [*pr, "{fx}/afile"]),
        Case("predict:--channel on a csv", [*pr, "{fx}/rec.csv", "--channel", "x"]),
    ]
    for name in ("acc_group", "acc_str", "fs_str", "zero_ch", "d"):
        c.append(Case(f"predict:{name}.h5", [*pr, f"{{fx}}/{name}.h5"]))
    for name, model in (
        ("an HDF5 model", "{fx}/d.h5"),
        ("a CSV model", "{fx}/text.pt"),
        ("a NaN-rate model", "{fx}/m_nanfs.pt"),
        ("a missing model", "nope.pt"),
    ):
        c.append(Case(f"predict:{name}", ["predict", "--model", model, "{fx}/rec.csv"]))
    # --------------------------------------------------------------- usage
    c += [
        Case("usage:an unknown command", ["bogus"]),
        Case("usage:an unknown option", ["simulate", "--bogus"]),
        Case("usage:a missing value", ["simulate", "--duration"]),
    ]
    # --------------------------------------------------------------- what must work
    c += [
        Case("simulate:ok --json", [*sim, "--json"], expect="ok"),
        Case("simulate:ok --out --plot", [*sim, "--out", "x.h5", "--plot", "x.png"], expect="ok"),
        Case("pointing:ok --json", ["pointing", "--axis-error-arcsec", "5", "--json"],
             expect="ok"),
        Case("pointing:ok --table faults --json", ["pointing", "--table", "faults", "--json",
                                                   "--elevation-deg", "10,60"], expect="ok"),
        Case("pointing:ok a simulation", ["pointing", "{fx}/sim.h5", "--json"], expect="ok"),
        Case("wear:ok --json", ["wear", "--json"], expect="ok"),
        Case("dataset info:ok --json", ["dataset", "info", "{fx}/d.h5", "--json"], expect="ok"),
        Case("predict:ok --json", [*pr, "{fx}/rec.csv", "--json"], expect="ok"),
        Case("predict:ok a fast record", [*pr, "{fx}/fast.csv", "--fs", "400000", "--json"],
             expect="ok"),
        Case("evaluate:ok --json", [*ev, "--json"], expect="ok"),
        Case("envelope:ok --json", [*env, "--json"], expect="ok"),
    ]  # fmt: skip
    return c


# ------------------------------------------------------------------------------- running


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    os.setsid()


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
        if p.is_file()
    }


def _strict_json(text: str) -> str | None:
    def refuse(name: str):
        raise ValueError(f"{name} in the JSON")

    try:
        json.loads(text, parse_constant=refuse)
    except ValueError as exc:
        return str(exc)[:80]
    return None


def run_case(case: Case, fx: Path, work: Path, index: int) -> tuple[Case, list[str], str]:
    folder = work / f"{index:03d}"
    folder.mkdir()
    for name, text in case.setup.items():
        if text.startswith("@"):
            shutil.copy(text[1:].format(fx=fx), folder / name)
        else:
            (folder / name).write_text(text)
    before = _snapshot(folder)
    args = [a.format(fx=fx) for a in case.args]
    start = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "antpoint", *args],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        errors="replace",
        env=_env(),
        preexec_fn=_limits,
    )
    try:
        out, err = proc.communicate(timeout=TIME_LIMIT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, err = proc.communicate()
        return case, [f"still running after {TIME_LIMIT_S:.0f} s"], ""
    seconds = time.monotonic() - start
    problems: list[str] = []
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if "Traceback" in err:
        problems.append("traceback")
    if "panicked" in err or "PanicException" in err:
        problems.append("Rust panic")
    if proc.returncode < 0 or proc.returncode > 1:
        problems.append(f"exit {proc.returncode}")
    after = _snapshot(folder)
    new = sorted(set(after) - set(before))
    changed = sorted(k for k in before if after.get(k) != before[k])
    if case.expect == "error":
        if proc.returncode == 0:
            problems.append("exit 0 (accepted)")
        errors = [ln for ln in lines if not ln.startswith("warning:")]
        if len(errors) != 1 or not errors[0].startswith("error:"):
            if "traceback" not in problems:
                problems.append(f"{len(lines)} stderr lines, not one error line")
        if new:
            problems.append(f"left {', '.join(new)}")
        if changed:
            problems.append(f"changed {', '.join(changed)}")
    else:
        if proc.returncode != 0:
            problems.append(f"exit {proc.returncode}: {lines[-1][:100] if lines else ''}")
        if "--json" in args and proc.returncode == 0:
            bad = _strict_json(out)
            if bad:
                problems.append(bad)
        hidden = [n for n in new if Path(n).name.startswith(".")]
        if hidden:
            problems.append(f"left {', '.join(hidden)}")
    fixtures = _FIXTURES_SNAPSHOT
    if fixtures is not None and _snapshot(fx) != fixtures:
        problems.append("changed the fixtures")
    if seconds > TIME_LIMIT_S * 0.8:
        problems.append(f"took {seconds:.0f} s")
    return case, problems, (lines[-1] if lines else "")[:160]


_FIXTURES_SNAPSHOT: dict | None = None


def main() -> int:
    global _FIXTURES_SNAPSHOT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", help="run the cases whose name holds this text")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--keep", help="make the fixtures and cases in this folder and keep them")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every case")
    parser.add_argument("--json", dest="json_out", help="write the results to this JSON file")
    opts = parser.parse_args()

    root = Path(opts.keep) if opts.keep else Path(tempfile.mkdtemp(prefix="antpoint-sweep-"))
    root.mkdir(parents=True, exist_ok=True)
    fx, work = root / "fixtures", root / "cases"
    if not (fx / "m_nanfs.pt").exists():
        make_fixtures(fx)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    _FIXTURES_SNAPSHOT = _snapshot(fx)
    todo = [c for c in cases() if not opts.only or opts.only in c.name]
    results = []
    with concurrent.futures.ThreadPoolExecutor(opts.jobs) as pool:
        futures = [pool.submit(run_case, c, fx, work, i) for i, c in enumerate(todo)]
        for f in concurrent.futures.as_completed(futures):
            case, problems, last = f.result()
            results.append((case, problems, last))
            if problems or opts.verbose:
                mark = "FAIL" if problems else "ok  "
                print(f"{mark} {case.name}: {'; '.join(problems) or last}", flush=True)
    if not opts.keep:
        shutil.rmtree(root, ignore_errors=True)
    envelope = [r for r in results if r[0].command == "envelope"]
    rest = [r for r in results if r[0].command != "envelope"]
    for label, group in (("all but envelope", rest), ("envelope (issue 19)", envelope)):
        failed = sum(1 for _, p, _ in group if p)
        print(f"{label}: {len(group)} tried, {len(group) - failed} handled, {failed} failed")
    if opts.json_out:
        Path(opts.json_out).write_text(
            json.dumps(
                [{"case": c.name, "args": c.args, "problems": p, "stderr": s}
                 for c, p, s in results],
                indent=1,
            )
        )  # fmt: skip
    return 1 if any(p for _, p, _ in rest) else 0


if __name__ == "__main__":
    sys.exit(main())
