"""Measure the out-of-distribution rates of a model: how many records of each kind it flags.

Run: python benches/bench_ood.py --model model.pt [--records 20] [--duration 1] [--json]
     python benches/bench_ood.py --scale 0.02     (builds and trains a small model first)

Classes of records (each predicted with antpoint.ml.predict.predict_record):

* ``heldout``: records of the model's own spec (its dataset spec, another seed: new designs
  and machine states), ``--duration`` s long, each at its own shaft speed (drawn, where the
  spec draws it; predict is told it), with the spec's noise model made continuous: noise at
  the spec's SNR below the power of the surrounding window of the spec's record length (the
  spec adds noise per 20 ms case), and its absolute floor. Where the spec draws the SNR and
  the floor, each record draws them from the same ranges. Target: at most 1 % flagged.
* ``heldout_no_rpm``: the same records without their speed, as a user without ``--rpm``
  predicts them: the spectral check then tries every speed of the trained range. Target: at
  most 1 % flagged.
* ``heldout_whole_noise``: the same records with the noise at that SNR below the whole
  record's power, as ``antpoint simulate --noise-snr-db`` adds it (reported, no target).
* ``cwru_<n>`` and ``cwru_<n>_raw``: the real CWRU records in ../shared/data/cwru (a motor test
  rig at 1797 r/min), read in g with --units g, and their numbers taken as m/s^2. Target: all
  flagged.
* ``noise``: white Gaussian noise with the per-channel RMS of each held-out record. Target: all.
* ``g_as_ms2`` and ``ms2_as_g``: each held-out record 9.80665 times too small (a record in g
  read as m/s^2) and 9.80665 times too large. Target: all flagged.

Prints one line per class: records flagged, by which test (window rule, spectral check), the
median share of flagged windows and, for a detector with the noise test, of the windows buried
in noise; with --json one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from antpoint.ml.checkpoint import load_model
from antpoint.ml.predict import predict_record
from antpoint.physics.simulate import add_noise
from antpoint.signal.units import STANDARD_GRAVITY

REPO = Path(__file__).resolve().parents[1]
CWRU = REPO / ".." / "shared" / "data" / "cwru"
CWRU_FS = {"97": 48_000.0, "105": 12_000.0, "130": 12_000.0}


def heldout_records(model, n: int, duration: float, seed: int) -> list[dict]:
    """Clean records of the model's spec (another seed), with their machine state: each at its
    own shaft speed, and with the noise its spec gives a case (fixed, or the case's own draw
    from the spec's ranges, as a domain-randomised spec's dataset would draw it)."""
    from antpoint.dataset.chunk import compute_chunk
    from antpoint.dataset.sampling import random_state
    from antpoint.dataset.spec import NOISE_KEYS, load_spec, with_seed

    name = model.machine.get("spec") or "paper"
    spec = with_seed(load_spec(name), seed)
    # Simulated without the noise draws (the chunk would add them over the whole record);
    # each case's draws are taken apart, from the spec's own sampler.
    clean = dataclasses.replace(
        spec,
        duration=duration,
        noise_snr_db=None,
        noise_floor_g=None,
        random={k: v for k, v in spec.random.items() if k not in NOISE_KEYS},
        subsets=tuple(dataclasses.replace(s, cases=max(n, 2)) for s in spec.subsets),
    )
    nominal = float(spec.machine["operation"]["speed_rpm"])
    out = []
    drawn_spec = dataclasses.replace(clean, random=spec.random)
    for sub in clean.subsets:
        chunk = compute_chunk(clean, sub.name, 0, n, threads=None)
        cols = [spec.channels.index(c) for c in model.spec.channels]
        speeds = chunk.params.get("operation.speed_rpm")
        drawn = random_state(drawn_spec, drawn_spec.subset(sub.name), np.arange(n))
        for i in range(n):
            if chunk.status[i] != 0:
                continue
            snr, floor = (float(drawn[k][i]) if k in drawn else None for k in NOISE_KEYS)
            out.append(
                {
                    "subset": sub.name,
                    "signal": chunk.signals[i][:, cols].astype(float),
                    "label": float(chunk.labels["total_arcsec"][i]),
                    "speed": nominal if speeds is None else float(speeds[i]),
                    "snr_db": spec.noise_snr_db if snr is None else snr,
                    "floor_g": spec.noise_floor_g if floor is None else floor,
                    "case_samples": int(round(spec.duration * spec.fs)),
                }
            )
    return out


def local_noise(
    x: np.ndarray, snr_db: float | None, samples: int, rng, floor_g: float | None = None
) -> np.ndarray:
    """Noise at ``snr_db`` below the power of the surrounding ``samples`` (per channel), and an
    absolute floor of ``floor_g`` RMS in g."""
    if snr_db is None and not floor_g:
        return x
    kernel = np.ones(samples) / samples
    out = np.empty_like(x)
    for c in range(x.shape[1]):
        variance = np.zeros(len(x))
        if snr_db is not None:
            mean = np.convolve(x[:, c], kernel, mode="same")
            var = np.convolve((x[:, c] - mean) ** 2, kernel, mode="same")
            variance += var / 10 ** (snr_db / 10)
        variance += ((floor_g or 0.0) * STANDARD_GRAVITY) ** 2
        out[:, c] = x[:, c] + np.sqrt(variance) * rng.standard_normal(len(x))
    return out


def cwru_records(channels: int) -> list[tuple[str, np.ndarray, float]]:
    """(name, samples x channels in g, fs): drive end, fan end, base (the drive end repeated
    where a record has fewer accelerometers than the model reads)."""
    from antpoint.signal.readers import read_signal

    out = []
    for rec, fs in CWRU_FS.items():
        path = CWRU / f"{rec}.mat"
        if not path.is_file():
            continue
        sigs = []
        for part in ("DE", "FE", "BA"):
            try:
                sigs.append(read_signal(path, fs=fs, channel=f"X{rec.zfill(3)}_{part}_time").signal)
            except Exception:  # 97.mat has no base accelerometer
                pass
        while len(sigs) < channels:
            sigs.append(sigs[0])
        n = min(len(s) for s in sigs[:channels])
        out.append((rec, np.stack([s[:n] for s in sigs[:channels]], axis=-1), fs))
    return out


def classify(model, x: np.ndarray, fs: float, speed: float | None, units: str = "m/s2") -> dict:
    p = predict_record(model, x, fs, speed_rpm=speed, units=units)
    return {
        "flagged": not p.in_distribution,
        "window_rule": p.record_flagged,
        "spectral": None if p.spectral is None else not p.spectral.consistent,
        "window_share": float(p.flagged.mean()),
        "buried_share": (
            None
            if p.window_verdict is None or p.window_verdict.noise is None
            else float(p.window_verdict.noise.mean())
        ),
        "reasons": p.reasons(),
    }


def summarise(name: str, results: list[dict], target: str) -> dict:
    n = len(results)
    flagged = sum(r["flagged"] for r in results)
    by_window = sum(r["window_rule"] for r in results)
    spectral = [r["spectral"] for r in results if r["spectral"] is not None]
    share = float(np.median([r["window_share"] for r in results])) if results else float("nan")
    buried_shares = [r["buried_share"] for r in results if r["buried_share"] is not None]
    buried = float(np.median(buried_shares)) if buried_shares else None
    print(
        f"{name:22s} {flagged:4d}/{n:<4d} flagged ({flagged / max(n, 1):6.1%}; target {target:5s})"
        f"  window rule {by_window:4d}, spectral check {sum(spectral):4d}/{len(spectral)} run;"
        f"  median share of windows flagged {share:.3f}"
        + ("" if buried is None else f", buried in noise {buried:.3f}"),
        flush=True,
    )
    return {
        "records": n,
        "flagged": flagged,
        "rate": flagged / max(n, 1),
        "target": target,
        "window_rule": by_window,
        "spectral_flagged": int(sum(spectral)),
        "spectral_run": len(spectral),
        "median_window_share": share,
        "median_buried_share": buried,
        "example_reasons": next((r["reasons"] for r in results if r["flagged"]), []),
    }


def small_model(scale: float, folder: Path) -> Path:
    data, model = folder / "data.h5", folder / "model.pt"
    cmd = [sys.executable, "-m", "antpoint"]
    subprocess.run(
        [*cmd, "dataset", "build", "--spec", "paper", "--scale", str(scale), "--out", str(data)],
        check=True,
    )
    subprocess.run([*cmd, "train", "--dataset", str(data), "--out", str(model)], check=True)
    return model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, help="checkpoint (default: build and train one)")
    ap.add_argument("--scale", type=float, default=0.02, help="dataset scale without --model")
    ap.add_argument("--records", type=int, default=20, help="held-out records per subset")
    ap.add_argument("--duration", type=float, default=1.0, help="held-out record length (s)")
    ap.add_argument("--seed", type=int, default=7, help="seed of the held-out spec")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.model or small_model(args.scale, Path(tmp))
        model = load_model(path)
        rng = np.random.default_rng(args.seed)
        records = heldout_records(model, args.records, args.duration, args.seed)
        fs = model.spec.fs
        noisy = [
            local_noise(r["signal"], r["snr_db"], r["case_samples"], rng, r["floor_g"])
            for r in records
        ]
        print(
            f"{path}: {len(records)} held-out records of {args.duration:g} s "
            f"({model.machine.get('spec')} spec, seed {args.seed})",
            flush=True,
        )
        out: dict[str, dict] = {}
        out["heldout"] = summarise(
            "heldout", [classify(model, x, fs, r["speed"]) for x, r in zip(noisy, records)], "<=1%"
        )
        for sub in sorted({r["subset"] for r in records}):
            res = [
                classify(model, x, fs, r["speed"])
                for x, r in zip(noisy, records)
                if r["subset"] == sub
            ]
            out[f"heldout_{sub}"] = summarise(f"  of which {sub}", res, "<=1%")
        out["heldout_no_rpm"] = summarise(
            "heldout, no --rpm",
            [classify(model, x, fs, None) for x in noisy],
            "<=1%",
        )
        whole = [add_noise(r["signal"], r["snr_db"], rng, r["floor_g"]) for r in records]
        out["heldout_whole_noise"] = summarise(
            "heldout_whole_noise",
            [classify(model, x, fs, r["speed"]) for x, r in zip(whole, records)],
            "-",
        )
        for rec, x, rate in cwru_records(len(model.spec.channels)):
            out[f"cwru_{rec}"] = summarise(
                f"cwru_{rec} (g)", [classify(model, x, rate, None, units="g")], "100%"
            )
            out[f"cwru_{rec}_raw"] = summarise(
                f"cwru_{rec} (g as m/s2)", [classify(model, x, rate, None)], "100%"
            )
        white = [rng.standard_normal(x.shape) * x.std(axis=0) for x in noisy]
        out["noise"] = summarise("noise", [classify(model, x, fs, None) for x in white], "100%")
        out["g_as_ms2"] = summarise(
            "g_as_ms2 (x1/9.81)",
            [classify(model, x / STANDARD_GRAVITY, fs, r["speed"]) for x, r in zip(noisy, records)],
            "100%",
        )
        out["ms2_as_g"] = summarise(
            "ms2_as_g (x9.81)",
            [classify(model, x * STANDARD_GRAVITY, fs, r["speed"]) for x, r in zip(noisy, records)],
            "100%",
        )
        ood = model.extensions.get("ood", {})
        print(
            f"detector: window false-alarm rate {ood.get('window_false_alarm')} on held-out "
            f"training windows; {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
        if args.json:
            print(json.dumps({"model": str(path), "detector": ood, "classes": out}, indent=1))


if __name__ == "__main__":
    main()
