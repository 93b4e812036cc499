"""What a checkpoint knows, summarised from its header alone (no weights, no torch): what
``antpoint model info`` prints and the maintenance report shows."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from antpoint.ml.checkpoint import read_header


def model_info(path: Path) -> dict[str, Any]:
    """The summary ``antpoint model info`` prints (and ``--json`` gives): the keys the issue
    spells out at the top level, the rest beside them."""
    h = read_header(path)
    machine = h.get("machine", {})
    training = h.get("training", {})
    return {
        "model": str(path),
        "channels": list(h["channels"]),
        "channel_units": list(h["channel_units"]),
        "fs_hz": h["fs_hz"],
        "speed_rpm_range": machine.get("speed_rpm_range"),
        "config_sha256": machine.get("config_sha256"),
        "targets": list(h["targets"]),
        "spec": machine.get("spec"),
        "antpoint_version": h.get("antpoint_version"),
        "format_version": h.get("format_version"),
        "seed": machine.get("seed"),
        "preset": machine.get("preset"),
        "bearing": machine.get("bearing"),
        "noise": machine.get("noise"),
        "subsets": list(h.get("subsets", [])),
        "datasets": _datasets(h.get("dataset", {})),
        "window_samples": h["input"]["window_samples"],
        "input": h["input"]["kind"],
        "log_rms": bool(h["input"].get("log_rms", False)),
        "feature_set": h["input"].get("feature_set") if h["input"]["kind"] == "features" else None,
        "network": h["network"],
        "training": {
            k: training.get(k)
            for k in (
                "epochs_run",
                "best_epoch",
                "best_val_loss",
                "n_fit",
                "n_validation",
                "n_calibration",
                "average_epochs",
                "augment",
            )
        },
        "extensions": sorted(h.get("extensions", {})),
        "experts": {
            kind: info.get("subsets", [])
            for kind, info in h.get("extensions", {}).get("experts", {}).get("kinds", {}).items()
        },
        # Each expert's own interval for predict --kind: its calibration cases, or None where
        # it has none (too few cases, or a checkpoint from before it).
        "expert_intervals": {
            kind: (info.get("calibration") or {}).get("n_calibration")
            for kind, info in h.get("extensions", {}).get("experts", {}).get("kinds", {}).items()
        },
        "expert_networks": expert_networks(h.get("extensions", {}).get("experts")),
        "mix_temperature": mix_temperature(h.get("extensions", {}).get("experts")),
        "detector": _detector(h.get("extensions", {}).get("ood")),
        "race": race_summary(h.get("extensions", {}).get("race")),
    }


def expert_networks(section: dict[str, Any] | None) -> dict[str, str]:
    """What each expert reads: ``gru`` (the features) or ``raw_window`` (the samples,
    antpoint.ml.raw_expert), by kind; empty without experts."""
    kinds = (section or {}).get("kinds", {})
    return {kind: str(info.get("network", "gru")) for kind, info in kinds.items()}


def mix_temperature(section: dict[str, Any] | None) -> dict[str, Any] | None:
    """The temperature the experts are mixed at (antpoint.ml.temperature) and its fit (None
    where it was not fitted: 1, as in checkpoints from before it), or None without experts."""
    if not section:
        return None
    return {"temperature": float(section.get("temperature", 1.0)),
            "fit": section.get("temperature_fit")}  # fmt: skip


def race_summary(section: dict[str, Any] | None) -> dict[str, Any] | None:
    """The race network's training in brief, from a checkpoint's ``extensions.race``
    (antpoint.ml.race), or None without one."""
    if not section:
        return None
    t = section.get("training", {})
    keys = ("best_epoch", "epochs", "val_accuracy", "val_accuracy_kind_head", "n_fit",
            "n_validation", "datasets", "seconds")  # fmt: skip
    return {k: t.get(k) for k in keys}


def _datasets(dataset: dict[str, Any]) -> list[dict[str, Any]]:
    """The files the model was trained on, each with its build seed (several where training
    pooled draws of one spec); a checkpoint from before the pooling names one."""
    paths = dataset.get("paths") or ([dataset["path"]] if "path" in dataset else [])
    seeds = dataset.get("seeds") or [dataset.get("seed")]
    return [{"path": p, "seed": seeds[i] if i < len(seeds) else None} for i, p in enumerate(paths)]


def _detector(ood: dict[str, Any] | None) -> dict[str, Any] | None:
    """The out-of-distribution detector's tests and measured false-alarm rates (docs/trust.md),
    or None for a checkpoint without it."""
    if not ood:
        return None
    return {
        k: ood.get(k)
        for k in ("version", "method", "window_false_alarm", "noise_false_alarm", "n_heldout")
    }
