"""A small synthetic dataset file in the layout of ``docs/dataset_format.md``, for the ML tests.

The signals are not simulated: each case is a tone of amplitude ``a`` plus a train of decaying
impacts of amplitude ``b`` plus a little noise, and the label is a known smooth function of
(a, b). So the label is learnable from the ten features (``a`` sets the level, ``b`` the
impulsiveness), and a test can check that a model learnt it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FS = 10_000.0
N_SAMPLES = 200
CHANNELS = ("left_outer_x", "left_outer_y", "left_pedestal_y")


def label_of(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The axis error (arcsec) a case of tone amplitude a and impact amplitude b is given."""
    return 2.0 + 3.0 * a + 2.0 * np.sqrt(b)


def case_signals(
    a: float, b: float, rng: np.random.Generator, n: int = N_SAMPLES, fs: float = FS
) -> np.ndarray:
    """(n, channels) accelerations of one case; channels differ by phase and noise only."""
    t = np.arange(n) / fs
    out = np.empty((n, len(CHANNELS)))
    for c in range(len(CHANNELS)):
        phase = rng.uniform(0, 2 * np.pi)
        tone = a * np.sin(2 * np.pi * 300.0 * t + phase)
        impacts = impact_train(b, 40, rng, n, fs)  # every 40 samples: a 250 Hz impact rate
        out[:, c] = tone + impacts + 0.05 * rng.normal(size=n)
    return out


def impact_train(
    b: float, period: int, rng: np.random.Generator, n: int = N_SAMPLES, fs: float = FS
) -> np.ndarray:
    """Decaying 3 kHz impacts of amplitude b every ``period`` samples, from a random start."""
    impacts = np.zeros(n)
    for s in range(int(rng.integers(0, period)), n, period):
        k = np.arange(n - s)
        impacts[s:] += b * np.exp(-k / 4.0) * np.sin(2 * np.pi * 3000.0 * k / fs)
    return impacts


def _root_attrs(f, name: str, seed: int) -> None:
    """The root attributes of a complete synthetic dataset; its cases stand in for cases of
    the antenna preset (at 280-320 r/min where a subset draws the speed)."""
    f.attrs.update(
        format="antpoint-dataset",
        format_version=1,
        antpoint_version="test",
        spec=f'name = "{name}"\npreset = "antenna"\nseed = {seed}\n',
        spec_name=name,
        seed=seed,
        complete=True,
    )


def write_dataset(
    path: Path, n_cases: dict[str, int] | None = None, seed: int = 0, n_failed: int = 2
) -> Path:
    """Write a synthetic dataset; every subset gets ``n_failed`` diverged cases (status 1)."""
    import h5py

    n_cases = n_cases or {"S1": 160, "S2": 120}
    rng = np.random.default_rng(seed)
    kinds = {"S1": "inner", "S2": "outer", "S3": "wear"}
    with h5py.File(path, "w") as f:
        _root_attrs(f, "synthetic", seed)
        for name, n in n_cases.items():
            g = f.create_group(name)
            a = rng.uniform(0.5, 2.0, n)
            b = rng.uniform(0.0, 3.0, n)
            signals = np.stack([case_signals(a[i], b[i], rng) for i in range(n)]).astype(np.float32)
            status = np.zeros(n, dtype=np.int8)
            status[rng.choice(n, n_failed, replace=False)] = 1
            signals[status != 0] = np.nan
            total = label_of(a, b)
            g.attrs.update(
                fault_kind=kinds.get(name, "inner"),
                n_cases=n,
                fs=FS,
                duration=N_SAMPLES / FS,
                channels=list(CHANNELS),
                preset="test",
                noise_snr_db=np.nan,
                train_fraction=0.7,
                complete=True,
            )
            g.create_dataset(
                "signals",
                data=signals,
                chunks=(16, N_SAMPLES, len(CHANNELS)),
                compression="gzip",
                shuffle=True,
            )
            g["labels/total_arcsec"] = np.where(status == 0, total, np.nan)
            g["labels/tilt_arcsec"] = np.where(status == 0, 0.6 * total, np.nan)
            g["labels/wobble_arcsec"] = np.where(status == 0, 0.8 * total, np.nan)
            g["params/tone_amplitude"] = a
            g["params/impact_amplitude"] = b
            g["params/operation.speed_rpm"] = rng.uniform(280.0, 320.0, n)
            g["status"] = status
            ok = rng.permutation(np.flatnonzero(status == 0))
            n_train = round(0.7 * ok.size)
            g["split/train"] = np.sort(ok[:n_train]).astype(np.int64)
            g["split/test"] = np.sort(ok[n_train:]).astype(np.int64)
    return path


TRAIN_EPOCHS = 30


def write_csv(path: Path, x: np.ndarray, fs: float = FS, header: str = "time,accel") -> Path:
    """A CSV with a time column and one signal column, full float precision."""
    t = np.arange(x.shape[0]) / fs
    np.savetxt(
        path, np.column_stack([t, x]), delimiter=",", header=header, comments="", fmt="%.17g"
    )
    return path


