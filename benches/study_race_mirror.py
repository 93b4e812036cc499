"""Whether a misread race is a physical limit: the closest record a spall on the other race gives.

A model reads a few 20 ms windows of an inner race spall as an outer one, and the other way
round (docs/learning.md, "The kind on the full paper dataset"). One ball pass over either race
is an impact between the same two bodies, so the question is whether the window could have come
from the other race at all. For each such window this study simulates the case again (its clean
record, the spall as drawn) and searches the **mirror**: the same case with the spall moved to
the other race, its angle, width and depth free inside the spec's ranges, for the record
closest to the case's own. Closeness is measured in units of the measurement noise the spec
adds (white, per channel, ``noise_snr_db`` below the clean record's power, plus any floor):

    d' = sqrt( sum over samples and channels of (a - a_mirror)^2 / noise variance )

the separation of the two records for an ideal observer that knows both: it tells them apart
with error Phi(-d'/2), so d' below 2 is a window no classifier could read reliably. Beside it,
the mismatch: the energy of a - a_mirror against the energy the spall adds to the record
(dB; 0 dB: the other race explains nothing of it).

The search (about 2,500 runs of the core per window, several seconds): the angle on a grid
(0.25 degree) at the case's width and depth, scored on the record's envelope; the eight best
places at least a degree apart refined to 0.01 degree; a width x depth grid around the best
three; then Nelder-Mead on (angle, log width, log depth). Given a spall of the same race, it
finds the spall again (tests/test_bench_race_mirror.py). It finds a close mirror, not provably
the closest: d' is an upper bound on the true separation.

The windows: every misread one (the race read as the other race) of the test split of each
spall subset, and ``--right`` correctly read ones drawn at random, as a comparison.

Run: python benches/study_race_mirror.py --model paper.pt --dataset paper.h5 [--right 30]
     [--wrong N] [--subsets S1,S2] [--threads 2] [--seed 0] [--json out.json]
     [--plot out.png]; or --replot out.json --plot out.png to draw an earlier run
"""

from __future__ import annotations

import argparse
import copy
import json
import time

import numpy as np
from scipy.optimize import minimize
from scipy.stats import norm

from antpoint.dataset.chunk import (
    case_noise,
    native_cases,
    record_samples,
    record_starts,
    stored_record,
)
from antpoint.dataset.spec import DatasetSpec, parse_spec
from antpoint.dataset.visibility import cut_records, twin_without_spall
from antpoint.jsonsafe import dumps
from antpoint.ml.checkpoint import load_model
from antpoint.ml.data import load_dataset
from antpoint.ml.evaluate import classify
from antpoint.ml.kinds import KINDS
from antpoint.native_types import NativeCase
from antpoint.physics.simulate import DOF_NAMES, noise_variance, simulate_batch

DEG = np.pi / 180.0
OTHER = {"inner": "outer", "outer": "inner"}
#: Samples of the envelope's moving average (1 ms at 10 kHz).
ENVELOPE = 10
#: Places of the coarse grid refined.
CANDIDATES = 8


