"""How the fault's kind improves when a record holds more than one window.

The kind head reads one 20 ms window: at 300 r/min a spall strikes about once in it (BPFO
49.5 Hz, BPFI 60.5 Hz), and one impact of an inner race spall in the load zone looks much like
one of an outer race spall there. ``antpoint predict`` reads a whole record: every window
(half a window apart), and the record's kind is the highest mean probability over them
(:func:`antpoint.ml.kinds.record_fault`). This study measures that record-level kind.

For each record length it builds a dataset like ``--spec`` (default ``paper``) with that
``duration``, its own seed and ``--scale`` of the spec's case counts, and runs
:func:`antpoint.ml.predict.predict_record` on every case, as ``antpoint predict`` does. The
truth is the kind the record shows by the model's rule (:mod:`antpoint.ml.kinds`), from the
labels of the build, which are measured over the whole record: a spall the balls strike in
any part of it shows. It prints, per length, the recall per kind, the accuracy over the
records whose kind is clear, and the confusion matrix; a length of one window is the
window-level figure on the same spec.

Run: python benches/study_record_kind.py --model paper.pt [--spec paper]
     [--durations 0.02,0.1,0.5] [--scale 0.1] [--threads 2] [--workdir study_record]
     [--json out.json] [--markdown out.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from antpoint.dataset import load_spec, scaled, with_seed
from antpoint.jsonsafe import dumps
from antpoint.ml.checkpoint import load_model
from antpoint.ml.data import load_dataset
from antpoint.ml.evaluate import recall_and_matrix
from antpoint.ml.kinds import AMBIGUOUS, kind_labels
from antpoint.ml.predict import predict_record
from bench_generalisation import build_once

#: Added to the spec's seed, so that no record was trained on.
SEED_OFFSET = 7_000_000


def build(spec_name: str, duration: float, scale: float, threads: int, workdir: Path) -> Path:
    spec = scaled(load_spec(spec_name), scale)
    spec = with_seed(dataclasses.replace(spec, duration=duration), spec.seed + SEED_OFFSET)
    return build_once(spec, workdir / f"{spec_name}_{duration * 1000:g}ms_s{scale:g}.h5", threads)


def record_kinds(model, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(truth, predicted) kind indices of every case of every subset; truth AMBIGUOUS where the
    record's kind is not clear."""
    data = load_dataset(path, channels=model.spec.channels)
    classes = model.fault_heads.classes
    truth, predicted = [], []
    for sub in data.subsets.values():
        truth.append(kind_labels(sub.fault_kind, sub.all_labels, model.fault_heads.rule))
        for signal in sub.signals:
            p = predict_record(model, signal, data.fs, allow_extrapolation=True)
            predicted.append(classes.index(p.fault["kind"]))
    return np.concatenate(truth), np.asarray(predicted)


def summary(classes, truth, predicted, windows: int) -> dict:
    clear = truth != AMBIGUOUS
    recall, matrix = recall_and_matrix(classes, truth[clear], predicted[clear])
    shown = np.sum(matrix, axis=1)
    return {
        "windows": windows,
        "records": int(truth.size),
        "clear": int(clear.sum()),
        "accuracy": float(np.trace(matrix) / max(clear.sum(), 1)),
        "recall": recall,
        "shown": {c: int(shown[i]) for i, c in enumerate(classes)},
        "confusion_matrix": matrix,
    }


def markdown(classes, rows: dict[str, dict]) -> str:
    head = "| record | windows | records (kind clear) | accuracy | " + " | ".join(
        f"recall {c}" for c in classes
    )
    lines = [head + " |", "|" + "---|" * (4 + len(classes))]
    for length, r in rows.items():
        recalls = " | ".join(
            "-" if r["recall"][c] is None else f"{100 * r['recall'][c]:.1f} % of {r['shown'][c]}"
            for c in classes
        )
        lines.append(
            f"| {length} | {r['windows']} | {r['records']} ({r['clear']}) | "
            f"{100 * r['accuracy']:.1f} % | {recalls} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="a checkpoint with the kind head")
    ap.add_argument("--spec", default="paper")
    ap.add_argument("--durations", default="0.02,0.1,0.5", help="record lengths in s")
    ap.add_argument("--scale", type=float, default=0.1, help="of the spec's case counts")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--workdir", type=Path, default=Path("study_record"))
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()

    model = load_model(args.model)
    if model.fault_heads is None:
        raise SystemExit(f"{args.model}: the model has no kind head")
    classes = model.fault_heads.classes
    args.workdir.mkdir(parents=True, exist_ok=True)
    window = model.spec.window_samples
    rows: dict[str, dict] = {}
    for duration in (float(d) for d in args.durations.split(",")):
        path = build(args.spec, duration, args.scale, args.threads, args.workdir)
        start = time.perf_counter()
        truth, predicted = record_kinds(model, path)
        samples = round(duration * model.spec.fs)
        windows = 1 + (samples - window) // (window // 2)
        rows[f"{duration * 1000:g} ms"] = summary(classes, truth, predicted, windows)
        print(
            f"{duration * 1000:g} ms: {truth.size} records predicted in "
            f"{time.perf_counter() - start:.0f} s",
            flush=True,
        )
    table = markdown(classes, rows)
    print(table)
    if args.markdown:
        args.markdown.write_text(table)
    if args.json:
        out = {"model": str(args.model), "spec": args.spec, "scale": args.scale, "rows": rows}
        args.json.write_text(dumps(out)[0])


if __name__ == "__main__":
    main()