def evaluate_json(capsys, model: Path, dataset: str | Path) -> dict:
    """``antpoint evaluate --json --no-baseline`` of a model on a dataset, its exit 0 checked."""
    import json

    from antpoint.cli.app import main

    code = main(["evaluate", "--model", str(model), "--dataset", str(dataset), "--json",
                 "--no-baseline"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def rewrite_checkpoint(src: Path, dst: Path, header=None, arrays=None) -> Path:
    """A copy of a checkpoint with its header changed by ``header(dict)`` and/or its arrays by
    ``arrays(dict of name -> array)`` (both change in place), for the tests of bad files."""
    import io
    import json
    import zipfile

    with zipfile.ZipFile(src) as z:
        head = json.loads(z.read("header.json"))
        stored = {
            n[len("arrays/") : -len(".npy")]: np.load(io.BytesIO(z.read(n)), allow_pickle=False)
            for n in z.namelist()
            if n.startswith("arrays/")
        }
    if header is not None:
        header(head)
    if arrays is not None:
        arrays(stored)
    with zipfile.ZipFile(dst, "w") as z:
        z.writestr("header.json", json.dumps(head))
        for name, value in stored.items():
            buf = io.BytesIO()
            np.save(buf, value)
            z.writestr(f"arrays/{name}.npy", buf.getvalue())
    return dst


def write_kind_dataset(path: Path, n: int = 150, seed: int = 1) -> Path:
    """A synthetic dataset with the labels the kind rule reads (``fault_visibility_db``,
    ``wear_depth_um``): S1 inner and S2 outer spalls, half of them untouched (no impacts,
    the floor visibility), the others with impacts every 40 (inner) or 23 (outer) samples
    whose amplitude grows with the width; S3 wear whose depth adds a 1.2 kHz tone."""
    import h5py

    rng = np.random.default_rng(seed)
    t = np.arange(N_SAMPLES) / FS
    with h5py.File(path, "w") as f:
        _root_attrs(f, "synthetic-kinds", seed)
        for name, kind, period in (("S1", "inner", 40), ("S2", "outer", 23), ("S3", "wear", 0)):
            a = rng.uniform(0.5, 2.0, n)
            width = rng.uniform(0.5, 8.0, n)
            shows = rng.random(n) < 0.5 if period else np.zeros(n, bool)
            b = np.where(shows, 0.5 + width / 4.0, 0.0)
            depth = rng.uniform(0.0, 6.0, n) if kind == "wear" else np.zeros(n)
            signals = np.empty((n, N_SAMPLES, len(CHANNELS)))
            for i in range(n):
                x = case_signals(a[i], 0.0, rng)
                if shows[i]:
                    x += impact_train(b[i], period, rng)[:, None]
                x += 0.4 * depth[i] * np.sin(2 * np.pi * 1200.0 * t)[:, None]
                signals[i] = x
            g = f.create_group(name)
            g.attrs.update(
                fault_kind=kind,
                n_cases=n,
                fs=FS,
                duration=N_SAMPLES / FS,
                channels=list(CHANNELS),
                preset="test",
                noise_snr_db=np.nan,
                train_fraction=0.7,
                complete=True,
            )
            g["signals"] = signals.astype(np.float32)
            total = label_of(a, b) + 0.3 * depth
            g["labels/total_arcsec"] = total
            g["labels/tilt_arcsec"] = 0.6 * total
            g["labels/wobble_arcsec"] = 0.8 * total
            g["labels/fault_visibility_db"] = np.where(shows, 20.0 + 5.0 * b, -200.0)
            g["labels/wear_depth_um"] = depth
            if period:
                g["params/defect_width_mm"] = width
            g["params/wear_hours"] = depth * 900.0
            g["status"] = np.zeros(n, dtype=np.int8)
            order = rng.permutation(n)
            g["split/train"] = np.sort(order[: round(0.7 * n)]).astype(np.int64)
            g["split/test"] = np.sort(order[round(0.7 * n) :]).astype(np.int64)
    return path


def validation_mse(model, data, seed: int = 0) -> float:
    """The scaled-target MSE of ``model`` on the validation part that training with ``seed``
    carved from ``data`` (what training's ``val_loss`` reports for a regression-only model).
    The validation part is carved from what the calibration part leaves (issue 13)."""
    from antpoint.ml.data import carve_calibration, carve_validation

    parts = [
        (s, carve_validation(carve_calibration(s.train, seed=seed)[0], seed=seed)[1])
        for s in data.subsets.values()
    ]
    x = np.concatenate([s.signals[v] for s, v in parts])
    y = np.concatenate([s.labels[v] for s, v in parts])
    scaled = model.norm.scale_targets(model.predict_windows(x))
    return float(np.mean((scaled - model.norm.scale_targets(y)) ** 2))
