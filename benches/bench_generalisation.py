"""Generalisation benchmark: train on a spec, evaluate on datasets whose conditions shift.

For each training spec (default ``paper-robust`` and ``paper`` for comparison) the benchmark
builds its dataset at ``--scale``, trains one GRU on all its subsets (kind and width heads
included), fits the gradient-boosting baseline on the same training cases, and scores both on
datasets built like ``paper`` but shifted, each with its own seed (``--shift-scale`` of the
paper's case counts; every case of a shifted dataset is scored, none was trained on):

* ``paper, another seed``: no shift (the reference);
* SNR 40, 30, 10 and 0 dB instead of 20; an absolute accelerometer floor of 50 ug on top of
  20 dB, and alone (no noise relative to the signal, outside every spec);
* shaft speed -30, -25, -20, -10, +10, +20, +25, +30 % of the preset's 300 r/min;
* outer race spalls in the upper half (0-180 deg), outside every training range (S2 only);
* the right bearing's channels read as the left's (the fault stays in the left bearing).

It prints, per training spec and shift, whether the shift lies inside the spec's training
ranges, R^2 and RMSE per subset for the GRU and the baseline, and the kind accuracy (cases
whose kind is clear). Datasets and models are kept in ``--workdir`` and reused when there.

With ``--per-subset`` (the default) it also trains one regression model per fault subset of
each spec (``antpoint train --subset S1 --no-kinds``, the paper's way, and the way to use
antpoint when the fault's kind is known, e.g. from ``antpoint envelope``), fits a baseline on
that subset alone, and scores both on the same subset of every shift: a second table, "the
kind known". The gap between the two tables is what the pooled model pays for not knowing
which fault it looks at (docs/learning.md). A model trained with ``--experts`` (the robust
spec's) holds these same models as its experts, to the last digit (the same settings, seed and
cases), so the second table is also what ``antpoint predict --kind`` gives.

With ``--draws N`` each training spec is built N times, each draw with its own seed
(:func:`draw_seed`), and every model trains on the draws pooled (``antpoint train --dataset
a.h5 --dataset b.h5``): N times the cases of the same conditions. Its own test split is then
every draw's.

Run: python benches/bench_generalisation.py [--train paper-robust,paper] [--scale 0.1]
     [--shift-scale S] [--draws 1] [--epochs 60] [--threads 1] [--build-threads 2]
     [--workdir bench_gen] [--shifts a,b] [--no-per-subset]
     [--features ap10-v2] [--train-seed 0] [--average-epochs 2]
     [--json out.json] [--markdown out.md]

The full-size run (``--scale 1``) builds 68,000 + 32,000 training cases and 17 shifted datasets;
docs/learning.md gives its figures and at which scale each was measured.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from antpoint.dataset import build_dataset, load_spec, scaled, with_seed
from antpoint.dataset.spec import DatasetSpec, spec_to_toml
from antpoint.ml.data import Dataset, Subset, load_dataset, load_datasets, subset_names
from antpoint.ml.evaluate import FLAT_LABELS_ARCSEC, _flat, fit_baseline, r2, rmse
from antpoint.ml.inputs import build_inputs
from antpoint.ml.kinds import KIND_HEAD, has_kind_labels, kind_labels, softmax
from antpoint.ml.predictor import predict_with_heads

#: Training options per spec beyond the defaults, as `antpoint train` takes them
#: (`--log-rms --stop-on mse --experts` for paper-robust: measured better there,
#: docs/learning.md).
TRAIN_OPTIONS: dict[str, dict[str, object]] = {
    "paper-robust": {"log_rms": True, "stop_on": "mse", "experts": True}
}

PRESET_RPM = 300.0
FLOOR_G = 5e-5
SHIFT_SEED = 20250000
RIGHT = ("right_outer_x", "right_outer_y", "right_pedestal_y")
#: Added to a training spec's seed once per draw after its first (``--draws``): far from the
#: shifts' seeds and from the other studies' (study_record_kind adds 7,000,000).
DRAW_SEED_OFFSET = 9_000_000


def draw_seed(spec: DatasetSpec, draw: int) -> int:
    """The seed of draw ``draw`` (0: the spec's own) of a training spec."""
    return spec.seed + DRAW_SEED_OFFSET * draw


def training_draws(spec: DatasetSpec, name: str, scale: float, draws: int, work: Path,
                   threads: int) -> list[Path]:  # fmt: skip
    """The training spec's dataset files, one per draw, built into ``work`` unless there."""
    paths = [build_once(spec, work / f"train_{name}_s{scale:g}.h5", threads)]
    for draw in range(1, draws):
        again = with_seed(spec, draw_seed(spec, draw))
        paths.append(build_once(again, work / f"train_{name}_s{scale:g}_draw{draw}.h5", threads))
    return paths


@dataclass(frozen=True)
class Shift:
    key: str
    text: str
    make: Callable[[DatasetSpec], DatasetSpec]
    #: Whether a training spec covers the shift.
    inside: Callable[[DatasetSpec], bool]
    #: Added to the shift seed: fixed per shift, so that adding a shift rebuilds no other.
    seed_offset: int


def _range(spec: DatasetSpec, key: str, default: float | None) -> tuple[float, float] | None:
    if key in spec.random:
        return spec.random[key]
    value = getattr(spec, key, None) if key.startswith("noise") else default
    return None if value is None else (value, value)


def _covers(spec: DatasetSpec, key: str, value: float, default: float | None = None) -> bool:
    r = _range(spec, key, default)
    if r is None:
        return value == 0.0
    return r[0] - 1e-9 <= value <= r[1] + 1e-9


def _speed(rpm: float) -> Callable[[DatasetSpec], DatasetSpec]:
    def make(s: DatasetSpec) -> DatasetSpec:
        return dataclasses.replace(s, random={**s.random, "operation.speed_rpm": (rpm, rpm)})

    return make


def _snr(db: float) -> Callable[[DatasetSpec], DatasetSpec]:
    return lambda s: dataclasses.replace(s, noise_snr_db=db)


def _upper_half(s: DatasetSpec) -> DatasetSpec:
    s2 = s.subset("S2")
    ranges = {**s2.ranges, "defect_angle_deg": (0.0, 180.0)}
    return dataclasses.replace(s, subsets=(dataclasses.replace(s2, ranges=ranges),))


def _speed_shift(pct: int, seed_offset: int) -> Shift:
    rpm = PRESET_RPM * (1 + pct / 100)
    return Shift(
        f"speed{pct:+d}",
        f"speed {pct:+d} % ({rpm:g} r/min)",
        _speed(rpm),
        lambda t: _covers(t, "operation.speed_rpm", rpm, PRESET_RPM) and _inside_paper(t),
        seed_offset,
    )


def shifts() -> list[Shift]:
    snr = [
        Shift(
            f"snr{db:g}",
            f"SNR {db:g} dB",
            _snr(db),
            lambda t, db=db: _covers(t, "noise_snr_db", db) and _covers(t, "noise_floor_g", 0),
            k,
        )
        for k, db in ((15, 40.0), (1, 30.0), (2, 10.0), (3, 0.0))
    ]
    # Offsets 5-10 were the +-10/20/30 % speeds before the +-25 % ones (13, 14) came in.
    speed = [
        _speed_shift(pct, k)
        for k, pct in (
            (5, -30),
            (13, -25),
            (6, -20),
            (7, -10),
            (8, 10),
            (9, 20),
            (14, 25),
            (10, 30),
        )
    ]
    return [
        Shift("seed", "paper, another seed", lambda s: s, lambda t: _inside_paper(t), 0),
        *snr,
        Shift(
            "floor",
            f"SNR 20 dB + floor {FLOOR_G * 1e6:g} ug",
            lambda s: dataclasses.replace(s, noise_floor_g=FLOOR_G),
            lambda t: _covers(t, "noise_snr_db", 20.0) and _covers(t, "noise_floor_g", FLOOR_G),
            4,
        ),
        # A real accelerometer's noise is its floor: it does not grow with the vibration. No
        # spec here draws a record without relative noise, so this one is outside them all.
        Shift(
            "floor-only",
            f"floor {FLOOR_G * 1e6:g} ug, no relative noise",
            lambda s: dataclasses.replace(s, noise_snr_db=None, noise_floor_g=FLOOR_G),
            lambda t: False,
            16,
        ),
        *speed,
        Shift("upper", "outer spall at 0-180 deg (S2)", _upper_half, lambda t: False, 11),
        Shift(
            "right",
            "the right bearing's channels",
            lambda s: dataclasses.replace(s, channels=RIGHT),
            lambda t: False,
            12,
        ),
    ]


def _inside_paper(t: DatasetSpec) -> bool:
    """The paper spec's own conditions (20 dB, no floor, 300 r/min) lie in t's ranges."""
    return (
        _covers(t, "noise_snr_db", 20.0)
        and _covers(t, "noise_floor_g", 0.0)
        and _covers(t, "operation.speed_rpm", PRESET_RPM, PRESET_RPM)
    )


def spec_digest(spec: DatasetSpec) -> str:
    """A short fingerprint of a spec. A model's file name carries its training spec's, so that
    a changed spec trains a new model instead of reusing the old one from --workdir."""
    return hashlib.sha256(spec_to_toml(spec).encode()).hexdigest()[:10]


def build_once(spec: DatasetSpec, path: Path, threads: int) -> Path:
    """The dataset at ``path``, built there first unless it exists (the --workdir reuse).

    A file there built from another spec (a built-in spec changed since) or by another
    antpoint is refused rather than scored as if it were this one."""
    if path.exists():
        import h5py

        from antpoint.dataset.build import check_same_spec
        from antpoint.errors import DatasetError

        try:
            with h5py.File(path, "r") as f:
                check_same_spec(f, path, spec)
        except DatasetError as exc:
            raise SystemExit(f"--workdir holds a dataset this run cannot reuse: {exc}") from None
        return path
    t0 = time.perf_counter()
    build_dataset(spec, path, threads=threads)
    print(f"  built {path.name}: {spec.total_cases} cases in {time.perf_counter() - t0:.0f} s")
    return path


def _scores(y: np.ndarray, gru: np.ndarray, base: np.ndarray | None) -> dict:
    return {
        "n": int(y.size),
        "label_std_arcsec": float(np.std(y)) if y.size else None,
        "gru": {"r2": r2(y, gru), "rmse_arcsec": rmse(y, gru)},
        "baseline": None if base is None else {"r2": r2(y, base), "rmse_arcsec": rmse(y, base)},
    }


def scored_cases(sub: Subset, everything: bool) -> np.ndarray:
    """The cases a subset is scored on: every ok case (a shifted dataset, which no model
    trained on) or the test split, in case order."""
    return np.sort(np.concatenate([sub.train, sub.test])) if everything else sub.test


def score(model, baseline, data: Dataset, everything: bool) -> dict:
    """R^2 and RMSE per subset (every ok case, or the test split), and the kind accuracy; of
    the GRU alone where ``baseline`` is None."""
    out: dict = {"subsets": {}}
    true_k, pred_k = [], []
    heads = getattr(model, "fault_heads", None)
    for name, sub in data.subsets.items():
        idx = scored_cases(sub, everything)
        x = sub.signals[idx]
        y = sub.labels[idx, 0]
        inputs = build_inputs(x, model.spec)
        predicted, raw = predict_with_heads(model, inputs, windows=x)
        base = None if baseline is None else baseline.predict(_flat(model, x, inputs))
        out["subsets"][name] = _scores(y, predicted[:, 0], base)
        if heads is not None and has_kind_labels(sub.all_labels):
            k = kind_labels(sub.fault_kind, sub.all_labels, heads.rule)[idx]
            p = np.argmax(softmax(raw[KIND_HEAD]), axis=1)
            true_k.append(k)
            pred_k.append(p)
    if true_k:
        t, p = np.concatenate(true_k), np.concatenate(pred_k)
        m = t >= 0
        out["kind_accuracy"] = float(np.mean(t[m] == p[m])) if m.any() else None
        out["kind_n"] = int(m.sum())
    return out


def _workers(args: argparse.Namespace, experts: bool) -> int:
    """``--workers`` for a spec's training: the experts beside the main network (the same
    weights either way, so the checkpoint's name does not say)."""
    from antpoint.ml.experts import EXPERT_KINDS
    from antpoint.ml.train import auto_workers

    if not experts:
        return 1
    return args.workers or auto_workers(args.threads, len(EXPERT_KINDS))


def _train_or_load(data: Dataset, path: Path, config) -> tuple:
    """The checkpoint at ``path`` (trained on ``data`` with ``config`` when absent), loaded as
    a user would load it (the numpy checkpoint), and its training seconds."""
    from antpoint.ml.checkpoint import load_model, save_model
    from antpoint.ml.train import train

    if path.exists():
        model = load_model(path)
        return model, float(sum(model.history.get("seconds", [])))

    def epoch_line(r) -> None:
        # A line per epoch: the full-size run trains for a quarter of an hour or more.
        print(f"  training: epoch {r.epoch}/{r.epochs}  val_loss {r.val_loss:.3e}  "
              f"{r.seconds:.1f} s{'  best' if r.best else ''}", flush=True)  # fmt: skip

    def stage_line(what: str) -> None:
        print(f"  training: {what}", flush=True)

    print(f"  training {path.name}", flush=True)
    t0 = time.perf_counter()
    save_model(train(data, config, on_epoch=epoch_line, on_stage=stage_line), path)
    return load_model(path), time.perf_counter() - t0


def per_subset(
    name: str,
    data_paths: list[Path],
    stem: str,
    config,
    chosen: list[Shift],
    shifted: dict[str, Path],
    work: Path,
    threads: int,
) -> dict:
    """One model and one baseline per fault subset of a spec, each scored on its own subset of
    the own test split and of every shift: {shift: {subset: scores}} plus training seconds."""
    from threadpoolctl import threadpool_limits

    out: dict = {"train_seconds": {}, "shifts": {"own": {"subsets": {}}}}
    for sh in chosen:
        out["shifts"][sh.key] = {"subsets": {}}
    for sub in [s for s in subset_names(data_paths[0]) if s != "S0"]:
        data = load_datasets(data_paths, subsets=[sub])
        path = work / f"{stem}_{sub}.pt"
        alone = dataclasses.replace(config, kinds=False, experts=False)
        model, seconds = _train_or_load(data, path, alone)
        out["train_seconds"][sub] = seconds
        epochs = len(model.history["loss"])
        print(f"{name} {sub} alone: trained in {seconds:.0f} s ({epochs} epochs)")
        with threadpool_limits(limits=threads):
            s = data.subsets[sub]
            baseline = fit_baseline(_flat(model, s.signals[s.train]), s.labels[s.train, :1])[0]
            out["shifts"]["own"]["subsets"].update(
                score(model, baseline, data, everything=False)["subsets"]
            )
            for sh in chosen:
                if sub not in subset_names(shifted[sh.key]):
                    continue
                d = load_dataset(shifted[sh.key], subsets=[sub])
                d.channels = model.spec.channels  # the right bearing's, read as the model's
                out["shifts"][sh.key]["subsets"].update(
                    score(model, baseline, d, everything=True)["subsets"]
                )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", default="paper-robust,paper")
    ap.add_argument("--scale", type=float, default=0.1)
    ap.add_argument("--shift-scale", type=float, default=None)
    ap.add_argument(
        "--draws", type=int, default=1, help="train on this many draws of each spec, pooled"
    )
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument(
        "--features", default=None, help="train every model on this feature set (ap10-v2)"
    )
    ap.add_argument("--train-seed", type=int, default=0, help="the networks' seed (train --seed)")
    ap.add_argument(
        "--average-epochs",
        type=float,
        default=0.0,
        help="keep the weights' moving average over this many epochs (train --average-epochs)",
    )
    ap.add_argument(
        "--expert-epochs",
        type=int,
        default=None,
        help="the most epochs of each expert (train --expert-epochs; default: --epochs)",
    )
    ap.add_argument(
        "--wear-expert-healthy",
        action="store_true",
        help="the wear expert learns the healthy subset too (train --wear-expert-healthy)",
    )
    ap.add_argument(
        "--no-temper-mix",
        action="store_true",
        help="mix the experts by the kind head's own probabilities (train --no-temper-mix)",
    )
    ap.add_argument(
        "--raw-experts",
        default=None,
        help="kinds whose expert reads the raw window (train --raw-experts, e.g. wear,outer)",
    )
    ap.add_argument(
        "--raw-expert-epochs",
        type=int,
        default=None,
        help="epochs of each raw-window expert (train --raw-expert-epochs)",
    )
    ap.add_argument(
        "--augment-snr",
        default=None,
        help="LO,HI dB: more noise on a share of the fit windows each epoch (train --augment-snr)",
    )
    ap.add_argument(
        "--augment-share",
        type=float,
        default=None,
        help="the share re-noised each epoch (train --augment-share; default 0.25)",
    )
    ap.add_argument("--patience", type=int, default=12)
    ap.add_argument(
        "--threads", type=int, default=1, help="torch and baseline threads (1: fastest here)"
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes training at once with experts (train --workers; the same weights; "
        "default: as many as the cores allow with --threads each)",
    )
    ap.add_argument("--build-threads", type=int, default=2, help="the core's threads")
    ap.add_argument("--workdir", default="bench_gen")
    ap.add_argument("--shifts", default=None, help="comma list of shift keys (default: all)")
    ap.add_argument(
        "--per-subset",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also one model per fault subset (the kind known)",
    )
    ap.add_argument("--json", default=None)
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args()
    if args.draws < 1:
        ap.error("--draws: at least 1")
    shift_scale = args.scale if args.shift_scale is None else args.shift_scale

    import torch
    from threadpoolctl import threadpool_limits

    from antpoint.cli.train import augment_argument
    from antpoint.ml.train import TrainConfig

    torch.set_num_threads(args.threads)
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    chosen = shifts()
    if args.shifts:
        wanted = args.shifts.split(",")
        chosen = [s for s in chosen if s.key in wanted]
    paper = load_spec("paper")
    results: dict = {"scale": args.scale, "shift_scale": shift_scale, "train": {}}
    t_all = time.perf_counter()

    shifted: dict[str, Path] = {}
    for sh in chosen:
        spec = with_seed(scaled(sh.make(paper), shift_scale), SHIFT_SEED + sh.seed_offset)
        path = work / f"shift_{sh.key}_s{shift_scale:g}.h5"
        shifted[sh.key] = build_once(spec, path, args.build_threads)

    for name in args.train.split(","):
        spec = scaled(load_spec(name), args.scale)
        data_paths = training_draws(spec, name, args.scale, args.draws, work, args.build_threads)
        options = dict(TRAIN_OPTIONS.get(name, {}))
        if args.features:
            options["features"] = args.features
        if args.average_epochs:
            options["average_epochs"] = args.average_epochs
        if args.expert_epochs and options.get("experts"):
            options["expert_epochs"] = args.expert_epochs
        if args.wear_expert_healthy and options.get("experts"):
            options["wear_expert_healthy"] = True
        if args.raw_experts and options.get("experts"):
            options["raw_experts"] = tuple(args.raw_experts.split(","))
            if args.raw_expert_epochs:
                options["raw_expert_epochs"] = args.raw_expert_epochs
        if args.augment_snr:
            options["augment_snr"] = args.augment_snr
            if args.augment_share is not None:
                options["augment_share"] = args.augment_share
        if options.get("experts"):
            # Named either way: a checkpoint trained before the temperature has neither tag.
            options["temper_mix"] = not args.no_temper_mix
        tag = "".join(
            f"_{k}-{'+'.join(v) if isinstance(v, tuple) else v}" for k, v in sorted(options.items())
        )
        tag += f"_draws-{args.draws}" if args.draws > 1 else ""
        tag += f"_seed-{args.train_seed}" if args.train_seed else ""
        digest = spec_digest(spec)
        model_path = work / f"model_{name}_s{args.scale:g}_{digest}_e{args.epochs}{tag}.pt"
        data = load_datasets(data_paths)
        config = TrainConfig(
            epochs=args.epochs,
            patience=args.patience,
            seed=args.train_seed,
            threads=args.threads,
            device="cpu",
            workers=_workers(args, bool(options.get("experts"))),
            augment=augment_argument(options.get("augment_snr"), options.get("augment_share")),
            **{k: v for k, v in options.items() if not k.startswith("augment_")},  # type: ignore[arg-type]
        )
        model, seconds = _train_or_load(data, model_path, config)
        print(
            f"{name}: trained in {seconds:.0f} s ({len(model.history['loss'])} epochs)"
            + (f", options {options}" if options else "")
        )
        with threadpool_limits(limits=args.threads):
            x_tr = np.concatenate([_flat(model, s.signals[s.train]) for s in data.subsets.values()])
            y_tr = np.concatenate([s.labels[s.train, 0] for s in data.subsets.values()])
            baseline = fit_baseline(x_tr, y_tr[:, None])[0]
            entry: dict = {
                "train_seconds": seconds,
                "options": options,
                "draws": [str(p) for p in data_paths],
                "shifts": {},
            }
            entry["shifts"]["own"] = {
                "text": f"{name}: its own test split",
                "inside": True,
                **score(model, baseline, data, everything=False),
            }
            for sh in chosen:
                d = load_dataset(shifted[sh.key])
                d.channels = model.spec.channels  # the right bearing's, read as the model's
                d.subsets = {k: v for k, v in d.subsets.items() if k in model.subsets}
                entry["shifts"][sh.key] = {
                    "text": sh.text,
                    "inside": sh.inside(spec),
                    **score(model, baseline, d, everything=True),
                }
        results["train"][name] = entry
        print(table(name, entry))
        if args.per_subset:
            alone = per_subset(
                name, data_paths, model_path.stem, config, chosen, shifted, work, args.threads
            )
            for key, sh in entry["shifts"].items():
                alone["shifts"][key].update(text=sh["text"], inside=sh["inside"])
            entry["per_subset"] = alone
            print(table(name, alone, alone=True))
    results["seconds"] = time.perf_counter() - t_all
    if args.json:
        Path(args.json).write_text(json.dumps(_finite(results), indent=1))
    if args.markdown:
        Path(args.markdown).write_text(
            "\n\n".join(_tables(n, e) for n, e in results["train"].items()) + "\n"
        )


def _finite(x):
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _cell(subset: str, e: dict | None, who: str) -> str:
    if e is None:
        return "-"
    spread = e.get("label_std_arcsec", 0.0 if subset == "S0" else None)
    r2 = "n/a" if spread is not None and spread < FLAT_LABELS_ARCSEC else f"{e[who]['r2']:.3f}"
    return f"{r2} ({e[who]['rmse_arcsec']:.3f})"


def _tables(name: str, entry: dict) -> str:
    tables = [table(name, entry)]
    if "per_subset" in entry:
        tables.append(table(name, entry["per_subset"], alone=True))
    return "\n\n".join(tables)


def table(name: str, entry: dict, alone: bool = False) -> str:
    """A markdown table: R^2 (RMSE in arcsec) of the GRU and the baseline per subset
    (``alone``: one model and one baseline per subset, the kind known; no kind column)."""
    subsets = sorted({s for sh in entry["shifts"].values() for s in sh["subsets"]})
    head = ["shift", "inside"]
    for s in subsets:
        head += [f"{s} GRU R² (RMSE)", f"{s} baseline R² (RMSE)"]
    if not alone:
        head.append("kind accuracy")
    title = f"trained on `{name}`" + (", one model per subset (the kind known)" if alone else "")
    lines = [
        f"{title}:",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for sh in entry["shifts"].values():
        row = [sh["text"], "yes" if sh["inside"] else "no"]
        for s in subsets:
            e = sh["subsets"].get(s)
            for who in ("gru", "baseline"):
                row.append(_cell(s, e, who))
        if not alone:
            acc = sh.get("kind_accuracy")
            row.append("-" if acc is None else f"{acc:.3f}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
