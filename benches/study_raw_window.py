"""Whether a network on the raw window reads a fault's axis error better than the GRU's expert.

study_information_bound.py finds that a worn bearing's 20 ms window at SNR 0 dB holds its axis
error to 0.02″ (R² 0.994 for an ideal reading, 0.958 for a physics search), where the GRU
reads 0.14″; and that the information lies in the waveform between 200 Hz and 2.5 kHz, which
the ten features per 5 ms frame keep little of (their frame means alone: R² 0.55). This study
asks whether a network that sees the samples does better, with the kind given: one subset's
windows, as each of the GRU's experts (``train --experts``) learns them.

The network is the product's raw-window expert (antpoint.ml.raw_expert, ``train --raw-experts``:
the race network's four convolutions over the window's samples, each channel's mean removed and
divided by the window's RMS, pooled by mean and maximum, with what that normalisation removes
given back to its head), trained as ``train`` trains it (antpoint.ml.raw_expert_training) for
``--epochs`` epochs, early-stopped on a tenth of the windows held out at random. It learns from
the training split of each ``--train`` file (wear: the wear subset and the healthy one, as
``--wear-expert-healthy`` does), and is scored, beside the checkpoint's expert for the same
kind and its mixture, on every case of the subset in each shifted dataset of the
generalisation benchmark's ``--workdir``.

``--mixture`` then asks what the benchmark's rows would be with the raw networks as the
experts of their kinds: the checkpoint's own mixture (antpoint.ml.experts) with each raw
network in its kind's expert's place, scored per subset on every shift and on the training
files' own test split, as bench_generalisation.py scores them. (The figures of
docs/learning.md's first raw-window tables were measured before ``train`` had raw experts,
with this study's own copy of the network, whose cosine stepped per batch: commit e8deb8b.)

Run: python benches/study_raw_window.py --train train.h5 [--train draw1.h5 ...]
     --model robust.pt --workdir DIR [--shift-scale 0.25] [--subsets S3,S2,S1]
     [--epochs 20] [--threads 2] [--seed 0] [--mixture] [--json out.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from antpoint.jsonsafe import dumps
from antpoint.ml.data import load_dataset
from antpoint.ml.evaluate import r2, rmse
from antpoint.ml.raw_expert import RawExpert
from antpoint.ml.raw_expert_training import RawExpertConfig, fit_raw_expert
from bench_generalisation import scored_cases

LABEL = "total_arcsec"
#: The subsets a kind's expert learns from, as ``train --experts --wear-expert-healthy``.
LEARNS_FROM = {"S1": ("S1",), "S2": ("S2",), "S3": ("S0", "S3")}
KIND = {"S1": "inner", "S2": "outer", "S3": "wear"}
#: The shifts scored, by the generalisation benchmark's keys (its file names).
SHIFTS = ("seed", "snr40", "snr30", "snr10", "snr0", "floor", "floor-only", "speed-25",
          "speed-20", "speed-10", "speed+10", "speed+20", "speed+25")  # fmt: skip


def windows_of(path: Path, subsets: tuple[str, ...], part: str | None) -> tuple:
    """The windows and labels of ``subsets`` of a dataset file: one split part (``train``,
    ``test``), or every ok case (None), as bench_generalisation.py scores a shifted dataset."""
    data = load_dataset(path)
    chosen = [data.subsets[name] for name in subsets if name in data.subsets]
    if not chosen:
        raise SystemExit(f"{path}: none of {', '.join(subsets)} in it")
    picked = [
        scored_cases(s, everything=True) if part is None else getattr(s, part) for s in chosen
    ]
    return (
        np.concatenate([s.signals[i] for s, i in zip(chosen, picked)]),
        np.concatenate([s.labels[i, 0] for s, i in zip(chosen, picked)]),
    )


def train(x: np.ndarray, y: np.ndarray, epochs: int, seed: int, log=print) -> RawExpert:
    """A raw-window expert learnt from windows ``x`` and labels ``y`` (a tenth held out)."""
    order = np.random.default_rng(seed).permutation(len(y))
    held, fit = order[: max(1, len(y) // 10)], order[max(1, len(y) // 10) :]

    def report(r) -> None:
        log(f"  epoch {r.epoch}: held-out MSE {r.val_loss:.4f} (standardised; {r.seconds:.0f} s)")

    expert, _, _ = fit_raw_expert(
        (x[fit], y[fit, None]),
        (x[held], y[held, None]),
        RawExpertConfig(epochs=epochs, seed=seed),
        "raw",
        on_epoch=report,
    )
    return expert


def scores(predicted: np.ndarray, y: np.ndarray) -> dict:
    return {"r2": r2(y, predicted), "rmse": rmse(y, predicted)}


def with_raw_experts(model, raw: dict[str, RawExpert]):
    """A copy of the checkpoint ``model`` whose experts of the kinds in ``raw`` are those
    networks: its own mixture (antpoint.ml.experts) then weighs them as it weighs its own."""
    swapped = dataclasses.replace(model)
    swapped.experts = dataclasses.replace(model.experts, experts={**model.experts.experts, **raw})
    return swapped


def mixture_rows(model, readers: dict[str, RawExpert], a: argparse.Namespace) -> dict:
    """Each shift's (and the training files' own test split's) R² per fault subset, of the
    model's mixture as it is and with the raw networks in place of their kinds' experts."""
    sources = {"own": [(p, "test") for p in a.train]}
    for key in SHIFTS:
        path = a.workdir / f"shift_{key}_s{a.shift_scale:g}.h5"
        if path.exists():
            sources[key] = [(path, None)]
    rows: dict = {}
    target = model.target_index(LABEL)
    swapped = with_raw_experts(model, {KIND[k]: r for k, r in readers.items()})
    print("\n| shift | " + " | ".join(f"{s} now | {s} raw" for s in KIND) + " |")
    print("|---|" + "---|---|" * len(KIND))
    for key, files in sources.items():
        row = {}
        for name in KIND:
            parts = [windows_of(path, (name,), part) for path, part in files]
            x, y = np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts])
            now = model.predict_windows(x)[:, target]
            raw = swapped.predict_windows(x)[:, target]
            row[name] = {"now": scores(now, y), "raw": scores(raw, y), "cases": len(y)}
        rows[key] = row
        cells = [f"{row[s]['now']['r2']:.4f} | {row[s]['raw']['r2']:.4f}" for s in KIND]
        print(f"| {key} | " + " | ".join(cells) + " |", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--train", action="append", type=Path, required=True)
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--shift-scale", type=float, default=0.25)
    ap.add_argument("--subsets", default="S3,S2,S1")
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path)
    ap.add_argument(
        "--mixture",
        action="store_true",
        help="also score the model's mixture with the raw networks in place of their experts",
    )
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    subsets = [s for s in a.subsets.split(",") if s]
    if any(s not in KIND for s in subsets):
        raise SystemExit(f"--subsets: expected some of {', '.join(KIND)}, got {a.subsets!r}")

    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.inputs import build_inputs

    model = load_model(a.model)
    if model.experts is None:
        raise SystemExit(f"{a.model}: a model with experts (train --experts) is compared")
    target = model.target_index(LABEL)
    result: dict = {"model": str(a.model), "train": [str(p) for p in a.train], "subsets": {}}
    readers: dict[str, RawExpert] = {}
    for name in subsets:
        parts = [windows_of(p, LEARNS_FROM[name], "train") for p in a.train]
        x = np.concatenate([p[0] for p in parts])
        y = np.concatenate([p[1] for p in parts])
        print(f"{name} ({KIND[name]}): the raw network learns from {len(y)} windows", flush=True)
        t0 = time.perf_counter()
        reader = train(x, y, a.epochs, a.seed, log=lambda m: print(m, flush=True))
        rows = {"train_seconds": time.perf_counter() - t0, "windows": len(y), "shifts": {}}
        print("| shift | raw network R² (RMSE) | GRU expert, kind given | the mixture |")
        print("|---|---|---|---|")
        for key in SHIFTS:
            path = a.workdir / f"shift_{key}_s{a.shift_scale:g}.h5"
            if not path.exists():
                continue
            xs, ys = windows_of(path, (name,), None)
            given = model.experts.given(KIND[name], build_inputs(xs, model.spec))[:, target]
            row = {
                "raw": scores(reader.read(xs)[:, 0], ys),
                "expert": scores(given, ys),
                "mixture": scores(model.predict_windows(xs)[:, target], ys),
                "cases": len(ys),
            }
            rows["shifts"][key] = row
            print(f"| {key} | " + " | ".join(f"{row[k]['r2']:.4f} ({row[k]['rmse']:.4f}\")"
                                             for k in ("raw", "expert", "mixture")) + " |",
                  flush=True)  # fmt: skip
        result["subsets"][name] = rows
        readers[name] = reader
    if a.mixture:
        result["mixture"] = mixture_rows(model, readers, a)
    if a.json:
        a.json.write_text(dumps(result, indent=1)[0] + "\n")


if __name__ == "__main__":
    main()
