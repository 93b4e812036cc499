"""Whether a network on the raw window reads a fault's axis error better than the GRU's expert.

study_information_bound.py finds that a worn bearing's 20 ms window at SNR 0 dB holds its axis
error to 0.02″ (R² 0.994 for an ideal reading, 0.958 for a physics search), where the GRU
reads 0.14″; and that the information lies in the waveform between 200 Hz and 2.5 kHz, which
the ten features per 5 ms frame keep little of (their frame means alone: R² 0.55). This study
asks whether a network that sees the samples does better, with the kind given: one subset's
windows, as each of the GRU's experts (``train --experts``) learns them.

The network is the race network's convolutions (antpoint.ml.race: four 1-D convolutions over
the window's samples, each channel's mean removed and divided by the window's RMS), pooled by
mean and maximum, with what that normalisation removes given back to its head: each channel's
log RMS and its mean over the window's RMS. It regresses the standardised axis error, Adam at
1e-3 on a cosine to zero, batches of 128, the weights of the epoch with the lowest MSE on a
tenth of the windows held out. It learns from the training split of each ``--train`` file
(wear: the wear subset and the healthy one, as ``--wear-expert-healthy`` does), and is scored,
beside the checkpoint's expert for the same kind and its mixture, on every case of the
subset in each shifted dataset of the generalisation benchmark's ``--workdir``.

``--mixture`` then asks what the benchmark's rows would be with the raw networks as the
experts of their kinds: the checkpoint's own mixture (its pooled network, tempered kind
probabilities and other experts, checked against its own prediction) with each raw network's
answer in place of its kind's expert, scored per subset on every shift and on the training
files' own test split, as bench_generalisation.py scores them.

Run: python benches/study_raw_window.py --train train.h5 [--train draw1.h5 ...]
     --model robust.pt --workdir DIR [--shift-scale 0.25] [--subsets S3,S2,S1]
     [--epochs 20] [--threads 2] [--seed 0] [--mixture] [--json out.json]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from antpoint.jsonsafe import dumps
from antpoint.ml.conv_training import conv_stack
from antpoint.ml.data import load_dataset
from antpoint.ml.evaluate import r2, rmse
from antpoint.ml.race import HIDDEN, race_inputs
from bench_generalisation import scored_cases

LABEL = "total_arcsec"
#: The subsets a kind's expert learns from, as ``train --experts --wear-expert-healthy``.
LEARNS_FROM = {"S1": ("S1",), "S2": ("S2",), "S3": ("S0", "S3")}
KIND = {"S1": "inner", "S2": "outer", "S3": "wear"}
#: The shifts scored, by the generalisation benchmark's keys (its file names).
SHIFTS = ("seed", "snr40", "snr30", "snr10", "snr0", "floor", "floor-only", "speed-25",
          "speed-20", "speed-10", "speed+10", "speed+20", "speed+25")  # fmt: skip


def level_inputs(windows: np.ndarray) -> np.ndarray:
    """(n, 2 channels): what race_inputs removes, for the head: each channel's log RMS (of the
    window less its mean) and its mean over the window's RMS."""
    x = np.asarray(windows, dtype=np.float64)
    mean = x.mean(axis=1)
    z = x - mean[:, None, :]
    rms_c = np.sqrt((z**2).mean(axis=1))
    rms = np.sqrt((z**2).mean(axis=(1, 2)))[:, None]
    tiny = np.finfo(float).tiny
    return np.concatenate([np.log(rms_c + tiny), mean / (rms + tiny)], axis=1)


class RawNet(nn.Module):
    """The race network's convolutions, a regression head that also reads the level inputs."""

    def __init__(self, n_channels: int):
        super().__init__()
        self.features, c_out = conv_stack(n_channels)
        self.head = nn.Sequential(
            nn.Linear(2 * c_out + 2 * n_channels, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, 1)
        )

    def forward(self, x: torch.Tensor, level: torch.Tensor) -> torch.Tensor:
        z = self.features(x)
        return self.head(torch.cat([z.mean(dim=2), z.amax(dim=2), level], dim=1))[:, 0]