class Mirrors:
    """The records of one spec's cases and their mirrors, run on the core. The mirror's spall is
    on ``race`` (default: the other race than the subset's), inside the ranges of the spec's
    subset of that race (the mirror's prior)."""

    def __init__(self, spec: DatasetSpec, subset: str, threads: int, race: str | None = None):
        self.spec, self.subset, self.threads = spec, spec.subset(subset), threads
        self.race = race or OTHER[self.subset.kind]
        self.columns = [DOF_NAMES.index(c) for c in spec.channels]
        self.samples = record_samples(spec)
        prior = [s for s in spec.subsets if s.kind == self.race]
        if not prior:
            raise SystemExit(f"the spec has no {self.race} race subset")
        ranges = prior[0].ranges
        self.width = tuple(1e-3 * v for v in ranges["defect_width_mm"])
        self.depth = tuple(1e-3 * v for v in ranges["defect_depth_mm"])
        self.angle = ranges["defect_angle_deg"]

    def context(self, cases: list[NativeCase]) -> np.ndarray:
        """(cases, context samples, channels): each case's clean simulated context."""
        r = simulate_batch([], native_cases=cases, threads=self.threads, chunk=max(1, len(cases)))
        return r.acceleration[:, :, self.columns].astype(float)

    def run(self, cases: list[NativeCase], starts: np.ndarray) -> np.ndarray:
        """(cases, samples, channels): the clean stored part of each case's record."""
        return cut_records(self.context(cases), starts, self.samples)

    def cases(self, indices: np.ndarray) -> tuple[list[NativeCase], dict, np.ndarray]:
        cases, params = native_cases(self.spec, self.subset, indices)
        return cases, params, record_starts(self.spec, params, len(indices))

    def mirror(self, case: NativeCase, angle: float, width: float, depth: float) -> NativeCase:
        m = copy.deepcopy(case)
        m["faults"][0].update(race=self.race, angle=angle, width=width, depth=depth)
        return m

    def search(
        self, case: NativeCase, start: int, a: np.ndarray, a0: np.ndarray, var: np.ndarray
    ) -> tuple:
        """The mirror of ``case`` closest to its record ``a`` (``a0``: the record without the
        spall, the same for the mirror): (d'^2, angle, width, depth)."""

        def records(params: list[tuple[float, float, float]]) -> np.ndarray:
            out = [self.mirror(case, float(x), float(w), float(d)) for x, w, d in params]
            return self.run(out, np.full(len(out), start))

        def variants(params: list[tuple[float, float, float]]) -> np.ndarray:
            return ((a[None] - records(params)) ** 2 / var).sum(axis=(1, 2))

        def envelope(added: np.ndarray) -> np.ndarray:
            """(..., samples): the added vibration's amplitude envelope, over ~1 ms."""
            power = (added**2 / var).sum(axis=-1)
            kernel = np.ones(ENVELOPE) / ENVELOPE
            return np.sqrt(np.apply_along_axis(np.convolve, -1, power, kernel, mode="same"))

        f = case["faults"][0]
        w0, d0 = f["width"], f["depth"]
        # The coarse grid is scored on the envelope: 0.25 degree moves an impact by a third of
        # a millisecond, so the waveforms of a near miss are out of phase and score worse than
        # no impact at all, while their envelopes already agree.
        grid = np.arange(self.angle[0], self.angle[1], 0.25) * DEG
        env = envelope(records([(x, w0, d0) for x in grid]) - a0)
        s = ((env - envelope(a - a0)[None]) ** 2).sum(axis=1)
        # The best few places at least a degree apart: a spall one ball spacing away (16 degrees
        # on the paper's bearing) is struck by the next ball at the same time, and its envelope
        # is nearly as close.
        picked: list[int] = []
        for j in np.argsort(s):
            if all(abs(j - k) >= 4 for k in picked):
                picked.append(int(j))
            if len(picked) == CANDIDATES:
                break
        refined = []
        for j in picked:
            fine = grid[j] + np.arange(-0.3, 0.3, 0.01) * DEG
            sf = variants([(x, w0, d0) for x in fine])
            k = int(np.argmin(sf))
            refined.append((float(sf[k]), fine[k], w0, d0))
        # Width and depth around the best three: at the case's own width the right place may
        # still score worse than a neighbour's.
        best = min(refined)
        for _, ang, w, d in sorted(refined)[:3]:
            for wf in (0.7, 0.85, 1.0, 1.2, 1.45):
                for df in (0.6, 1.0, 1.6):
                    ww = float(np.clip(w * wf, *self.width))
                    dd = float(np.clip(d * df, *self.depth))
                    fine = ang + np.arange(-0.2, 0.2, 0.02) * DEG
                    sf = variants([(x, ww, dd) for x in fine])
                    k = int(np.argmin(sf))
                    best = min(best, (float(sf[k]), fine[k], ww, dd))

        def unpack(x: np.ndarray) -> tuple[float, float, float]:
            return (x[0] * DEG, float(np.clip(np.exp(x[1]), *self.width)),
                    float(np.clip(np.exp(x[2]), *self.depth)))  # fmt: skip

        x0 = np.array([best[1] / DEG, np.log(best[2]), np.log(best[3])])
        simplex = x0 + np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.1, 0], [0, 0, 0.15]])
        r = minimize(lambda x: float(variants([unpack(x)])[0]), x0, method="Nelder-Mead",
                     options={"initial_simplex": simplex, "maxfev": 150,
                              "xatol": 1e-4, "fatol": 1e-3})  # fmt: skip
        return min(best, (float(r.fun), *unpack(r.x)))


def study(m: Mirrors, indices: np.ndarray, stored: np.ndarray) -> list[dict]:
    """One row per window: its d', mismatch and the mirror found."""
    cases, params, starts = m.cases(indices)
    context = m.context(cases)
    a = cut_records(context, starts, m.samples)
    a0 = m.run([twin_without_spall(c) for c in cases], starts)
    rows = []
    for j, i in enumerate(indices):
        # The case simulated again, with the build's own noise, must give the stored window.
        snr, floor = case_noise(m.spec, params, j)
        window = stored_record(m.spec, m.subset, int(i), context[j], starts[j], (snr, floor))
        if not np.allclose(window, stored[j], rtol=1e-5, atol=1e-6 * np.abs(stored[j]).max()):
            raise SystemExit(f"{m.subset.name} case {i}: the simulation does not give the stored "
                             "record (another antpoint build or spec?)")  # fmt: skip
        var = noise_variance(context[j], snr, floor)[0]  # (channels,)
        if not np.all(var > 0):
            raise SystemExit("the spec adds no noise to this case: d' has no scale")
        t0 = time.perf_counter()
        d2, ang, w, d = m.search(cases[j], int(starts[j]), a[j], a0[j], var)
        residual = a[j] - m.run([m.mirror(cases[j], ang, w, d)], starts[j : j + 1])[0]
        added = float(((a[j] - a0[j]) ** 2).sum())
        f = cases[j]["faults"][0]
        rows.append({
            "case": int(i),
            "dprime": float(np.sqrt(d2)),
            "mismatch_db": float(10 * np.log10(max(float((residual**2).sum()) / added, 1e-30))),
            "width_mm": 1e3 * f["width"],
            "depth_mm": 1e3 * f["depth"],
            "mirror": {"angle_deg": float(ang / DEG) % 360.0, "width_mm": 1e3 * w,
                       "depth_mm": 1e3 * d},
            "seconds": time.perf_counter() - t0,
        })  # fmt: skip
    return rows


