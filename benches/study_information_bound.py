"""How much of a worn bearing's axis error one window holds: the Cramer-Rao bound, and a fit.

The robust model reads a worn bearing's axis error (S3) from a 20 ms window at SNR 0 dB with
R² 0.71-0.74. Is that all the window holds? The record is the core's deterministic response to
the case's parameters theta (the wear, the cage slip, the cage and unbalance phases, and the
speed and unbalance where they are not known) plus white noise of variance sigma_c^2 per
channel c. For any unbiased estimate of the label g(theta) (the window's total axis error),

    var >= grad g^T J^-1 grad g,   J_ij = sum over samples and channels of
                                          (ds/dtheta_i)(ds/dtheta_j) / sigma_c^2

(the Cramer-Rao bound; Kay, Fundamentals of Statistical Signal Processing I, 1993, eq. 3.31
and 3.33). The derivatives come from the core by central differences, checked against steps
four times as large and as small. Averaged over the windows, the bound gives the highest R² any
unbiased reading of one window can reach: 1 - mean(bound) / var(label). The noise's own power
is left out of J, as if the SNR were not known (it is drawn per case in paper-robust).

Where the information lies: the same bound for an observer who sees only the record below a
frequency (the record projected on those DFT lines; the noise stays white there), and one who
sees only the means of the ten features' 5 ms frames.

The bound is local: it says what a reading can reach once it is near the truth, not how to get
there. So the study also runs a reading that knows the physics and nothing of the truth
(``--fit``): a search over the ball and unbalance phases and the wear for the simulated record
closest to the window (least squares in units of the noise), refined by Levenberg-Marquardt;
its label is the estimate. And, as a check of the bound's regime, the same refinement started
at the truth (``--from-truth``): the fit a search that found the right basin ends in.

Only a wear subset: an inner or outer spall outside the load zone changes the label without
changing the window, so no unbiased reading exists and the bound is infinite, while a reading
that knows the prior does well (the model's S1 at 0 dB: 0.85-0.88). The race mirror study
(study_race_mirror.py) asks the spalls' question instead.

Run: python benches/study_information_bound.py --dataset shift_snr0.h5 [--subset S3]
     [--cases 200] [--fit 40] [--from-truth 20] [--model robust.pt] [--unknown speed,unbalance]
     [--threads 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from scipy.optimize import least_squares

from antpoint.dataset.chunk import (
    base_config,
    case_config,
    case_noise,
    record_samples,
    record_starts,
)
from antpoint.dataset.sampling import case_parameters
from antpoint.dataset.spec import DatasetSpec, spec_from_toml
from antpoint.dataset.visibility import cut_records
from antpoint.jsonsafe import dumps
from antpoint.ml.evaluate import r2, rmse
from antpoint.physics.axis import axis_error
from antpoint.physics.simulate import (
    DOF_NAMES,
    STANDARD_GRAVITY,
    native_case,
    noise_variance,
    simulate_batch,
)

#: Central-difference steps, in each parameter's own unit; the core's fixed RK4 step makes a
#: smaller step resolve its rounding, a larger one the curvature (both checked: ``step_check``).
STEPS = {
    "wear_hours": 20.0,
    "slip": 2e-4,
    "cage_phase_deg": 0.2,
    "cage_phase_right_deg": 0.2,
    "unbalance_phase_deg": 0.2,
    "operation.speed_rpm": 0.01,
    "structure.unbalance_eccentricity": 1e-7,
}
#: Where a parameter stops: a step past it is taken one-sided.
LOWER = {
    "wear_hours": 0.0,
    "slip": 0.0,
    "operation.speed_rpm": 0.0,
    "structure.unbalance_eccentricity": 0.0,
}
#: Where the search starts an unknown unbalance: the middle of paper-robust's draw (m), not the
#: preset's 0.1 mm that a shift of the paper spec holds. An unknown speed starts at the record's
#: own, as ``predict --rpm`` is told it.
UNBALANCE_START = 1.25e-4
#: The conditions an observer may not know, by the name ``--unknown`` takes.
UNKNOWN = {"speed": "operation.speed_rpm", "unbalance": "structure.unbalance_eccentricity"}
#: The observers who see part of the record: below these frequencies (Hz), and the frame means.
CUTOFFS = (500.0, 1000.0, 2500.0)
FRAME, HOP = 50, 25  # the feature frames (antpoint.signal.features)
LABEL = "total_arcsec"


def fisher_bound(
    derivatives: np.ndarray,
    variance: np.ndarray,
    gradient: np.ndarray,
    projector: np.ndarray | None = None,
) -> float:
    """The Cramer-Rao bound on the variance of an unbiased estimate of g(theta).

    ``derivatives`` (k, samples, channels): ds/dtheta_i of the mean record; ``variance``
    (channels,): the white noise's per channel; ``gradient`` (k,): dg/dtheta_i. ``projector``
    (samples, samples): an orthogonal projection, for an observer who sees only that part of
    the record (white noise stays white on it). The parameters are scaled to unit information
    before the pseudo-inverse, so their units do not matter; a direction the record does not
    see at all (zero information) is left out of the inverse and so bounds nothing."""
    d = derivatives / np.sqrt(variance)[None, None, :]
    if projector is not None:
        d = np.einsum("ts,ksc->ktc", projector, d)
    fisher = np.einsum("itc,jtc->ij", d, d)
    info = np.diag(fisher)
    seen = info > 0.0
    if np.any(~seen & (np.abs(gradient) > 0)):
        return float("inf")  # the label moves where the record does not
    scale = np.zeros_like(info)
    scale[seen] = 1.0 / np.sqrt(info[seen])
    normed = fisher * scale[:, None] * scale[None, :]
    g = gradient * scale
    return float(g @ np.linalg.pinv(normed, rcond=1e-10, hermitian=True) @ g)


def lowpass(samples: int, fs: float, cutoff: float) -> np.ndarray:
    """The projection on the record's DFT lines below ``cutoff`` (the mean included)."""
    t = np.arange(samples)
    basis = [np.ones(samples)]
    for k in range(1, samples // 2 + 1):
        if k * fs / samples >= cutoff:
            break
        basis += [np.cos(2 * np.pi * k * t / samples), np.sin(2 * np.pi * k * t / samples)]
    q, _ = np.linalg.qr(np.array(basis).T)
    return q @ q.T


def frame_means(samples: int) -> np.ndarray:
    """The projection on the span of the feature frames' indicators: what their means keep."""
    rows = [
        np.r_[np.zeros(a), np.ones(FRAME), np.zeros(samples - FRAME - a)]
        for a in range(0, samples - FRAME + 1, HOP)
    ]
    q, _ = np.linalg.qr(np.array(rows).T)
    return q @ q.T


@dataclass
class Run:
    """Simulated records of parameter sets of one case."""

    records: np.ndarray  # (n, samples, channels)
    labels: np.ndarray  # (n,)
    variance: np.ndarray  # (n, channels): the noise the case's SNR and floor give


class WearCases:
    """A wear subset's cases, simulated again on the core with their parameters changed."""

    def __init__(self, spec: DatasetSpec, subset: str, threads: int, unknown: tuple[str, ...]):
        self.spec, self.subset, self.threads = spec, spec.subset(subset), threads
        if self.subset.kind != "wear":
            raise SystemExit(
                f"{subset} is a {self.subset.kind} race subset: a spall outside the load zone "
                "moves the label without moving the window, so no unbiased reading exists; the "
                "bound is for a wear subset"
            )
        self.base = base_config(spec)
        self.columns = [DOF_NAMES.index(c) for c in spec.channels]
        self.samples = record_samples(spec)
        self.support = self.base["structure"]["support_distance"]
        self.n_balls = int(self.base["bearing"]["n_balls"])
        self.unknown = tuple(UNKNOWN[u] for u in unknown)

    def parameters(self, indices: np.ndarray) -> tuple[list[dict[str, float]], np.ndarray]:
        """Each case's parameters (the unknown conditions at the spec's values) and start."""
        params = case_parameters(self.spec, self.subset, indices)
        rows = [{k: float(v[i]) for k, v in params.items()} for i in range(len(indices))]
        operation, structure = self.base["operation"], self.base["structure"]
        fixed = {
            "operation.speed_rpm": operation["speed_rpm"],
            "structure.unbalance_eccentricity": structure["unbalance_eccentricity"],
        }
        for row in rows:
            for key in self.unknown:
                row.setdefault(key, float(fixed[key]))
        return rows, record_starts(self.spec, params, len(indices))

    def upper(self, key: str) -> float:
        """Where a free parameter's range ends (the phases have none)."""
        if key == "wear_hours":
            hours = self.subset.ranges.get("wear_hours", 0.0)
            return float(max(hours if np.isscalar(hours) else hours[1], 1.0))
        if key == "slip" and key in self.spec.random:
            return float(self.spec.random[key][1])
        return np.inf

    def free(self, p: dict[str, float]) -> list[str]:
        """The parameters a reading does not know: those the spec draws, and the unknown."""
        return [k for k in STEPS if k in p]

    def run(self, params: list[dict[str, float]], start: int, noise: tuple) -> Run:
        cases = [native_case(case_config(self.base, "wear", p, self.subset)) for p in params]
        r = simulate_batch([], native_cases=cases, threads=self.threads, chunk=len(cases))
        context = r.acceleration[:, :, self.columns].astype(float)
        starts = np.full(len(params), start)
        records = cut_records(context, starts, self.samples)
        labels = axis_error(cut_records(r.displacement, starts, self.samples), self.support)[2]
        return Run(records, np.asarray(labels, float), noise_variance(context, *noise)[:, 0, :])

    def derivatives(
        self, p: dict[str, float], start: int, noise: tuple, scale: float = 1.0
    ) -> tuple[Run, np.ndarray, np.ndarray]:
        """The case's own run, and ds/dtheta and dg/dtheta over its free parameters."""
        keys = self.free(p)
        sets, widths = [p], []
        for k in keys:
            h = STEPS[k] * scale
            down = min(h, p[k] - LOWER.get(k, -np.inf))
            sets += [{**p, k: p[k] + h}, {**p, k: p[k] - down}]
            widths.append(h + down)
        run = self.run(sets, start, noise)
        w = np.array(widths)
        ds = (run.records[1::2] - run.records[2::2]) / w[:, None, None]
        dg = (run.labels[1::2] - run.labels[2::2]) / w
        return run, ds, dg


def bounds_for(cases: WearCases, rows, starts, noises, stored) -> dict:
    """The bound of every window, for every observer, and the step check."""
    ns, fs = cases.samples, cases.spec.fs
    observers = {"the whole record": None}
    observers |= {f"below {c:g} Hz": lowpass(ns, fs, c) for c in CUTOFFS}
    observers["the frame means"] = frame_means(ns)
    out: dict[str, list[float]] = {name: [] for name in observers}
    steps: dict[str, list[float]] = {"x0.25": [], "x4": []}
    labels = []
    for p, start, noise, label in zip(rows, starts, noises, stored):
        run, ds, dg = cases.derivatives(p, int(start), noise)
        if abs(run.labels[0] - label) > 1e-6 * max(1.0, abs(label)):
            raise SystemExit(
                f"case simulated again gives the label {run.labels[0]:.6f}, the dataset "
                f"{label:.6f} (another antpoint build, or --unknown changed a condition?)"
            )
        labels.append(label)
        var = run.variance[0]
        for name, projector in observers.items():
            out[name].append(fisher_bound(ds, var, dg, projector))
        for tag, scale in (("x0.25", 0.25), ("x4", 4.0)):
            _, ds2, dg2 = cases.derivatives(p, int(start), noise, scale)
            steps[tag].append(fisher_bound(ds2, var, dg2))
    spread = float(np.var(labels))

    def summary(values: list[float]) -> dict:
        mean = float(np.mean(values))
        return {"rms_sd_arcsec": float(np.sqrt(mean)), "r2_bound": 1.0 - mean / spread}

    return {
        "windows": len(labels),
        "label_sd_arcsec": float(np.sqrt(spread)),
        "observers": {name: summary(v) for name, v in out.items()},
        "step_check": {tag: summary(v) for tag, v in steps.items()},
    }


def fit(cases: WearCases, y: np.ndarray, p: dict, start: int, noise: tuple, x0=None) -> float:
    """The label of the simulated record closest to the window ``y``, in units of its noise.

    The search knows the physics and the spec's ranges, not the case: the left bearing's ball
    phase (a ball spacing, 0.5 degree apart) and the unbalance phase (30 degrees) at mid wear;
    the ten best with the wear (7 values), the right ball phase (3) and the unbalance +-10
    degrees; then Levenberg-Marquardt from the six best. ``x0`` starts it at given values
    instead (the truth: the check of the bound's regime)."""
    keys = cases.free(p)
    lo = np.array([LOWER.get(k, -np.inf) for k in keys])
    hi = np.array([cases.upper(k) for k in keys])
    sigma = np.sqrt(window_noise(y, *noise))
    if x0 is None and "structure.unbalance_eccentricity" in cases.unknown:
        p = {**p, "structure.unbalance_eccentricity": UNBALANCE_START}

    def at(x: np.ndarray) -> dict[str, float]:
        return {**p, **dict(zip(keys, map(float, x)))}

    def residual(x: np.ndarray) -> np.ndarray:
        return ((y - cases.run([at(x)], start, noise).records[0]) / sigma).ravel()

    def jacobian(x: np.ndarray) -> np.ndarray:
        h = np.array([STEPS[k] for k in keys])
        r = cases.run([at(x)] + [at(x + dx) for dx in np.diag(h)], start, noise).records
        return -((r[1:] - r[0]) / (h[:, None, None] * sigma)).reshape(len(keys), -1).T

    starts = (
        [np.asarray(x0, float)]
        if x0 is not None
        else _grid_starts(cases, y, p, keys, start, noise, sigma)
    )
    best = None
    for x in starts:
        r = least_squares(
            residual,
            np.clip(x, lo + 1e-12, hi - 1e-12),
            jac=jacobian,
            bounds=(lo, hi),
            x_scale="jac",
            max_nfev=40,
        )
        if best is None or r.cost < best.cost:
            best = r
    assert best is not None
    return float(cases.run([at(best.x)], start, noise).labels[0])


def window_noise(y: np.ndarray, snr_db: float | None, floor_g: float | None) -> np.ndarray:
    """(channels,) the noise variance a reading infers from the noisy window ``y`` and the
    SNR and floor it is told: the window's variance is the clean record's plus the noise's."""
    floor = np.full(y.shape[1], ((floor_g or 0.0) * STANDARD_GRAVITY) ** 2)
    if snr_db is None:
        return np.maximum(floor, 1e-300)
    relative = np.maximum(y.var(axis=0) - floor, 0.0) / (1.0 + 10.0 ** (snr_db / 10.0))
    return np.maximum(relative + floor, 1e-300)


def _grid_starts(cases, y, p, keys, start, noise, sigma) -> list[np.ndarray]:
    """The six best starts of the coarse-to-fine grid (:func:`fit`)."""
    ball = 360.0 / cases.n_balls
    wear_hi = cases.upper("wear_hours")

    def chi2(sets: list[dict]) -> np.ndarray:
        r = cases.run(sets, start, noise)
        return (((y[None] - r.records) / sigma) ** 2).sum(axis=(1, 2))

    def grid(**axes: np.ndarray) -> list[dict]:
        present = {k: v for k, v in axes.items() if k in keys}
        mesh = [a.ravel() for a in np.meshgrid(*present.values(), indexing="ij")]
        return [{**p, **dict(zip(present, map(float, m)))} for m in zip(*mesh)]

    mid = {"wear_hours": np.array([wear_hi / 2]), "slip": np.array([0.01])}
    first = grid(
        cage_phase_deg=np.arange(0.0, ball, 0.5),
        unbalance_phase_deg=np.arange(0.0, 360.0, 30.0),
        **mid,
    )
    top = [first[i] for i in np.argsort(chi2(first))[:10]]
    second = []
    for t in top:
        unbalance = t.get("unbalance_phase_deg", 0.0)
        second += grid(
            wear_hours=np.linspace(wear_hi / 15, wear_hi * 13 / 15, 7),
            cage_phase_deg=np.array([t.get("cage_phase_deg", 0.0)]),
            cage_phase_right_deg=np.array([0.0, ball / 3, 2 * ball / 3]),
            unbalance_phase_deg=unbalance + np.array([-10.0, 0.0, 10.0]),
            slip=np.array([0.01]),
        )
    best = [second[i] for i in np.argsort(chi2(second))[:6]]
    return [np.array([s[k] for k in keys]) for s in best]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--subset", default="S3")
    ap.add_argument("--cases", type=int, default=200, help="test windows for the bound")
    ap.add_argument("--fit", type=int, default=0, help="of them, windows the search reads")
    ap.add_argument("--from-truth", type=int, default=0, help="windows refined from the truth")
    ap.add_argument("--model", type=Path, help="a checkpoint to score on the same windows")
    ap.add_argument(
        "--unknown",
        default="speed,unbalance",
        help="conditions the reading does not know: speed, unbalance, or ''",
    )
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    unknown = tuple(u for u in a.unknown.split(",") if u)
    if any(u not in UNKNOWN for u in unknown):
        raise SystemExit(f"--unknown: expected some of {', '.join(UNKNOWN)}, got {a.unknown!r}")

    with h5py.File(a.dataset, "r") as f:
        spec = spec_from_toml(f.attrs["spec"], source=str(a.dataset))
        group = f[a.subset]
        indices = np.sort(group["split"]["test"][()])[: a.cases]
        windows = group["signals"][()][indices].astype(float)
        stored = group["labels"][LABEL][()][indices]
    cases = WearCases(spec, a.subset, a.threads, unknown)
    rows, starts = cases.parameters(indices)
    params = case_parameters(spec, cases.subset, indices)
    noises = [case_noise(spec, params, j) for j in range(len(indices))]

    t0 = time.perf_counter()
    result = {
        "dataset": str(a.dataset),
        "subset": a.subset,
        "unknown": list(unknown),
        "snr_db": spec.noise_snr_db,
        **bounds_for(cases, rows, starts, noises, stored),
    }
    result["bound_seconds"] = time.perf_counter() - t0
    print(
        f"{a.subset} of {a.dataset.name}: {result['windows']} test windows, label sd "
        f'{result["label_sd_arcsec"]:.4f}"; unknown: {", ".join(unknown) or "nothing"}'
    )
    print("| observer | bound: RMS sd | R² bound |\n|---|---|---|")
    for name, s in {
        **result["observers"],
        **{f"steps {k}": v for k, v in result["step_check"].items()},
    }.items():
        print(f'| {name} | {s["rms_sd_arcsec"]:.4f}" | {s["r2_bound"]:.4f} |')

    readings = {}
    for name, n in (("the search", a.fit), ("refined from the truth", a.from_truth)):
        if n <= 0:
            continue
        t0, est = time.perf_counter(), []
        for j in range(min(n, len(indices))):
            x0 = None
            if name != "the search":
                x0 = [rows[j][k] for k in cases.free(rows[j])]
            est.append(fit(cases, windows[j], rows[j], int(starts[j]), noises[j], x0))
            print(
                f'  {name}: window {j + 1} of {n}: {est[-1]:.4f}" (label {stored[j]:.4f}")',
                flush=True,
            )
        readings[name] = _score(np.array(est), stored[: len(est)], time.perf_counter() - t0)
    if a.model is not None:
        from antpoint.ml.checkpoint import load_model

        predictor = load_model(a.model)
        pred = predictor.predict_windows(windows)[:, predictor.target_index(LABEL)]
        readings[f"the model {a.model.name}"] = _score(pred, stored, 0.0)
        n_fit = max(a.fit, a.from_truth)
        if n_fit:
            readings[f"the model, the search's {min(n_fit, len(stored))} windows"] = _score(
                pred[:n_fit], stored[:n_fit], 0.0
            )
    result["readings"] = readings
    for name, s in readings.items():
        print(f'{name}: {s["windows"]} windows, RMSE {s["rmse_arcsec"]:.4f}", R² {s["r2"]:.4f}')
    if a.json:
        a.json.write_text(dumps(result, indent=1)[0] + "\n")


def _score(estimate: np.ndarray, label: np.ndarray, seconds: float) -> dict:
    # R² is NaN (null in the JSON) for one window: no spread to explain.
    return {"windows": len(label), "rmse_arcsec": rmse(label, estimate),
            "r2": r2(label, estimate), "seconds": seconds}  # fmt: skip


if __name__ == "__main__":
    main()
