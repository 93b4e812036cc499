"""Time ``antpoint predict`` on a 10 s record, process start included, and its memory on 60 s
at 48 kHz.

Run: python benches/bench_predict.py --model one_channel.pt --model three.pt [--repeat 7]
     [--kind wear]   (also predict --kind wear, for a model with experts)
     [--spall inner] (the record of a 3 mm spall on that race of the left bearing: every
                     window then shows a spall, so a race network runs on all of them)

For each ``--model`` (repeatable: a one-channel and a three-channel model), writes in a
temporary folder a 10 s record at 10 kHz of the model's channels as CSV (its healthy machine
simulated for 1 s with 20 dB noise and repeated, or noise where the checkpoint has no machine),
runs ``python -m antpoint predict FILE --model MODEL --json --rpm SPEED`` ``--repeat`` times and
prints the best and the median wall time (the goal: under 1 s on the 2-core development
machine). Then a 60 s record at 48 kHz of the same channels as antpoint HDF5 (predict resamples
it to the model's rate) and the peak resident memory of that process (``ru_maxrss``).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from antpoint.ml.checkpoint import load_model


def base_record(model, seconds: float, fs: float, spall: str | None = None) -> np.ndarray:
    """(samples, channels) of the model's machine (1 s simulated, repeated): healthy, or with
    a 3 mm spall on the ``spall`` race of the left bearing."""
    from antpoint.physics.dofs import DOF_NAMES
    from antpoint.physics.simulate import add_noise, simulate

    channels = model.spec.channels
    config = model.machine.get("config")
    n = int(round(seconds * fs))
    if not config or not all(c in DOF_NAMES for c in channels):
        return np.random.default_rng(0).normal(size=(n, len(channels))) * 0.01
    cfg = {**config, "simulation": {**config["simulation"], "duration": 1.0, "fs": fs}}
    if spall is not None:
        fault = {"side": "left", "race": spall, "angle_deg": 270.0, "width_mm": 3.0,
                 "depth_mm": 0.1}  # fmt: skip
        cfg["faults"] = [fault]
    acc = simulate(cfg).acceleration[:, [DOF_NAMES.index(c) for c in channels]]
    acc = add_noise(acc, 20.0, np.random.default_rng(0))
    reps = int(np.ceil(n / acc.shape[0]))
    return np.tile(acc, (reps, 1))[:n]


def write_csv(path: Path, x: np.ndarray, fs: float, names) -> Path:
    t = np.arange(x.shape[0]) / fs
    with path.open("w") as f:
        f.write(",".join(["time", *names]) + "\n")
        np.savetxt(f, np.column_stack([t, x]), delimiter=",", fmt="%.9g")
    return path


def write_h5(path: Path, x: np.ndarray, fs: float, names) -> Path:
    import h5py

    with h5py.File(path, "w") as f:
        f.create_dataset("acceleration", data=x)
        f.attrs["fs"] = fs
        f.attrs["channels"] = list(names)
    return path


def run(cmd: list[str]) -> tuple[float, int]:
    """Wall time (s) and the child's peak RSS (kB), of one run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {done.stderr.strip()}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(before, after)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, action="append", required=True, help="repeatable")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--no-memory", action="store_true", help="skip the 60 s at 48 kHz record")
    ap.add_argument(
        "--kind", default=None, help="also time predict --kind KIND (models with experts)"
    )
    ap.add_argument(
        "--spall", choices=("inner", "outer"), default=None, help="a spall record, not healthy"
    )
    args = ap.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for path in args.model:
            model = load_model(path)
            fs = model.spec.fs
            speed = (model.machine.get("speed_rpm_range") or [None])[0]
            extra = ["--rpm", str(speed)] if speed else []
            names = list(model.spec.channels)
            x = base_record(model, args.seconds, fs, args.spall)
            csv = write_csv(folder / f"rec_{len(names)}.csv", x, fs, names)
            cmd = [sys.executable, "-m", "antpoint", "predict", str(csv), "--model", str(path)]
            cmd += ["--json", *extra]
            variants = [("", cmd)]
            if args.kind and model.experts is not None:
                variants.append((f" --kind {args.kind}", [*cmd, "--kind", args.kind]))
            for label, command in variants:
                times = [run(command)[0] for _ in range(args.repeat)]
                print(
                    f"{path.name}{label}: {args.seconds:g} s at {fs:g} Hz, "
                    f"{args.spall + ' spall' if args.spall else 'healthy'}, {len(names)} "
                    f"channel(s), CSV {csv.stat().st_size / 1e6:.1f} MB: best {min(times):.3f} s, "
                    f"median {statistics.median(times):.3f} s wall over {args.repeat} runs, "
                    "process start included",
                    flush=True,
                )
            if not args.no_memory:
                long = base_record(model, 60.0, 48_000.0)
                h5 = write_h5(folder / "long.h5", long, 48_000.0, names)
                cmd = [sys.executable, "-m", "antpoint", "predict", str(h5), "--model", str(path)]
                cmd += ["--json", *extra]
                wall, rss = run(cmd)
                print(
                    f"{path.name}: 60 s at 48 kHz, {len(names)} channel(s) as HDF5 "
                    f"({long.nbytes / 1e6:.0f} MB of float64): {wall:.2f} s wall, peak resident "
                    f"memory {rss / 1024:.0f} MB",
                    flush=True,
                )


if __name__ == "__main__":
    main()
