"""Where a pooled model's R^2 goes: not knowing the fault's kind, or not knowing the conditions.

On a dataset (default: a ``paper-robust`` build), the gradient-boosting baseline of
``antpoint evaluate`` is fitted on the ten features per frame of the dataset's channels
(``--log-rms`` as the robust model reads them) and scored on each subset's test split, as:

* one baseline on all subsets pooled (what one model for every record faces);
* the same, told which subset each case comes from (a one-hot input): the fault's kind known;
* one baseline per subset (the kind known, the paper's way);
* one per subset, told the drawn shaft speed; and told every drawn condition (speed,
  unbalance, SNR, noise floor), which no record states (where the dataset draws them).

The first two rows differ only by the subset input, the last three only by the conditions: the
gaps say what each missing piece of knowledge costs. docs/learning.md gives the figures.

Run: python benches/study_kind_ambiguity.py robust.h5 [--threads 2] [--markdown out.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from antpoint.ml.data import Dataset, load_dataset
from antpoint.ml.evaluate import fit_baseline, r2
from antpoint.ml.inputs import InputSpec, build_inputs

CONDITIONS = (
    "operation.speed_rpm",
    "structure.unbalance_eccentricity",
    "noise_snr_db",
    "noise_floor_g",
)


def features(data: Dataset, log_rms: bool) -> dict[str, np.ndarray]:
    """Every case's frame features, flattened: {subset: (cases, frames * inputs)}."""
    spec = InputSpec(
        kind="features",
        fs=data.fs,
        window_samples=data.n_samples,
        channels=data.channels,
        log_rms=log_rms,
    )
    out = {}
    for name, sub in data.subsets.items():
        x = build_inputs(sub.signals, spec)
        out[name] = x.reshape(x.shape[0], -1)
    return out


def _fit_score(xs: dict, data: Dataset, names: list[str], extra) -> dict[str, float]:
    """One baseline fitted on the training splits of ``names`` (features plus ``extra(name,
    sub)`` columns), scored on each one's test split."""

    def part(name: str, which: str) -> tuple[np.ndarray, np.ndarray]:
        sub = data.subsets[name]
        idx = getattr(sub, which)
        x = np.concatenate([xs[name][idx], extra(name, sub)[idx]], axis=1)
        return x, sub.labels[idx, 0]

    train = [part(n, "train") for n in names]
    model = fit_baseline(
        np.concatenate([x for x, _ in train]), np.concatenate([y for _, y in train])[:, None]
    )[0]
    scores = {}
    for n in names:
        x, y = part(n, "test")
        scores[n] = r2(y, model.predict(x))
    return scores


def study(data: Dataset, log_rms: bool = True) -> dict[str, dict[str, float]]:
    """R^2 per fault subset for each row of the study (the module docstring)."""
    xs = features(data, log_rms)
    names = list(data.subsets)
    faults = [n for n in names if n != "S0"]  # a healthy subset's labels are flat: no R^2

    def none(name, sub):
        return np.zeros((sub.labels.shape[0], 0))

    def onehot(name, sub):
        col = np.zeros((sub.labels.shape[0], len(names)))
        col[:, names.index(name)] = 1.0
        return col

    def conditions(keys):
        def extra(name, sub):
            return np.stack([sub.params[k] for k in keys], axis=1)

        return extra

    rows: dict[str, dict[str, float]] = {}
    pooled = _fit_score(xs, data, names, none)
    rows["one baseline on all subsets"] = {n: pooled[n] for n in faults}
    told = _fit_score(xs, data, names, onehot)
    rows["one on all subsets, told the subset"] = {n: told[n] for n in faults}
    per_subset = [("one baseline per subset", none)]
    # Rows that tell the conditions only where the dataset draws them (not `paper`).
    drawn = all(k in data.subsets[n].params for n in faults for k in CONDITIONS)
    if drawn:
        per_subset += [
            ("one per subset, told the speed", conditions(CONDITIONS[:1])),
            ("one per subset, told every drawn condition", conditions(CONDITIONS)),
        ]
    for label, extra in per_subset:
        rows[label] = {n: _fit_score(xs, data, [n], extra)[n] for n in faults}
    return rows


def table(rows: dict[str, dict[str, float]]) -> str:
    subsets = list(next(iter(rows.values())))
    lines = [
        "| baseline | " + " | ".join(f"{s} R²" for s in subsets) + " |",
        "|---|" + "---|" * len(subsets),
    ]
    for label, scores in rows.items():
        lines.append(f"| {label} | " + " | ".join(f"{scores[s]:.3f}" for s in subsets) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--linear-rms", action="store_true", help="the RMS feature as it is")
    ap.add_argument("--threads", type=int, default=2, help="the baseline's threads")
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args()

    from threadpoolctl import threadpool_limits

    t0 = time.perf_counter()
    data = load_dataset(args.dataset)
    with threadpool_limits(limits=args.threads):
        rows = study(data, log_rms=not args.linear_rms)
    text = table(rows)
    print(text)
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")


if __name__ == "__main__":
    main()