def summary(rows: list[dict]) -> dict:
    d = np.array([r["dprime"] for r in rows])
    mm = np.array([r["mismatch_db"] for r in rows])
    return {
        "windows": len(rows),
        "dprime_median": float(np.median(d)),
        "dprime_min": float(d.min()),
        "below_2": int((d < 2).sum()),
        "ideal_observer_errors": float(norm.cdf(-d / 2).sum()),
        "mismatch_db_median": float(np.median(mm)),
        "mismatch_below_minus_10_db": int((mm < -10).sum()),
    }


def plot(out: dict, path: str) -> None:
    """Per subset: each window's d' against its mismatch, misread and correctly read ones."""
    from matplotlib.figure import Figure

    names = list(out["subsets"])
    fig = Figure(figsize=(5.0 * len(names), 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(names)))
    for ax, name in zip(axes, names):
        for (label, group), colour in zip(out["subsets"][name].items(), ("tab:red", "tab:blue")):
            rows = group["rows"]
            ax.plot([max(r["dprime"], 0.1) for r in rows], [r["mismatch_db"] for r in rows],
                    "o", ms=4, alpha=0.7, color=colour, label=f"{label} ({len(rows)})")  # fmt: skip
        ax.axvline(2.0, color="k", ls=":", lw=1)
        ax.text(2.1, 0.02, "d' = 2", transform=ax.get_xaxis_transform(), fontsize="small")
        ax.set_xscale("log")
        ax.set_ylim(top=1.0, bottom=max(-60.0, ax.get_ylim()[0]))
        ax.set(
            title=f"{name}: the closest spall on the other race",
            xlabel="d' (separation in noise units; 0.1: identical)",
            ylabel="mismatch against the spall's energy (dB)",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model")
    ap.add_argument("--dataset")
    ap.add_argument("--subsets", default="S1,S2")
    ap.add_argument("--right", type=int, default=30, help="correctly read windows per subset")
    ap.add_argument("--wrong", type=int, default=None, help="at most this many misread (all)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    ap.add_argument("--plot", default=None, help="d' against the mismatch per window (PNG)")
    ap.add_argument("--replot", default=None, help="draw --plot from a --json of an earlier run")
    args = ap.parse_args()
    if args.replot:
        if not args.plot:
            raise SystemExit("--replot needs --plot")
        with open(args.replot) as f:
            plot(json.load(f), args.plot)
        return

    if not (args.model and args.dataset):
        raise SystemExit("--model and --dataset are needed (or --replot)")
    model = load_model(args.model)
    data = load_dataset(args.dataset)
    spec = parse_spec(data.spec)
    kinds = classify(model, data)
    if kinds is None:
        raise SystemExit("the model has no kind head, or the dataset no kind labels")
    rng = np.random.default_rng(args.seed)
    out: dict = {"model": args.model, "dataset": args.dataset, "subsets": {}}
    for name in args.subsets.split(","):
        sub, sc = data.subsets[name], kinds.subsets[name]
        race = KINDS.index(sub.fault_kind)
        other = KINDS.index(OTHER[sub.fault_kind])
        shows = sc.true_kind == race
        wrong = sub.test[shows & (sc.pred_kind == other)][: args.wrong]
        right = sub.test[shows & (sc.pred_kind == race)]
        right = np.sort(rng.choice(right, size=min(args.right, right.size), replace=False))
        mirrors = Mirrors(spec, name, args.threads)
        groups = {}
        for label, idx in (("read as the other race", wrong), ("read right", right)):
            t0 = time.perf_counter()
            rows = study(mirrors, idx, sub.signals[idx].astype(float))
            groups[label] = {"summary": summary(rows), "rows": rows}
            s = groups[label]["summary"]
            print(
                f"{name} ({sub.fault_kind}), {label}: {s['windows']} windows, "
                f"d' median {s['dprime_median']:.1f}, least {s['dprime_min']:.1f}, "
                f"{s['below_2']} below 2 (ideal observer: {s['ideal_observer_errors']:.2f} "
                f"errors); mismatch median {s['mismatch_db_median']:.1f} dB, "
                f"{s['mismatch_below_minus_10_db']} below -10 dB "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        out["subsets"][name] = groups
    if args.json:
        with open(args.json, "w") as f:
            f.write(dumps(out)[0] + "\n")
    if args.plot:
        plot(out, args.plot)


if __name__ == "__main__":
    main()