class RawReader:
    """A trained RawNet with its standardisations: windows in, axis error (arcsec) out."""

    def __init__(self, net: RawNet, level_mean, level_sd, y_mean: float, y_sd: float):
        self.net, self.level_mean, self.level_sd = net, level_mean, level_sd
        self.y_mean, self.y_sd = y_mean, y_sd

    def inputs(self, windows: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        level = (level_inputs(windows) - self.level_mean) / self.level_sd
        return torch.from_numpy(race_inputs(windows)), torch.from_numpy(level.astype(np.float32))

    def predict(self, windows: np.ndarray, batch: int = 2048) -> np.ndarray:
        self.net.eval()
        out = []
        with torch.no_grad():
            for i in range(0, len(windows), batch):
                out.append(self.net(*self.inputs(windows[i : i + batch])).numpy())
        return np.concatenate(out).astype(float) * self.y_sd + self.y_mean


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


def train(x: np.ndarray, y: np.ndarray, epochs: int, seed: int, log=print) -> RawReader:
    """A RawReader learnt from windows ``x`` and labels ``y`` (a tenth held out)."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    level = level_inputs(x)
    reader = RawReader(
        RawNet(x.shape[2]), level.mean(0), level.std(0) + 1e-9, float(y.mean()), float(y.std())
    )
    order = rng.permutation(len(y))
    held, fit = order[: max(1, len(y) // 10)], order[max(1, len(y) // 10) :]
    xt, lt = reader.inputs(x)
    yt = torch.from_numpy(((y - reader.y_mean) / reader.y_sd).astype(np.float32))
    opt = torch.optim.Adam(reader.net.parameters(), lr=1e-3)
    steps = epochs * -(-len(fit) // 128)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    best, state = np.inf, None
    for epoch in range(epochs):
        t0 = time.perf_counter()
        reader.net.train()
        for i in range(0, len(fit), 128):
            b = torch.from_numpy(fit[i : i + 128])
            loss = ((reader.net(xt[b], lt[b]) - yt[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        mse = float(np.mean((reader.predict(x[held]) - y[held]) ** 2))
        if mse < best:
            best, state = mse, {k: v.clone() for k, v in reader.net.state_dict().items()}
        log(f"  epoch {epoch + 1}: held-out RMSE {np.sqrt(mse):.4f}\" "
            f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip
        fit = fit[rng.permutation(len(fit))]
    assert state is not None
    reader.net.load_state_dict(state)
    return reader


def scores(predicted: np.ndarray, y: np.ndarray) -> dict:
    return {"r2": r2(y, predicted), "rmse": rmse(y, predicted)}


def mixture(model, windows: np.ndarray, answers: dict[str, np.ndarray]) -> np.ndarray:
    """(n,) the model's mixture of its experts (antpoint.ml.experts) for ``windows``, with the
    answers of some kinds, ``{kind: (n,)}``, in place of those experts': the pooled network plus
    each kind's tempered probability times its expert's difference from it."""
    from antpoint.ml.experts import SKIP_WEIGHT
    from antpoint.ml.gru import REGRESSION_HEAD
    from antpoint.ml.inputs import build_inputs
    from antpoint.ml.kinds import KIND_HEAD, KINDS
    from antpoint.ml.predictor import head_outputs
    from antpoint.ml.temperature import tempered

    target = model.target_index(LABEL)
    inputs = build_inputs(windows, model.spec)
    raw = head_outputs(model, inputs, windows)
    pooled = model.norm.unscale_targets(raw[REGRESSION_HEAD])[:, target]
    p = tempered(raw[KIND_HEAD], model.experts.temperature)
    out = pooled.copy()
    for kind, expert in model.experts.experts.items():
        answer = answers.get(kind)
        if answer is None:
            answer = expert.predict(inputs)[:, target]
        w = p[:, KINDS.index(kind)]
        w = np.where(w >= SKIP_WEIGHT, w, 0.0)  # as the model skips an expert
        out += w * (answer - pooled)
    return out


def mixture_rows(model, readers: dict[str, RawReader], a: argparse.Namespace) -> dict:
    """Each shift's (and the training files' own test split's) R² per fault subset, of the
    model's mixture as it is and with the raw networks in place of their kinds' experts."""
    sources = {"own": [(p, "test") for p in a.train]}
    for key in SHIFTS:
        path = a.workdir / f"shift_{key}_s{a.shift_scale:g}.h5"
        if path.exists():
            sources[key] = [(path, None)]
    rows: dict = {}
    print("\n| shift | " + " | ".join(f"{s} now | {s} raw" for s in KIND) + " |")
    print("|---|" + "---|---|" * len(KIND))
    for key, files in sources.items():
        row = {}
        for name in KIND:
            parts = [windows_of(path, (name,), part) for path, part in files]
            x, y = np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts])
            now = mixture(model, x, {})
            check = model.predict_windows(x)[:, model.target_index(LABEL)]
            if not np.allclose(now, check, rtol=1e-6, atol=1e-9):
                off = float(np.abs(now - check).max())
                raise SystemExit(f"the mixture computed here is not the model's own ({off:.3g}″)")
            raw = mixture(model, x, {KIND[k]: r.predict(x) for k, r in readers.items()})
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
    readers: dict[str, RawReader] = {}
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
                "raw": scores(reader.predict(xs), ys),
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
