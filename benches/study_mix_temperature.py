"""What the experts' temperature does to the generalisation benchmark's rows, on checkpoints
trained before ``train`` fitted it (or with ``--no-temper-mix``).

``antpoint train --experts`` now fits one temperature for the kind head's probabilities, on the
validation part, after every network has trained (antpoint.ml.temperature,
antpoint.ml.train.temper_mixture). So an older checkpoint given that temperature here holds the
networks and the temperature that ``train`` gives now; only its calibrated intervals, which the
benchmark does not score, would be fitted again. For each checkpoint this study rebuilds the
validation part from the files it was trained on (its header names them), fits the
temperature as training does, and scores its own test split and every shifted dataset of
``bench_generalisation.py`` found in ``--workdir`` the way that benchmark scores them: R² of
each fault subset, the mixture's answer on every case. ``--as-stored`` scores the checkpoint
as it is instead (to check the scoring against the benchmark's JSON).

Run: python benches/study_mix_temperature.py --model a.pt [--model b.pt ...]
     [--workdir bench_gen] [--shift-scale 0.25] [--as-stored] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from antpoint.dataset import load_spec
from antpoint.ml.checkpoint import load_model, read_header
from antpoint.ml.data import load_dataset, load_datasets
from antpoint.ml.train import _pooled, temper_mixture
from bench_generalisation import score, shifts

#: The benchmark's line.
GOAL = 0.95


def tempered_model(path: Path):
    """The checkpoint with the temperature ``train`` fits now, and that fit."""
    header = read_header(path)
    t = header["training"]
    model = load_model(path)
    if model.experts is None:
        raise SystemExit(f"{path}: the model has no experts; nothing is mixed")
    data = load_datasets(header["dataset"]["paths"], channels=model.spec.channels)
    val = _pooled(
        data, "val", t["seed"], t["validation_fraction"], t["calibration_fraction"],
        model.fault_heads.rule,
    )  # fmt: skip
    fit = temper_mixture(model, val)
    del model.__dict__["experts"]  # loaded before the temperature: read it again
    return model, fit, data


def subset_r2(model, data, everything: bool) -> dict[str, float]:
    """R² of the mixture per fault subset: bench_generalisation.score's, without a baseline."""
    scores = score(model, None, data, everything)["subsets"]
    return {name: s["gru"]["r2"] for name, s in scores.items() if name != "S0"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", required=True, help="a checkpoint (repeatable)")
    ap.add_argument("--workdir", default="bench_gen", help="the benchmark's shifted datasets")
    ap.add_argument("--shift-scale", type=float, default=0.25)
    ap.add_argument("--spec", default="paper-robust", help="the spec the models trained on")
    ap.add_argument("--as-stored", action="store_true", help="score the checkpoints as they are")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    spec = load_spec(args.spec)
    work = Path(args.workdir)
    found = [(sh, work / f"shift_{sh.key}_s{args.shift_scale:g}.h5") for sh in shifts()]
    found = [(sh, p) for sh, p in found if p.exists()]
    results: dict = {}
    for path in map(Path, args.model):
        t0 = time.perf_counter()
        if args.as_stored:
            model, fit = load_model(path), None
            data = load_datasets(
                read_header(path)["dataset"]["paths"], channels=model.spec.channels
            )
        else:
            model, fit, data = tempered_model(path)
        rows: dict[str, dict[str, Any]] = {
            "own": {"inside": True, "r2": subset_r2(model, data, everything=False)}
        }
        del data
        for sh, shift_path in found:
            d = load_dataset(shift_path)
            d.channels = model.spec.channels  # the right bearing's, read as the model's
            d.subsets = {k: v for k, v in d.subsets.items() if k in model.subsets}
            rows[sh.key] = {"inside": sh.inside(spec), "r2": subset_r2(model, d, everything=True)}
        # The goal's rows: every shift inside the ranges but SNR 0 dB, whose figure is stated.
        cells = [(k, s, v) for k, r in rows.items() if r["inside"] and k != "snr0"
                 for s, v in r["r2"].items()]  # fmt: skip
        inside = [v for _, _, v in cells]
        lowest = min(cells, key=lambda c: c[2])
        results[str(path)] = {
            "temperature": model.experts.temperature,
            "fit": None if fit is None else fit.to_dict(),
            "rows": rows,
            "reached": sum(v >= GOAL for v in inside),
            "of": len(inside),
        }
        fitted = "" if fit is None else (
            f", fitted on {fit.n} validation windows (log loss {fit.log_loss_before:.4f} -> "
            f"{fit.log_loss_after:.4f})"
        )  # fmt: skip
        print(f"{path.name}: T = {model.experts.temperature:.3f}{fitted}")
        snr0 = " / ".join(f"{v:.3f}" for v in rows.get("snr0", {}).get("r2", {}).values())
        print(f"  R² >= {GOAL} inside: {results[str(path)]['reached']} of {len(inside)}; "
              f"lowest {lowest[2]:.4f} ({lowest[1]} {lowest[0]}); SNR 0 dB {snr0}; "
              f"{time.perf_counter() - t0:.0f} s", flush=True)  # fmt: skip
        for key, r in rows.items():
            print(f"  {key:10s} {'inside ' if r['inside'] else 'outside'} "
                  + "  ".join(f"{s} {v:.4f}" for s, v in r["r2"].items()), flush=True)  # fmt: skip
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
