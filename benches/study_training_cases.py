"""How the GRU's axis error and fault kind improve with the number of training cases.

It trains the default model (``antpoint train``'s settings, every subset) on a share of a
dataset's training split (``--fractions``, a seeded random part of each subset's, the
validation and calibration parts carved from it as usual), and, with ``--extra``, on that
whole split pooled with other files of the same spec built with other seeds (what ``antpoint
train --dataset a.h5 --dataset b.h5`` does). Every model is scored on the first file's test
split, which none of them trained on: R² and RMSE per subset, the kind's accuracy and its
recall per kind (``antpoint evaluate --json``'s ``classification``).

Build the extra draw with ``antpoint dataset build --spec paper --seed 7 --out paper_s7.h5``.

Run: python benches/study_training_cases.py paper.h5 [--extra paper_s7.h5]
     [--fractions 0.25,0.5,1] [--threads 2] [--seed 0] [--epochs 60] [--json out.json]
     [--markdown out.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from antpoint.jsonsafe import dumps
from antpoint.ml.data import Dataset, load_dataset, load_datasets
from antpoint.ml.evaluate import classification_metrics, classify, evaluate
from antpoint.ml.train import TrainConfig, train


def share_of_training(data: Dataset, fraction: float, seed: int = 0) -> Dataset:
    """``data`` with each subset's training split cut to ``fraction`` of its cases (a seeded
    random choice); the test split untouched."""
    rng = np.random.default_rng(seed)
    subsets = {}
    for name, sub in data.subsets.items():
        n = max(2, round(fraction * sub.train.size))
        keep = np.sort(rng.choice(sub.train, size=n, replace=False))
        subsets[name] = dataclasses.replace(sub, train=keep)
    return dataclasses.replace(data, subsets=subsets)


def score(model, test_data: Dataset, threads: int) -> dict:
    ev = evaluate(model, test_data, baseline=False, threads=threads)
    kinds = classify(model, test_data, ev)
    top, _ = classification_metrics(kinds) if kinds is not None else ({}, {})
    return {
        "subsets": {name: r.metrics() for name, r in ev.subsets.items()},
        "accuracy": top.get("accuracy"),
        "recall": top.get("recall"),
    }


def markdown(rows: list[dict]) -> str:
    names = list(rows[0]["subsets"])
    kinds = list(rows[0]["recall"] or {})
    head = ["training cases", *(f"{n} R² / RMSE" for n in names), "kind accuracy",
            *(f"recall {k}" for k in kinds), "epochs", "time"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        cells = [f"{row['label']} ({row['cases']:,})"]
        cells += [f"{m['r2']:.4f} / {m['rmse_arcsec']:.4f}″" for m in row["subsets"].values()]
        cells.append(f"{100 * row['accuracy']:.2f} %" if row["accuracy"] is not None else "-")
        cells += [f"{100 * row['recall'][k]:.2f} %" for k in kinds]
        cells += [str(row["epochs"]), f"{row['seconds']:.0f} s"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", help="the dataset whose test split scores every model")
    ap.add_argument("--extra", action="append", default=[], help="another draw of its spec")
    ap.add_argument("--fractions", default="0.25,0.5,1")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0, help="the weights' seed of every training")
    ap.add_argument("--epochs", type=int, default=TrainConfig.epochs)
    ap.add_argument("--json", default=None)
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args()

    base = load_dataset(args.dataset)
    runs = [(f"{float(f):g} of the split", share_of_training(base, float(f)))
            for f in args.fractions.split(",")]  # fmt: skip
    if args.extra:
        pooled = load_datasets([args.dataset, *args.extra])
        runs.append((f"the split + {len(args.extra)} more draw(s)", pooled))
    rows = []
    for label, data in runs:
        cases = sum(s.train.size for s in data.subsets.values())
        t0 = time.perf_counter()
        config = TrainConfig(seed=args.seed, threads=args.threads, epochs=args.epochs)
        model = train(data, config)
        seconds = time.perf_counter() - t0
        row = {
            "label": label,
            "cases": cases,
            "seconds": seconds,
            "epochs": len(model.history.get("val_loss", [])),
            **score(model, base, args.threads),
        }
        rows.append(row)
        recall = ", ".join(f"{k} {100 * v:.2f} %" for k, v in (row["recall"] or {}).items())
        r2 = ", ".join(f"{n} {m['r2']:.4f}" for n, m in row["subsets"].items())
        print(f"{label}: {cases} cases, {seconds:.0f} s; R² {r2}; recall {recall}", flush=True)
    table = markdown(rows)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table + "\n")
    if args.json:
        with open(args.json, "w") as f:
            text, _ = dumps({"dataset": args.dataset, "extra": args.extra, "rows": rows})
            f.write(text + "\n")


if __name__ == "__main__":
    main()
