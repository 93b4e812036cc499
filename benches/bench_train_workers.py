"""The experts trained beside the main network (train --workers) against in turn: the time of
each, their ratio, and whether the two models are the same to the last bit.

Trains the robust recipe (``--log-rms --stop-on mse --experts``, one torch thread per process)
on the datasets given, once with every network in turn (``--workers 1``) and once with the
workers (default: as many as the cores allow), in one run, and compares every array and every
setting of the two models (the wall-clock seconds aside).

Run: python benches/bench_train_workers.py robust.h5 [robust_s7.h5 ...] [--epochs 60]
     [--workers N] [--features ap10-v2] [--average-epochs 2] [--seed 0] [--json out.json]

The issue's figure is the whole README recipe (``--epochs 60`` on one draw, or three draws for
20 epochs with ``--features ap10-v2 --average-epochs 2``); a few epochs show the ratio sooner.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from antpoint.ml.data import TRAINING_COPIES, load_datasets
from antpoint.ml.experts import EXPERT_KINDS
from antpoint.ml.train import TrainConfig, auto_workers, train, worker_count


def _without_seconds(section):
    if isinstance(section, dict):
        return {k: _without_seconds(v) for k, v in section.items() if k != "seconds"}
    if isinstance(section, list):
        return [_without_seconds(v) for v in section]
    return section


def same_model(a, b) -> bool:
    """Every weight, array, extension, setting and loss of the two models equal (the
    wall-clock times aside)."""
    mine, theirs = a.net.state_dict(), b.net.state_dict()
    weights = list(mine) == list(theirs) and all(
        np.array_equal(w.numpy(), theirs[k].numpy()) for k, w in mine.items()
    )
    arrays = list(a.arrays) == list(b.arrays) and all(
        np.array_equal(v, b.arrays[k]) for k, v in a.arrays.items()
    )
    extensions = _without_seconds(a.extensions) == _without_seconds(b.extensions)
    settings = _without_seconds(a.meta) == _without_seconds(b.meta)
    same_losses = a.history["loss"] == b.history["loss"]
    return weights and arrays and extensions and settings and same_losses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", nargs="+")
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--patience", type=int, default=12)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--features", default="ap10-v1")
    ap.add_argument("--average-epochs", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    data = load_datasets(args.dataset, copies=TRAINING_COPIES)
    base = TrainConfig(
        epochs=args.epochs,
        patience=args.patience,
        seed=args.seed,
        threads=1,
        device="cpu",
        log_rms=True,
        stop_on="mse",
        experts=True,
        features=args.features,
        average_epochs=args.average_epochs,
    )
    workers = args.workers or auto_workers(1, len(EXPERT_KINDS))
    print(
        f"{' + '.join(data.paths)}: {sum(s.train.size for s in data.subsets.values())} training "
        f"cases; {args.epochs} epochs at most, one torch thread per process"
    )
    runs = {}
    for label, n in (("in turn", 1), ("beside", workers)):
        config = dataclasses.replace(base, workers=n)
        start = time.perf_counter()
        model = train(data, config)
        seconds = time.perf_counter() - start
        groups = {k: v["subsets"] for k, v in model.extensions["experts"]["kinds"].items()}
        processes = 1 + worker_count(config, groups)
        runs[label] = {"model": model, "seconds": seconds, "processes": processes}
        epochs = [model.meta["training"]["epochs_run"]] + [
            v["training"]["epochs_run"] for v in model.extensions["experts"]["kinds"].values()
        ]
        print(
            f"{label:>8}: {seconds:7.1f} s with {processes} process(es); epochs "
            f"{' / '.join(map(str, epochs))}"
        )
    ratio = runs["in turn"]["seconds"] / runs["beside"]["seconds"]
    same = same_model(runs["in turn"]["model"], runs["beside"]["model"])
    verdict = "yes" if same else "NO"
    print(f"in turn / beside: {ratio:.2f}; the same model to the last bit: {verdict}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "datasets": list(data.paths),
                    "epochs": args.epochs,
                    "seconds": {k: v["seconds"] for k, v in runs.items()},
                    "processes": {k: v["processes"] for k, v in runs.items()},
                    "ratio": ratio,
                    "same_model": same,
                },
                f,
                indent=2,
            )


if __name__ == "__main__":
    main()
