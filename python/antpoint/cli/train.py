"""``antpoint train``: fit the GRU on dataset subsets and write a checkpoint.

Parses the options, loads the subsets (:mod:`antpoint.ml.data`), trains
(:func:`antpoint.ml.train.train`) with one line per epoch and a progress bar with its ETA on
stderr (the ETA assumes every epoch runs: early stopping may end sooner), and writes the
checkpoint atomically (:func:`antpoint.ml.checkpoint.save_model`). torch is imported only when
the command runs.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from antpoint.cli.app import app
from antpoint.cli.model import augment_text, mix_temperature_text, race_text, weights_text
from antpoint.cli.options import (
    CHECKPOINT,
    Device,
    FeatureSet,
    InputKind,
    StopOn,
    check_number,
    check_outputs,
    check_threads,
    echo_json,
    parse_pair,
)
from antpoint.errors import ConfigError
from antpoint.ml.info import expert_networks, mix_temperature, race_summary
from antpoint.ml.noise_augment import NoiseAugment

EXAMPLES_TRAIN = """
Examples:

  antpoint train --dataset paper.h5 --subset S1 --out s1.pt

  antpoint train --dataset paper.h5 --subset all --out model.pt --epochs 40 --threads 2

  antpoint train --dataset robust.h5 --out robust.pt --log-rms --stop-on mse --experts

  antpoint train --dataset paper.h5 --dataset paper_seed7.h5 --out model.pt
  (more cases: files of one spec built with different --seed, each keeping its own split)

  antpoint train --dataset paper.h5 --out paper_race.pt --race --race-dataset paper_s7.h5
      --race-dataset spall_s11.h5 ...
  (the race network on more draws: which race a spall is on, docs/learning.md)

  antpoint train --dataset robust.h5 --dataset robust_s7.h5 --dataset robust_s8.h5 --epochs 20
      --features ap10-v2 --average-epochs 2 --out robust3.pt --threads 1 --log-rms
      --stop-on mse --experts --wear-expert-healthy --raw-experts outer --augment-snr 0,10
  (three draws of paper-robust with the frame mean among the features, the weights' moving
  average, a wear expert that has learnt health, a raw-window outer expert and a quarter of
  the windows re-noised to 0-10 dB each epoch: 12 min on 2 cores, docs/learning.md)

  antpoint train --dataset robust.h5 --dataset robust_s7.h5 --dataset robust_s8.h5 --epochs 20
      --features ap10-v2 --average-epochs 2 --out robust4.pt --threads 1 --log-rms
      --stop-on mse --experts --wear-expert-healthy --raw-experts wear,outer
  (without the added noise, with networks on the raw window as the wear and outer experts)

  antpoint train --dataset robust.h5 --out robust.pt --log-rms --stop-on mse --experts
      --workers 1
  (every network in turn in this one process; by default the experts train in a second
  process beside the main network where there are the cores: the same model)
