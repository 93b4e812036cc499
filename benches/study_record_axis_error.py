"""How good the axis error ``antpoint predict`` reports for a whole record is, under shifts.

The model predicts one 20 ms window at a time; ``predict`` reports the median over every window
of the record (half a window apart). Its truth is the median of the windows' own axis errors:
the label each window would have in a dataset (:func:`antpoint.physics.axis.axis_error` of
the orbit in that window), which this study computes from the simulated orbit itself, since a
dataset stores one label per record.

For each shift of ``benches/bench_generalisation.py`` (the ``paper`` spec shifted: another
seed, SNR, a noise floor, speed) it simulates ``--scale`` of the paper's case counts with
records of ``--duration`` seconds and its own seed, adds the noise over the whole record as a
dataset build does, and runs :func:`antpoint.ml.predict.predict_record` on every record. It
prints per shift and subset the R^2 of the windows (every window against its label, the
benchmark's figure) and of the records (predict's median against the windows' median), with
the spread of the records' truth: an inner race spall strikes in part of each shaft turn only,
so over a long record the median window of nearly every S1 case is a quiet one, the truths
bunch near the healthy level and R^2 says little there; the RMSE still does.

Several ``--model`` are scored on the same records (simulated once), each with the spec it
was trained on (``--spec``, in the same order; whether a shift lies inside its ranges). With
``--kind-given`` each model with per-kind experts is scored a second time as ``predict
--kind`` scores a record whose fault kind the user knows: each subset with its own kind's
expert (a subset of another kind, or none, as without).

Run: python benches/study_record_axis_error.py --model robust.pt [--spec paper-robust]
     [--model paper.pt --spec paper] [--duration 0.1] [--scale 0.1] [--shifts seed,snr10]
     [--threads 2] [--kind-given]
     [--json out.json] [--markdown out.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from antpoint.dataset import load_spec, scaled, with_seed
from antpoint.dataset.chunk import STATUS_OK, finish_chunk, integrate_chunk, prepare_chunk
from antpoint.jsonsafe import dumps
from antpoint.ml.checkpoint import load_model
from antpoint.ml.evaluate import FLAT_LABELS_ARCSEC, r2, rmse
from antpoint.ml.predict import cut_windows, predict_record
from antpoint.physics.axis import axis_error
from bench_generalisation import shifts

#: The shifted datasets' seeds: apart from the benchmark's and from every training build.
SEED = 20260000
CHUNK = 256


def simulate_subset(spec, name: str, window: int, hop: int, threads: int):
    """Every case's noisy record (cases, samples, channels) and its windows' axis errors
    (cases, windows), the dropped cases left out."""
    n = spec.subset(name).cases
    records, labels = [], []
    for start in range(0, n, CHUNK):
        prepared = prepare_chunk(spec, name, start, min(n, start + CHUNK))
        run = integrate_chunk(prepared, threads)
        done = finish_chunk(run)
        ok = done.status == STATUS_OK
        support = prepared.base["structure"]["support_distance"]
        orbit = run.displacement[ok]
        windows = np.stack([cut_windows(o, window, hop) for o in orbit])
        labels.append(axis_error(windows, support)[2])
        records.append(done.signals[ok])
    return np.concatenate(records), np.concatenate(labels)


def _r2(truth: np.ndarray, predicted: np.ndarray) -> float:
    """R^2, NaN where the labels are flat (as the benchmark's n/a: only the RMSE says
    something there)."""
    return r2(truth, predicted) if truth.std() >= FLAT_LABELS_ARCSEC else float("nan")


def _text(value: float) -> str:
    return "n/a" if np.isnan(value) else f"{value:.3f}"


def score(
    model, records: np.ndarray, labels: np.ndarray, fs: float, kind: str | None = None
) -> dict:
    """R^2 and RMSE of every window and of every record's median (with ``kind``, as
    ``predict --kind`` gives them)."""
    window_pred, record_pred = [], []
    for signal in records:
        p = predict_record(model, signal, fs, allow_extrapolation=True, kind=kind)
        window_pred.append(p.axis_error)
        record_pred.append(float(np.median(p.axis_error)))
    window_pred_a = np.stack(window_pred)
    if window_pred_a.shape != labels.shape:
        raise SystemExit(f"windows: predict cut {window_pred_a.shape}, labels {labels.shape}")
    truth = np.median(labels, axis=1)
    return {
        "records": int(truth.size),
        "window_r2": _r2(labels.ravel(), window_pred_a.ravel()),
        "window_rmse": rmse(labels.ravel(), window_pred_a.ravel()),
        "record_r2": _r2(truth, np.asarray(record_pred)),
        "record_rmse": rmse(truth, np.asarray(record_pred)),
        "record_label_std": float(truth.std()),
    }


def markdown(rows: dict[str, dict]) -> str:
    lines = [
        "| model | shift | inside | subset | records | window R² / RMSE | record R² / RMSE | "
        "record label std |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for text, r in rows.items():
        for model, m in r["models"].items():
            for name, s in m["subsets"].items():
                lines.append(
                    f"| {model} | {text} | {'yes' if m['inside'] else 'no'} | {name} | "
                    f"{s['records']} | {_text(s['window_r2'])} / {s['window_rmse']:.3f}″ | "
                    f"{_text(s['record_r2'])} / {s['record_rmse']:.3f}″ | "
                    f"{s['record_label_std']:.3f}″ |"
                )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", action="append", required=True, help="a checkpoint (repeatable)")
    ap.add_argument("--spec", action="append", help="the spec each model was trained on")
    ap.add_argument("--duration", type=float, default=0.1, help="record length in s")
    ap.add_argument("--scale", type=float, default=0.1, help="of the paper's case counts")
    ap.add_argument("--shifts", default="", help="keys of the shifts (default: every one)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument(
        "--kind-given",
        action="store_true",
        help="also score each model with experts as predict --kind does, given each subset's kind",
    )
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()

    specs = args.spec or ["paper-robust"] * len(args.model)
    if len(specs) != len(args.model):
        raise SystemExit("give one --spec per --model")
    models = {Path(m).stem: (load_model(m), load_spec(s)) for m, s in zip(args.model, specs)}
    first = next(iter(models.values()))[0]
    window = first.spec.window_samples
    hop = window // 2
    for name, (model, _) in models.items():
        if (model.spec.window_samples, model.spec.channels) != (window, first.spec.channels):
            raise SystemExit(f"{name}: another window or channels than the first model")
    wanted = [k for k in args.shifts.split(",") if k]
    rows: dict[str, dict] = {}
    for shift in shifts():
        if wanted and shift.key not in wanted:
            continue
        spec = shift.make(scaled(load_spec("paper"), args.scale))
        spec = dataclasses.replace(spec, duration=args.duration)
        spec = with_seed(spec, SEED + shift.seed_offset)
        if tuple(spec.channels) != tuple(first.spec.channels):
            print(f"{shift.text}: the models read other channels; skipped")
            continue
        start = time.perf_counter()
        runs = [(name, model, trained, False) for name, (model, trained) in models.items()]
        if args.kind_given:
            runs += [
                (f"{name} --kind", model, trained, True)
                for name, (model, trained) in models.items()
                if model.experts is not None
            ]
        scored: dict[str, dict] = {
            name: {"inside": shift.inside(trained), "subsets": {}} for name, _, trained, _ in runs
        }
        for sub in spec.subsets:
            records, labels = simulate_subset(spec, sub.name, window, hop, args.threads)
            for name, model, _, given in runs:
                kind = sub.kind if given and sub.kind in model.experts.experts else None
                scored[name]["subsets"][sub.name] = score(model, records, labels, spec.fs, kind)
        rows[shift.text] = {"key": shift.key, "models": scored}
        print(f"{shift.text}: {time.perf_counter() - start:.0f} s", flush=True)
    table = markdown(rows)
    print(table)
    if args.markdown:
        args.markdown.write_text(table)
    if args.json:
        out = {
            "models": dict(zip(models, args.model)),
            "specs": dict(zip(models, specs)),
            "duration_s": args.duration,
            "scale": args.scale,
            "rows": rows,
        }
        args.json.write_text(dumps(out)[0])  # strict JSON: a flat subset's R² is null


if __name__ == "__main__":
    main()
