"""How well the kind rule (antpoint.ml.kinds) separates what a record shows: measured on a
dataset file.

1. Spalls: the distribution of ``fault_visibility_db`` per spall subset (the energy the spall
   adds to the clean record against the same record without it): how many cases it leaves
   exactly untouched, how many fall between the rule's bounds.
2. Wear: how often a detector tells a worn record from a healthy one, per wear depth. Healthy
   records are the cases whose record shows nothing of a fault (spall cases with the floor
   visibility, healthy cases); the detector is a gradient-boosting classifier on the same
   ap10-v1 features the GRU reads (5-fold cross-validated, balanced classes), its threshold set
   for 5 % false alarms on the healthy records. The depth where it finds half of the worn
   records and where it finds 95 % are printed beside the rule's bounds.

Run: python benches/study_kind_rule.py DATASET.h5 [--threads 2] [--max-cases 6000]
     [--plot docs/learning_kind_rule.png] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from antpoint.dataset.visibility import FLOOR_DB, LABEL, WEAR_LABEL
from antpoint.ml.data import load_dataset
from antpoint.ml.kinds import SPALL_KINDS, KindRule
from antpoint.signal.features import extract_features

DEPTH_BINS = (0.0, 0.3, 0.6, 0.9, 1.1, 1.4, 1.7, 2.0, 2.3, 2.6, 2.8, 3.1, 3.4, 4.0, 6.0, 20.0)
VIS_BINS = (-200.0, -100.0, -30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 200.0)
FALSE_ALARMS = 0.05


def _features(signals: np.ndarray, fs: float) -> np.ndarray:
    f = extract_features(np.moveaxis(np.asarray(signals, dtype=float), 2, 1), fs)
    return f.reshape(f.shape[0], -1)


def spall_study(data, rule: KindRule) -> dict:
    out = {}
    for name, sub in data.subsets.items():
        if sub.fault_kind not in SPALL_KINDS:
            continue
        v = sub.all_labels[LABEL][np.concatenate([sub.train, sub.test])]
        out[name] = {
            "kind": sub.fault_kind,
            "n": int(v.size),
            "untouched": int(np.sum(v <= FLOOR_DB)),
            "hidden": int(np.sum(v <= rule.spall_hidden_db)),
            "ambiguous": int(np.sum((v > rule.spall_hidden_db) & (v < rule.spall_shows_db))),
            "shows": int(np.sum(v >= rule.spall_shows_db)),
            "histogram_db": {
                "edges": list(VIS_BINS),
                "counts": np.histogram(v, bins=VIS_BINS)[0].tolist(),
            },
            "percentiles_of_touched_db": np.percentile(v[v > FLOOR_DB], [1, 5, 50]).tolist()
            if np.any(v > FLOOR_DB)
            else None,
        }
    return out


def wear_study(data, rule: KindRule, max_cases: int, seed: int = 0) -> dict:
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    rng = np.random.default_rng(seed)
    healthy, worn, depth = [], [], []
    for sub in data.subsets.values():
        idx = np.concatenate([sub.train, sub.test])
        vis, d = sub.all_labels[LABEL][idx], sub.all_labels[WEAR_LABEL][idx]
        clean = (vis <= FLOOR_DB) & (d == 0)
        healthy.append(sub.signals[idx[clean]])
        if sub.fault_kind == "wear":
            worn.append(sub.signals[idx[d > 0]])
            depth.append(d[d > 0])
    h = np.concatenate(healthy)
    w = np.concatenate(worn)
    depth_all = np.concatenate(depth)
    if len(h) > max_cases:
        h = h[rng.choice(len(h), max_cases, replace=False)]
    if len(w) > max_cases:
        keep = rng.choice(len(w), max_cases, replace=False)
        w, depth_all = w[keep], depth_all[keep]
    x = np.concatenate([_features(h, data.fs), _features(w, data.fs)])
    y = np.r_[np.zeros(len(h)), np.ones(len(w))]
    clf = HistGradientBoostingClassifier(max_iter=300, class_weight="balanced", random_state=seed)
    folds = StratifiedKFold(5, shuffle=True, random_state=seed)
    p = cross_val_predict(clf, x, y, cv=folds, method="predict_proba")[:, 1]
    threshold = float(np.quantile(p[: len(h)], 1.0 - FALSE_ALARMS))
    found = p[len(h) :] > threshold
    rows = []
    for lo, hi in zip(DEPTH_BINS[:-1], DEPTH_BINS[1:]):
        m = (depth_all > lo) & (depth_all <= hi)
        if m.any():
            rows.append({"depth_um": [lo, hi], "n": int(m.sum()), "found": float(found[m].mean())})
    centres = np.array([0.5 * sum(r["depth_um"]) for r in rows])
    rates = np.array([r["found"] for r in rows])

    def crossing(level: float) -> float | None:
        above = np.flatnonzero(rates >= level)
        return float(centres[above[0]]) if above.size else None

    return {
        "healthy": int(len(h)),
        "worn": int(len(w)),
        "false_alarms": FALSE_ALARMS,
        "rows": rows,
        "depth_found_half_um": crossing(0.5),
        "depth_found_95_um": crossing(0.95),
        "rule": {"wear_hidden_um": rule.wear_hidden_um, "wear_shows_um": rule.wear_shows_um},
    }


def plot(spalls: dict, wear: dict, rule: KindRule, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    a, b = fig.subplots(1, 2)
    width = 0.8 / max(1, len(spalls))
    labels = [f"{lo:g}..{hi:g}" for lo, hi in zip(VIS_BINS[:-1], VIS_BINS[1:])]
    for k, (name, s) in enumerate(spalls.items()):
        x = np.arange(len(labels)) + (k - (len(spalls) - 1) / 2) * width
        a.bar(x, s["histogram_db"]["counts"], width, label=f"{name} ({s['kind']})")
    a.set_yscale("symlog", linthresh=10)
    a.set_xticks(np.arange(len(labels)), labels, rotation=60, fontsize="small")
    a.set(
        title=f"spall visibility (bounds {rule.spall_hidden_db:g} / {rule.spall_shows_db:g} dB)",
        xlabel="fault_visibility_db (the first bin: untouched)",
        ylabel="cases",
    )
    a.legend(fontsize="small")
    rows = wear["rows"]
    c = [0.5 * sum(r["depth_um"]) for r in rows]
    b.plot(c, [r["found"] for r in rows], "o-")
    for x, ls in ((rule.wear_hidden_um, ":"), (rule.wear_shows_um, "--")):
        b.axvline(x, color="k", ls=ls, lw=1)
    b.set_xscale("log")
    b.set(
        title=f"worn records told from healthy ({wear['false_alarms']:.0%} false alarms)",
        xlabel="wear_depth_um (inner + outer raceway)",
        ylabel="share found",
        ylim=(0, 1.02),
    )
    b.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-cases", type=int, default=6000)
    ap.add_argument("--plot", default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    rule = KindRule()
    t0 = time.perf_counter()
    data = load_dataset(args.dataset)
    spalls = spall_study(data, rule)
    for name, s in spalls.items():
        print(
            f"{name} ({s['kind']}): {s['n']} cases, {s['untouched']} untouched, "
            f"{s['hidden']} at or below {rule.spall_hidden_db:g} dB (none), {s['ambiguous']} "
            f"between, {s['shows']} at or above {rule.spall_shows_db:g} dB (shows); touched "
            f"1/5/50 %: {s['percentiles_of_touched_db']}"
        )
    with threadpool_limits(limits=args.threads):
        wear = wear_study(data, rule, args.max_cases)
    print(
        f"wear: {wear['worn']} worn against {wear['healthy']} healthy records, threshold at "
        f"{wear['false_alarms']:.0%} false alarms"
    )
    for r in wear["rows"]:
        lo, hi = r["depth_um"]
        print(f"  depth {lo:5.2f}-{hi:5.2f} um  n {r['n']:5d}  found {r['found']:.3f}")
    print(
        f"  found half from {wear['depth_found_half_um']} um, 95 % from "
        f"{wear['depth_found_95_um']} um (bin centres); rule: none <= {rule.wear_hidden_um} um, "
        f"wear >= {rule.wear_shows_um} um"
    )
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.plot:
        plot(spalls, wear, rule, args.plot)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"spalls": spalls, "wear": wear}, fh, indent=1)


if __name__ == "__main__":
    main()
