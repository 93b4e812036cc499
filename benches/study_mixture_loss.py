"""Where a model with experts loses R^2 on a dataset: the experts themselves, or the kind that
mixes them.

A model trained with ``--experts`` predicts the mixture p_none * pooled + sum p_k * expert_k
(antpoint.ml.experts). For each fault subset of a dataset this study gives the R^2 of

* the mixture, as ``predict`` and the benchmark score it;
* the pooled network alone;
* the subset's own expert alone (the kind given, as ``predict --kind`` runs it): what the model
  would score if its kind head always read the subset's kind;

and splits the mixture's lost R^2, 1 - R^2 = (sum of squared errors) / (total sum of squares),
by the kind each case shows (its kind label, docs/learning.md "The fault's kind") and the kind
the head reads (its most probable): the cells add up to 1 - R^2, so each says what that
confusion, or the reading of the right kind, costs. By default every case is scored, as
``bench_generalisation.py`` scores a shifted dataset; ``--test-split`` scores the test split.

Run: python benches/study_mixture_loss.py --model robust.pt shift_snr10.h5 [--subset S2]
     [--model other.pt ...] [--test-split] [--json out.json] [--markdown out.md]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from antpoint.ml.data import Subset, load_dataset
from antpoint.ml.evaluate import r2
from antpoint.ml.inputs import build_inputs
from antpoint.ml.kinds import KIND_HEAD, KINDS, has_kind_labels, kind_labels, softmax
from antpoint.ml.predictor import REGRESSION_HEAD, predict_with_heads
from bench_generalisation import scored_cases

#: The name of a case whose kind its label leaves open (between the kind rule's bounds).
UNCLEAR = "unclear"


def _kind_name(index: int) -> str:
    return KINDS[index] if index >= 0 else UNCLEAR


def loss_by_kind(
    y: np.ndarray, predicted: np.ndarray, shown: np.ndarray, read: np.ndarray
) -> list[dict]:
    """The cells of 1 - R^2 = SS_res / SS_tot, one per (kind shown, kind read) pair that occurs:
    its cases, its share of 1 - R^2, its RMSE and its mean label (arcsec). ``shown`` and
    ``read`` are kind indices (-1 where the label leaves the kind open)."""
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    error = (predicted - y) ** 2
    cells = []
    for s in np.unique(shown):
        for r in np.unique(read):
            m = (shown == s) & (read == r)
            if not m.any():
                continue
            cells.append(
                {
                    "shown": _kind_name(int(s)),
                    "read": _kind_name(int(r)),
                    "n": int(m.sum()),
                    "share": float(error[m].sum() / ss_tot) if ss_tot > 0 else float("nan"),
                    "rmse_arcsec": float(np.sqrt(error[m].mean())),
                    "label_mean_arcsec": float(y[m].mean()),
                }
            )
    return cells


def subset_study(model, sub: Subset, everything: bool = True) -> dict:
    """The R^2 of the mixture, the pooled network and the subset's expert on one subset, and
    the mixture's lost R^2 by kind shown and read (:func:`loss_by_kind`)."""
    idx = scored_cases(sub, everything)
    x = sub.signals[idx]
    y = sub.labels[idx, 0]
    inputs = build_inputs(x, model.spec)
    mixture, raw = predict_with_heads(model, inputs, windows=x)
    pooled = model.norm.unscale_targets(raw[REGRESSION_HEAD])[:, 0]
    experts = model.experts
    own = None
    if experts is not None and sub.fault_kind in experts.experts:
        own = r2(y, experts.given(sub.fault_kind, inputs, x)[:, 0])
    shown = kind_labels(sub.fault_kind, sub.all_labels, model.fault_heads.rule)[idx]
    read = np.argmax(softmax(raw[KIND_HEAD]), axis=1)
    return {
        "n": int(y.size),
        "r2_mixture": r2(y, mixture[:, 0]),
        "r2_pooled": r2(y, pooled),
        "r2_own_expert": own,
        "cells": loss_by_kind(y, mixture[:, 0], shown, read),
    }


def table(name: str, subset: str, result: dict) -> str:
    own = result["r2_own_expert"]
    lines = [
        f"{name}, {subset} ({result['n']} cases): R² mixture {result['r2_mixture']:.4f}, "
        f"pooled alone {result['r2_pooled']:.4f}, "
        + (f"its expert alone {own:.4f}" if own is not None else "no expert of its kind"),
        "",
        "| kind shown | kind read | cases | share of 1 - R² | RMSE | mean label |",
        "|---|---|---|---|---|---|",
    ]
    for c in sorted(result["cells"], key=lambda c: -c["share"]):
        lines.append(
            f"| {c['shown']} | {c['read']} | {c['n']} | {c['share']:.4f} | "
            f"{c['rmse_arcsec']:.3f}″ | {c['label_mean_arcsec']:.3f}″ |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--model", action="append", required=True, help="a checkpoint (repeatable)")
    ap.add_argument("--subset", action="append", default=None, help="default: every fault subset")
    ap.add_argument("--test-split", action="store_true", help="score the test split only")
    ap.add_argument("--json", default=None)
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args()

    from antpoint.ml.checkpoint import load_model

    t0 = time.perf_counter()
    results: dict = {}
    texts = []
    for path in args.model:
        model = load_model(path)
        if model.fault_heads is None:
            raise SystemExit(f"{path}: the model has no kind head; nothing to split by")
        data = load_dataset(args.dataset, channels=model.spec.channels)
        names = args.subset or [n for n in data.subsets if n != "S0"]
        unknown = [n for n in names if n not in data.subsets]
        if unknown:
            raise SystemExit(f"{args.dataset}: no subset {', '.join(unknown)}")
        unlabelled = [n for n in names if not has_kind_labels(data.subsets[n].all_labels)]
        if unlabelled:
            raise SystemExit(
                f"{args.dataset}: {', '.join(unlabelled)} lacks the labels the kind rule reads "
                "(built before antpoint stored them): rebuild it"
            )
        results[path] = {}
        for n in names:
            results[path][n] = subset_study(model, data.subsets[n], not args.test_split)
            texts.append(table(Path(path).name, n, results[path][n]))
            print(texts[-1] + "\n", flush=True)
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    if args.markdown:
        Path(args.markdown).write_text("\n\n".join(texts) + "\n")


if __name__ == "__main__":
    main()
