"""Benchmark: build the ``paper`` dataset spec (32,000 cases) and say where the time goes.

    python benches/bench_dataset.py                      # the whole paper spec
    python benches/bench_dataset.py --fraction 0.05      # 1,600 cases, extrapolated to 32,000
    python benches/bench_dataset.py --speedup 0.05       # also: 1 vs 2 threads, the start-up

Prints the wall time, cases/s, and the time of each stage of a chunk, summed over the chunks:
setup (sampling the parameters, the core's case dictionaries, the wear profiles of S3),
integration (the Rust core; with more than one thread, two chunks at a time are in the core,
each on all the threads, while the main thread does the rest), axis error (the
labels), visibility (the core again: each spall case's twin without its spall, for the
fault_visibility_db label), noise (and the float32 cast), writing (HDF5 gzip + flush, the
splits), and how long the writer waited for the core. Then, for each subset, its share of
the time from the first chunk to the last (chunks of two subsets may overlap: by their times
in the core) and its cases/s. With ``--fraction`` below 1 the 32,000-case figure is
extrapolated linearly from the measured cases/s of each subset.

``--speedup F`` also times ``antpoint dataset build`` as a command (a process of its own, as a
user runs it) at scale F with ``--threads 1`` and ``--threads 2``, best of ``--rounds``
interleaved rounds, and the fixed start-up (the same command for a 4-case build, scale 1e-4),
and prints the 1-to-2-thread speed-up raw and net of the start-up.

The machine may be shared: the load average is printed with each figure.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from antpoint.dataset import build_dataset, load_spec, scaled
from antpoint.dataset.build import BuildProgress
from antpoint.dataset.executors import LocalExecutor

TARGET_S = 60.0


#: The stages that run in the core (on the integration threads, overlapped by the others).
CORE_STAGES = ("integration", "visibility")


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def build_command(folder: Path, scale: float, threads: int | None) -> float:
    """Wall seconds of ``antpoint dataset build`` in a process of its own."""
    cmd = [sys.executable, "-m", "antpoint", "dataset", "build", "--spec", "paper"]
    cmd += ["--scale", repr(scale), "--out", str(folder / "cmd.h5"), "--force"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def speedup(fraction: float, rounds: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        best = {"start-up": float("inf"), 1: float("inf"), 2: float("inf")}
        for _ in range(rounds):
            best["start-up"] = min(best["start-up"], build_command(folder, 1e-4, 1))
            for threads in (1, 2):
                best[threads] = min(best[threads], build_command(folder, fraction, threads))
    n = scaled(load_spec("paper"), fraction).total_cases
    s, t1, t2 = best["start-up"], best[1], best[2]
    print(
        f"\n`antpoint dataset build --spec paper --scale {fraction:g}` ({n} cases), best of "
        f"{rounds} interleaved rounds ({load()} at the end):"
    )
    print(f"  start-up (a 4-case build, --scale 1e-4): {s:6.2f} s")
    print(f"  --threads 1: {t1:6.2f} s   --threads 2: {t2:6.2f} s")
    print(
        f"  speed-up 1 -> 2 threads: {t1 / t2:.2f} x, net of the start-up "
        f"{(t1 - s) / (t2 - s):.2f} x"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--fraction", type=float, default=1.0, help="scale of the paper spec (1 = 32,000 cases)"
    )
    ap.add_argument("--threads", type=int, default=None, help="core threads (default: all cores)")
    ap.add_argument("--chunk", type=int, default=256)
    ap.add_argument(
        "--out", type=Path, default=None, help="keep the file here (default: a temporary folder)"
    )
    ap.add_argument("--speedup", type=float, default=None, metavar="F", help="see above")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the --speedup timings")
    args = ap.parse_args()

    full = load_spec("paper")
    spec = scaled(full, args.fraction)
    # The core time of each subset (its chunks' times in the core), from the chunks as they pass
    # to the writer, and when the first and the last chunk were written (the fixed start and
    # end lie outside).
    core_s: dict[str, float] = {s.name: 0.0 for s in spec.subsets}
    marks: list[float] = []
    t0 = time.perf_counter()

    class Recording(LocalExecutor):
        def results(self, spec, pieces, threads):  # type: ignore[no-untyped-def]
            for result in super().results(spec, pieces, threads):
                core_s[result.subset] += sum(result.timings.get(k, 0.0) for k in CORE_STAGES)
                yield result

    def on_progress(p: BuildProgress) -> None:
        marks.append(time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "paper.h5"
        report = build_dataset(
            spec,
            out,
            threads=args.threads,
            chunk=args.chunk,
            force=True,
            progress=on_progress,
            executor=Recording(),
        )
        size = out.stat().st_size

    n = report.computed
    wall = report.wall_s
    print(
        f"antpoint dataset build, spec 'paper' at fraction {args.fraction:g}: {n} cases, "
        f"threads {args.threads or os.cpu_count()}, chunk {args.chunk}, {load()} at the end"
    )
    print(f"wall time {wall:.1f} s, {n / wall:.0f} cases/s, file {size / 1e6:.1f} MB")
    stages = dict(report.timings)
    waiting = stages.pop("waiting", None)
    print("stage          seconds  of wall   ms/case   (summed over the chunks)")
    for name, seconds in stages.items():
        print(f"{name:14s} {seconds:8.2f} {seconds / wall:8.1%} {1e3 * seconds / n:9.3f}")
    busy = sum(v for k, v in stages.items() if k not in CORE_STAGES)
    core = sum(stages.get(k, 0.0) for k in CORE_STAGES)
    if waiting is None:  # one thread: the stages ran in turn
        other = wall - sum(stages.values())
        print(f"{'other':14s} {other:8.2f} {other / wall:8.1%}   (checks, file open and rename)")
    else:
        print(
            f"integration and visibility: the chunks' times in the core add up to {core:.2f} s, "
            f"{core / wall:.2f} chunks in the core on average; the other stages "
            f"({busy:.2f} s on the main thread) overlapped them, and the writer waited "
            f"{waiting:.2f} s for the core"
        )
    # Chunks of different subsets overlap in a pipelined build: the time between the first and
    # the last chunk is shared out by the subsets' times in the core.
    fixed = marks[0] + (wall - marks[-1])
    running = wall - fixed
    total_core = sum(core_s.values())
    print(
        f"per subset (the {running:.1f} s from the first to the last chunk shared out by their "
        f"chunks' times in the core; {fixed:.2f} s fixed: checks, file, splits, rename):"
    )
    total_full = 0.0
    for s, s_full in zip(spec.subsets, full.subsets):
        seconds = running * core_s[s.name] / total_core
        rate = s.cases / seconds
        total_full += s_full.cases / rate
        print(f"  {s.name} ({s.kind}): {s.cases} cases in {seconds:.1f} s, {rate:.0f} cases/s")
    verdict = "meets" if total_full + fixed <= TARGET_S else "misses"
    label = "measured" if args.fraction == 1.0 else "extrapolated from the per-subset rates"
    print(
        f"whole paper spec (32,000 cases): {total_full + fixed:.1f} s {label}; "
        f"{verdict} the {TARGET_S:.0f} s target"
    )
    if args.speedup is not None:
        speedup(args.speedup, args.rounds)


if __name__ == "__main__":
    main()
