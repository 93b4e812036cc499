"""Time the ap10-v1 features of a dataset's worth of windows, in one pass and in blocks.

Run: python benches/bench_features.py [--windows N] [--channels C] [--repeat R]

For N windows of 200 samples and C channels (default 36,414 x 3: the fit part of the
``paper-robust`` training), builds the model inputs (``antpoint.ml.inputs.build_inputs``) two
ways: in one pass over every window, as antpoint did up to 0.2.0, and in blocks of
``BLOCK_WINDOWS`` windows, as it does now. Prints the best of R runs of each (default 3), in
seconds and frames per second, the peak memory of each (tracemalloc, a run of its own), and
whether the two give the same numbers bit for bit.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from antpoint.ml.inputs import BLOCK_WINDOWS, InputSpec, _block_inputs, build_inputs
from antpoint.signal.features import FEATURE_SET


def windows(n: int, channels: int, seed: int = 0) -> np.ndarray:
    """(n, 200, channels) float32: noise with one decaying 3 kHz burst per window, roughly a
    spall's impact (the features' cost does not depend on what the signal holds)."""
    rng = np.random.default_rng(seed)
    t = np.arange(200) / 10_000.0
    x = 0.05 * rng.standard_normal((n, 200, channels))
    start = rng.integers(0, 150, size=n)
    for i in range(n):
        tail = t[: 200 - start[i]]
        burst = np.exp(-tail / 5e-4) * np.sin(2 * np.pi * 3000.0 * tail)
        x[i, start[i] :, :] += burst[:, None]
    return x.astype(np.float32)


def best_of(repeat: int, run: Callable[[], np.ndarray]) -> tuple[float, np.ndarray]:
    best, out = float("inf"), np.empty(0)
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = run()
        best = min(best, time.perf_counter() - t0)
    return best, out


def peak_bytes(run: Callable[[], np.ndarray]) -> int:
    tracemalloc.start()
    try:
        run()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=36_414)
    ap.add_argument("--channels", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    x = windows(args.windows, args.channels)
    spec = InputSpec(
        kind="features",
        fs=10_000.0,
        window_samples=200,
        channels=tuple(f"ch{i}" for i in range(args.channels)),
        log_rms=True,
    )
    ways = {
        "one pass": lambda: _block_inputs(x, spec),
        f"blocks of {BLOCK_WINDOWS}": lambda: build_inputs(x, spec),
    }
    frames = args.windows * args.channels * spec.n_frames
    print(
        f"{FEATURE_SET} inputs of {args.windows:,} windows x 200 samples x {args.channels} "
        f"channels ({frames / 1e6:.2f} M frames), best of {args.repeat}:"
    )
    results = {}
    for name, run in ways.items():
        seconds, results[name] = best_of(args.repeat, run)
        peak = peak_bytes(run)
        print(
            f"  {name:>14}: {seconds:6.2f} s ({frames / seconds / 1e6:5.2f} M frames/s), "
            f"peak {peak / 1e6:7.0f} MB"
        )
    one, blocks = results.values()
    same = one.dtype == blocks.dtype and np.array_equal(one, blocks)
    print(f"  the same numbers bit for bit: {'yes' if same else 'NO'}")


if __name__ == "__main__":
    main()