"""


@app.command("train", epilog=EXAMPLES_TRAIN)
def train_command(
    dataset: Annotated[
        list[Path],
        typer.Option(
            "--dataset",
            help=(
                "Dataset HDF5 file (antpoint dataset build); repeat to pool files of one spec "
                "built with different --seed."
            ),
            show_default=False,
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Checkpoint to write, e.g. model.pt.", show_default=False)
    ],
    subset: Annotated[
        str,
        typer.Option(
            "--subset", help="S1, S2, S3, a list 'S1,S2', or all (one model on the pooled subsets)."
        ),
    ] = "all",
    epochs: Annotated[
        int, typer.Option("--epochs", help="Most epochs (early stopping may end sooner).")
    ] = 60,
    patience: Annotated[
        int,
        typer.Option("--patience", help="Epochs without a better validation loss before stopping."),
    ] = 12,
    expert_epochs: Annotated[
        int | None,
        typer.Option(
            "--expert-epochs",
            help="Most epochs of each expert (with --experts; early stopping as for the main "
            "network; default: --epochs). In its worker an expert can train longer than the "
            "main network and still finish before it.",
            show_default=False,
        ),
    ] = None,
    wear_expert_healthy: Annotated[
        bool,
        typer.Option(
            "--wear-expert-healthy",
            help="With --experts: the wear expert also learns the healthy subsets built as "
            "zero wear (S0 of paper-robust), so that a healthy window read as wear meets an "
            "expert that has seen health (docs/learning.md).",
        ),
    ] = False,
    raw_experts: Annotated[
        str | None,
        typer.Option(
            "--raw-experts",
            help="With --experts: the kinds (a comma list of inner, outer, wear) whose expert "
            "reads the window's samples, a 1-D CNN, in place of the features' GRU: better "
            "wear and outer spalls under noise (docs/learning.md). Trains on the CPU.",
            show_default=False,
        ),
    ] = None,
    raw_expert_epochs: Annotated[
        int | None,
        typer.Option(
            "--raw-expert-epochs",
            help="Epochs of each raw-window expert (cosine schedule; default: 20).",
            show_default=False,
        ),
    ] = None,
    augment_snr: Annotated[
        str | None,
        typer.Option(
            "--augment-snr",
            help="LO,HI in dB: each epoch, more white noise on a share of the fit windows "
            "(--augment-share), down to a relative SNR drawn between LO and HI for each; a "
            "window already as noisy keeps its own. The main network and the experts learn "
            "the loud end of the range from every case, not the few drawn there "
            "(docs/learning.md). Validation and the test split keep their stored windows.",
            show_default=False,
        ),
    ] = None,
    augment_share: Annotated[
        float | None,
        typer.Option(
            "--augment-share",
            help="With --augment-snr: the share of the fit windows re-noised each epoch "
            "(default: 0.25).",
            show_default=False,
        ),
    ] = None,
    temper_mix: Annotated[
        bool,
        typer.Option(
            "--temper-mix/--no-temper-mix",
            help="With --experts: weigh the experts by the kind head's probabilities tempered "
            "to be calibrated (one temperature, fitted on the validation part by the log "
            "loss); --no-temper-mix weighs them by the head's own (docs/learning.md).",
        ),
    ] = True,
    seed: Annotated[
        int,
        typer.Option(
            "--seed", help="Seed of the weights, the batch order and the validation part."
        ),
    ] = 0,
    device: Annotated[
        Device, typer.Option("--device", help="Where to train (auto: CUDA when present).")
    ] = Device.auto,
    threads: Annotated[
        int | None,
        typer.Option(
            "--threads",
            help="CPU threads for torch (default: torch's choice; on a busy machine 1 is "
            "fastest for this small network).",
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            help="Processes that train at once: with --experts or --race the experts and the "
            "race network train in workers beside the main network, to the same weights "
            "(default: one per network, as many as the cores allow with --threads each; 1 "
            "without --experts or --race).",
            show_default=False,
        ),
    ] = None,
    channel: Annotated[
        list[str] | None,
        typer.Option(
            "--channel",
            help=(
                "Channel to learn from; repeat for several (default: every channel of the dataset)."
            ),
        ),
    ] = None,
    input_kind: Annotated[
        InputKind,
        typer.Option("--input", help="Network input per frame: the ten features, or raw samples."),
    ] = InputKind.features,
    features: Annotated[
        FeatureSet,
        typer.Option(
            "--features",
            help="The ten features per frame: ap10-v1 (the paper's set), or ap10-v2 (the frame "
            "mean as the DC factor in the shape factor's place: better wear under noise, "
            "docs/learning.md). Only with --input features.",
        ),
    ] = FeatureSet.ap10_v1,
    batch_size: Annotated[int, typer.Option("--batch-size", help="Cases per optimiser step.")] = 32,
    hidden: Annotated[
        int,
        typer.Option("--hidden", help="GRU units per layer (the paper's network: 50)."),
    ] = 100,
    kinds: Annotated[
        bool,
        typer.Option(
            "--kinds/--no-kinds",
            help="Also learn the fault's kind and a spall's width (where the dataset holds what "
            "each record shows; docs/learning.md).",
        ),
    ] = True,
    kind_weight: Annotated[
        float, typer.Option("--kind-weight", help="Weight of the kind's cross-entropy in the loss.")
    ] = 0.1,
    width_weight: Annotated[
        float, typer.Option("--width-weight", help="Weight of the width's MSE in the loss.")
    ] = 0.1,
    log_rms: Annotated[
        bool,
        typer.Option(
            "--log-rms/--linear-rms",
            help="Read each frame's RMS as its logarithm: a level that spans decades (drawn "
            "noise, speed and unbalance, as in paper-robust) becomes a shift (docs/learning.md).",
        ),
    ] = False,
    experts: Annotated[
        bool,
        typer.Option(
            "--experts/--no-experts",
            help="Also train one axis-error network per fault kind on that kind's subsets "
            "alone, mixed by the kind head's probabilities: better where the conditions vary "
            "(paper-robust), at about 1.5 times the training time (docs/learning.md).",
        ),
    ] = False,
    race: Annotated[
        bool,
        typer.Option(
            "--race/--no-race",
            help="Also train the race network: which race a spall is on, from the raw window "
            "(a 1-D CNN that splits the kind head's spall probability). It needs many windows: "
            "give it more draws with --race-dataset (docs/learning.md).",
        ),
    ] = False,
    race_dataset: Annotated[
        list[Path] | None,
        typer.Option(
            "--race-dataset",
            help="A dataset of the same machine, channels and window whose spall windows "
            "train the race network alone (not the GRU); repeat for more. Needs --race.",
            show_default=False,
        ),
    ] = None,
    race_epochs: Annotated[
        int, typer.Option("--race-epochs", help="Epochs of the race network (cosine schedule).")
    ] = 20,
    stop_on: Annotated[
        StopOn,
        typer.Option(
            "--stop-on",
            help="Early stopping watches the whole validation loss (sum) or the axis error's "
            "MSE alone (mse: the kind head may overfit first without stopping the regression).",
        ),
    ] = StopOn.sum,
    average_epochs: Annotated[
        float,
        typer.Option(
            "--average-epochs",
            help="Validate and keep a moving average of the weights over about this many "
            "epochs, not the last step's weights (0: off; docs/learning.md).",
        ),
    ] = 0.0,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print the training summary as one JSON object.")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --out.")] = False,
) -> None:
    """Train the GRU axis-error model on a dataset and write a checkpoint."""
    race_files = list(race_dataset or [])
    check_outputs(
        [("--out", out, CHECKPOINT)],
        [("--dataset", d) for d in dataset] + [("--race-dataset", d) for d in race_files],
        force=force,
    )
    for name, value in (
        ("epochs", epochs),
        ("patience", patience),
        ("seed", seed),
        ("batch-size", batch_size),
        ("hidden", hidden),
        ("race-epochs", race_epochs),
        ("expert-epochs", expert_epochs),
        ("raw-expert-epochs", raw_expert_epochs),
    ):
        check_number(name, value)
    raw_kinds = raw_experts_argument(raw_experts, raw_expert_epochs)
    augment = augment_argument(augment_snr, augment_share)
    for name, weight in (("--kind-weight", kind_weight), ("--width-weight", width_weight)):
        if not 0.0 <= weight <= 1e3:
            raise ConfigError(f"{name} {weight:g}: expected a weight from 0 to 1000")
    check_threads(threads)
    if channel and len(set(channel)) != len(channel):
        twice = next(c for c in channel if channel.count(c) > 1)
        raise ConfigError(f"--channel {twice}: given twice; name each channel once")

    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import (
        AUGMENT_COPIES,
        TRAINING_COPIES,
        WORKER_BYTES,
        WORKER_COPIES,
        load_datasets,
    )
    from antpoint.ml.experts import EXPERT_KINDS
    from antpoint.ml.raw_expert_training import RawExpertConfig
    from antpoint.ml.train import (
        BatchReport,
        EpochReport,
        TrainConfig,
        auto_workers,
        check_experts,
        check_race,
        learns_kinds,
        resolve_device,
        short_name,
        subsets_argument,
        train,
        worker_count,
    )

    config = TrainConfig(
        epochs=epochs,
        patience=patience,
        batch_size=batch_size,
        seed=seed,
        input_kind=input_kind.value,
        features=features.value,
        device=device.value,
        threads=threads,
        hidden=hidden,
        kinds=kinds,
        kind_weight=kind_weight,
        width_weight=width_weight,
        log_rms=log_rms,
        stop_on=stop_on.value,
        experts=experts,
        race=race,
        race_epochs=race_epochs,
        average_epochs=average_epochs,
        expert_epochs=expert_epochs,
        wear_expert_healthy=wear_expert_healthy,
        temper_mix=temper_mix,
        raw_experts=raw_kinds,
        augment=augment,
        raw_expert_epochs=(
            RawExpertConfig.epochs if raw_expert_epochs is None else raw_expert_epochs
        ),
        # By default one process per network that can train beside the main one (each expert
        # the dataset may give, the race network), while the cores last; the training takes
        # no more than it has such networks (train.worker_count).
        workers=(
            workers
            if workers is not None
            else auto_workers(threads, (len(EXPERT_KINDS) if experts else 0) + int(race))
        ),
    )
    config.check()
    resolve_device(device.value)  # --device cuda without CUDA fails before the dataset is read
    # Progress goes to stderr; stdout carries only the result (the table, or the JSON).
    console = Console()
    progress = Console(stderr=True)
    # The workers at most (the experts are not known before the dataset is), for the memory.
    # A race network in a worker holds its spall windows there too, and they are cut in this
    # process before it starts: at most one more copy of each dataset's signals.
    beside = config.workers - 1
    race_copy = 1.0 if race and beside else 0.0
    augment_copy = AUGMENT_COPIES if augment is not None else 0.0
    data = load_datasets(
        dataset,
        subsets_argument(subset),
        channels=channel or None,
        copies=TRAINING_COPIES + (WORKER_COPIES if beside else 0.0) + race_copy + augment_copy,
        extra_bytes=beside * WORKER_BYTES,
    )
    source = " + ".join(data.paths)
    groups = check_experts(data, config)  # before any progress line: a refusal is one line
    processes = 1 + worker_count(config, groups, race)
    race_data = [
        load_datasets(
            [f],
            subsets_argument(subset),
            channels=data.channels,
            copies=TRAINING_COPIES + race_copy,
        )
        for f in race_files
    ]
    check_race(data, config, race_data)
    sizes = ", ".join(
        f"{n}: {s.train.size} train / {s.test.size} test" for n, s in data.subsets.items()
    )
    progress.print(
        f"{source}: {sizes}; {data.n_samples} samples at {data.fs:g} Hz, "
        f"channels {', '.join(data.channels)}",
        highlight=False,
    )

    if kinds and not learns_kinds(data, config):
        progress.print(
            f"{source}: no fault_visibility_db/wear_depth_um labels (built before antpoint "
            "stored what a record shows): the model learns the axis error only",
            highlight=False,
        )
    # One bar per process (lane 0 this one, 1... the workers), for the network it trains now,
    # named short so that the step count fits 80 columns. The ETA is to the last epoch that
    # network may take: an upper bound when early stopping ends it sooner ("at most").
    bar = Progress(
        TextColumn("[bold]{task.fields[network]}epoch {task.fields[epoch]}"),
        BarColumn(bar_width=None),
        MofNCompleteColumn(),
        TextColumn("steps"),
        TimeElapsedColumn(),
        TextColumn("ETA at most"),
        TimeRemainingColumn(),
        console=progress,
        transient=True,
    )
    lanes: dict[int, tuple[TaskID, str]] = {}  # lane -> its task, the network it shows

    def label(network: str) -> str:
        return f"{network}: " if network else ""

    def show(r: EpochReport) -> None:
        mark = " [green]*best[/]" if r.best else ""
        accuracy = "" if r.val_accuracy is None else f"  val_accuracy {100 * r.val_accuracy:.2f} %"
        # One line an epoch, whatever the width: a log read later, or grepped.
        bar.console.print(
            f"{label(r.network)}epoch {r.epoch:>3}/{r.epochs}  loss {r.loss:.3e}  "
            f"val_loss {r.val_loss:.3e}{accuracy}  {r.seconds:6.2f} s{mark}",
            highlight=False,
            soft_wrap=True,
        )

    def step(b: BatchReport) -> None:
        # One task per lane over every optimiser step of every epoch its network may take;
        # the lane's next network starts it again.
        if not bar.live.is_started:
            bar.start()
        if b.lane not in lanes:
            total = b.epochs * b.batches
            lanes[b.lane] = (bar.add_task("train", total=total, network="", epoch=""), b.network)
        task, network = lanes[b.lane]
        if b.done:  # a worker's network has finished: its "done" line says how
            bar.remove_task(task)
            del lanes[b.lane]
            return
        if network != b.network:
            bar.reset(task, total=b.epochs * b.batches, completed=0)
            lanes[b.lane] = (task, b.network)
        bar.update(
            task,
            completed=(b.epoch - 1) * b.batches + b.batch,
            epoch=f"{b.epoch}/{b.epochs}",
            network=label(short_name(b.network)),
        )

    def stage(line: str) -> None:
        bar.console.print(line, highlight=False)

    start = time.perf_counter()
    try:
        model = train(
            data, config, on_epoch=show, on_batch=step, on_stage=stage, race_data=race_data
        )
    finally:
        bar.stop()
    elapsed = time.perf_counter() - start
    save_model(model, out)

    t = model.meta["training"]
    if json_output:
        result = {
            "checkpoint": str(out),
            "subsets": list(model.subsets),
            "channels": list(model.spec.channels),
            "targets": list(model.targets),
            "seconds": elapsed,
            **{
                k: t[k]
                for k in (
                    "epochs_run",
                    "epochs_max",
                    "best_epoch",
                    "best_val_loss",
                    "n_fit",
                    "n_validation",
                    "n_calibration",
                    "device",
                    "average_epochs",
                    "augment",
                )
            },
            "processes": processes,
            "heads": list(model.net.head_names),
            "experts": {
                kind: info["subsets"]
                for kind, info in model.extensions.get("experts", {}).get("kinds", {}).items()
            },
            "expert_networks": expert_networks(model.extensions.get("experts")),
            "mix_temperature": mix_temperature(model.extensions.get("experts")),
            "race": _race_json(model.extensions, t.get("race")),
        }
        echo_json(result)
        return
    summary = Table(title=f"trained on {', '.join(model.subsets)}")
    summary.add_column("", justify="left")
    summary.add_column("", justify="right")
    for k, v in (
        ("epochs run", f"{t['epochs_run']} of {t['epochs_max']}"),
        ("best epoch", str(t["best_epoch"])),
        ("best validation loss", f"{t['best_val_loss']:.3e}"),
        ("weights", weights_text(t["average_epochs"])),
        ("more noise", augment_text(t["augment"]).removeprefix("; ") or "none"),
        (
            "fit / validation / calibration cases",
            f"{t['n_fit']} / {t['n_validation']} / {t.get('n_calibration', 0)}",
        ),
        ("heads", ", ".join(model.net.head_names)),
        ("experts", _experts_text(model.extensions)),
        ("mix temperature", mix_temperature_text(mix_temperature(model.extensions.get("experts")))),
        ("race network", race_text(race_summary(model.extensions.get("race")))),
        ("device", t["device"]),
        (
            "processes",
            f"{processes} (the experts beside the main network)" if processes > 1 else "1",
        ),
        ("time", f"{elapsed:.1f} s"),
        ("checkpoint", str(out)),
    ):
        summary.add_row(k, v)
    console.print(summary)


def _experts_text(extensions: dict) -> str:
    kinds = extensions.get("experts", {}).get("kinds", {})
    if not kinds:
        return "none"
    networks = expert_networks(extensions.get("experts"))
    return ", ".join(
        f"{k} ({', '.join(v['subsets'])}{'; raw window' * (networks[k] == 'raw_window')})"
        for k, v in kinds.items()
    )


def raw_experts_argument(text: str | None, epochs: int | None) -> tuple[str, ...]:
    """``--raw-experts wear,outer`` as the kinds, in their order; ``--raw-expert-epochs``
    needs it."""
    if text is None:
        if epochs is not None:
            raise ConfigError(
                "--raw-expert-epochs: only the raw-window experts read it; add --raw-experts, "
                "or drop --raw-expert-epochs"
            )
        return ()
    kinds = tuple(k.strip() for k in text.split(","))
    if not all(kinds):
        raise ConfigError(f"--raw-experts {text!r}: give kinds such as wear,outer")
    return kinds


def augment_argument(text: str | None, share: float | None) -> NoiseAugment | None:
    """``--augment-snr 0,10`` and ``--augment-share`` as the augmentation (checked), or None;
    ``--augment-share`` needs ``--augment-snr``."""
    if text is None:
        if share is not None:
            raise ConfigError(
                "--augment-share: only the augmentation reads it; add --augment-snr, or drop "
                "--augment-share"
            )
        return None
    lo, hi = parse_pair("--augment-snr", text)
    augment = NoiseAugment((lo, hi), NoiseAugment.share if share is None else share)
    augment.check()
    return augment


def _race_json(extensions: dict, verdict: dict | None) -> dict | None:
    """The race network's training in brief; where it was left out, why (its validation
    accuracy against the kind head's); None without --race."""
    summary = race_summary(extensions.get("race"))
    if summary is None:
        return None if verdict is None else dict(verdict)
    return {"attached": True, **summary}
