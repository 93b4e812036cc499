"""``antpoint model info MODEL``: what a checkpoint knows of the machine it learnt.

Reads only the checkpoint's header (:func:`antpoint.ml.checkpoint.read_header`; no torch, no
weights) and prints the machine (config fingerprint, bearing, speed range, noise), the channels
with their units, the sample rate, the targets, the spec and the training.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from antpoint.cli.app import app
from antpoint.cli.options import echo_json
from antpoint.ml.info import model_info

model_app = typer.Typer(
    name="model",
    help="Inspect trained models (checkpoints written by antpoint train).",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)
app.add_typer(model_app, name="model")

EXAMPLES_INFO = """
Examples:

  antpoint model info model.pt

  antpoint model info model.pt --json
"""


def _training_text(t: dict[str, Any]) -> str:
    if t.get("epochs_run") is None:
        return "-"
    loss = t.get("best_val_loss")
    return (
        f"{t['epochs_run']} epochs (best {t.get('best_epoch')}, validation loss "
        f"{'-' if loss is None else f'{loss:.3g}'}), {t.get('n_fit')} fit / "
        f"{t.get('n_validation')} validation cases; weights {weights_text(t.get('average_epochs'))}"
        f"{augment_text(t.get('augment'))}"
    )


def augment_text(augment: dict[str, Any] | None) -> str:
    """The noise added in training (``train --augment-snr``), for model info and train."""
    if not augment:
        return ""
    lo, hi = augment["snr_db"]
    return f"; {augment['share']:.0%} of the fit windows re-noised each epoch to {lo:g}-{hi:g} dB"


def weights_text(average_epochs: float | None) -> str:
    """Which weights training kept (``train --average-epochs``), for model info and train."""
    if not average_epochs:
        return "of the best epoch"
    return f"averaged over {average_epochs:g} epochs"


@model_app.command("info", epilog=EXAMPLES_INFO)
def info(
    model_path: Annotated[
        Path, typer.Argument(help="A checkpoint from antpoint train.", show_default=False)
    ],
    json_output: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The machine, channels, sample rate, speeds and training a model knows."""
    out = model_info(model_path)
    if json_output:
        echo_json(out)
        return
    t = Table(title=f"{model_path}", show_header=False, title_justify="left")
    t.add_column("", style="bold")
    t.add_column("")
    speeds = out["speed_rpm_range"]
    b = out["bearing"] or {}
    rows = [
        ("spec", f"{out['spec']} (seed {out['seed']}), preset {out['preset'] or '-'}"),
        ("machine config", str(out["config_sha256"])),
        (
            "bearing",
            f"{b.get('n_balls')} balls of {b.get('ball_diameter_mm', 0):g} mm on "
            f"{b.get('pitch_diameter_mm', 0):g} mm"
            if b
            else "-",
        ),
        ("speeds seen", "-" if not speeds else f"{speeds[0]:g} - {speeds[1]:g} r/min"),
        (
            "channels",
            ", ".join(f"{c} ({u})" for c, u in zip(out["channels"], out["channel_units"])),
        ),
        ("sample rate", f"{out['fs_hz']:g} Hz, windows of {out['window_samples']} samples"),
        ("noise", str(out["noise"])),
        ("inputs", _inputs_text(out)),
        ("targets", ", ".join(out["targets"])),
        ("heads", ", ".join(out["network"].get("heads", {}))),
        ("trained on", ", ".join(out["subsets"])),
        (
            "dataset files",
            " + ".join(f"{d['path']} (seed {d['seed']})" for d in out["datasets"]) or "-",
        ),
        ("training", _training_text(out["training"])),
        (
            "experts",
            ", ".join(
                f"{k} ({', '.join(v)}; "
                f"{'raw window; ' * (out['expert_networks'].get(k) == 'raw_window')}"
                f"{_expert_interval(out['expert_intervals'].get(k))})"
                for k, v in out["experts"].items()
            )
            or "-",
        ),
        ("mix temperature", mix_temperature_text(out["mix_temperature"])),
        ("race network", race_text(out["race"])),
        ("detector", _detector_text(out["detector"])),
        ("extensions", ", ".join(out["extensions"]) or "-"),
        ("written by", f"antpoint {out['antpoint_version']} (format {out['format_version']})"),
    ]
    for k, v in rows:
        t.add_row(k, v)
    Console().print(t)


def mix_temperature_text(m: dict | None) -> str:
    """One line of :func:`antpoint.ml.info.mix_temperature`'s, or "-" without experts."""
    if not m:
        return "-"
    fit = m.get("fit")
    if not fit:
        return f"{m['temperature']:.3g} (not fitted)"
    return (
        f"{m['temperature']:.3g} (fitted on {fit['n']} {fit.get('part', 'validation')} windows: "
        f"log loss {fit['log_loss_before']:.4f} -> {fit['log_loss_after']:.4f})"
    )


def race_text(r: dict | None) -> str:
    """One line of :func:`antpoint.ml.info.race_summary`'s, or "-" without a race network."""
    if not r:
        return "-"
    fit = r.get("n_fit") or {}
    return (
        f"{sum(fit.values())} spall windows from {len(r.get('datasets') or [])} file(s); best "
        f"epoch {r.get('best_epoch')} of {r.get('epochs')}, validation accuracy "
        f"{100 * (r.get('val_accuracy') or 0):.2f} %"
    )


def _detector_text(d: dict | None) -> str:
    if not d:
        return "none (the box check on the training ranges)"
    rate, noise = d.get("window_false_alarm"), d.get("noise_false_alarm")
    rates = "-" if rate is None else f"{rate:.2%} (tests 1-2)"
    if noise is not None:
        rates += f", {noise:.2%} (buried in noise)"
    held = d.get("n_heldout")
    return f"{d.get('method')}; false alarms on {held} held-out training windows: {rates}"


def _inputs_text(out: dict) -> str:
    net = out["network"]
    what = (
        f"the ten {out['feature_set']} features per frame"
        if out["input"] == "features"
        else "raw frames"
    )
    if out.get("log_rms"):
        what += ", the RMS as its logarithm"
    return f"{what}; GRU of {net.get('layers', '?')} x {net.get('hidden', '?')} units"


def _expert_interval(n_calibration: int | None) -> str:
    """How an expert's own interval (predict --kind) stands, in words."""
    if n_calibration is None:
        return "no interval of its own"
    return f"its own interval from {n_calibration} cases"
