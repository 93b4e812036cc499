"""``antpoint dataset build`` and ``antpoint dataset info``: the S1/S2/S3 training datasets.

The commands parse options, call :mod:`antpoint.dataset` and render with rich: a progress bar
(cases/s, ETA) while building, tables for the summary.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from antpoint.cli.app import app
from antpoint.cli.options import HDF5, Executor, check_outputs, check_threads, echo_json
from antpoint.errors import AntpointError, Interrupted

dataset_app = typer.Typer(
    name="dataset",
    help="Build the simulated datasets (S1 inner race, S2 outer race, S3 wear) and summarise them.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)
app.add_typer(dataset_app, name="dataset")

console = Console()
err_console = Console(stderr=True)


class _CasesPerSecond(ProgressColumn):
    """Rich's speed estimate, in cases per second."""

    def render(self, task) -> Text:
        speed = task.finished_speed or task.speed
        return Text(
            "- cases/s" if speed is None else f"{speed:,.0f} cases/s", style="progress.data.speed"
        )


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


EXAMPLES_BUILD = """
Examples:

  antpoint dataset build --out paper.h5

  antpoint dataset build --spec paper --scale 0.01 --out demo.h5

  antpoint dataset build --out paper.h5 --resume

  antpoint dataset build --spec paper --subset S1,S2 --seed 11 --out spall_s11.h5

  antpoint dataset build --spec my_spec.toml --out big.h5 --executor dask --scheduler tcp://host:8786
"""


@dataset_app.command("build", epilog=EXAMPLES_BUILD)
def build(
    out: Annotated[
        Path,
        typer.Option("--out", "-o", help="The dataset file to write (.h5).", show_default=False),
    ],
    spec: Annotated[
        str, typer.Option("--spec", help="A built-in spec ('paper') or a spec TOML file.")
    ] = "paper",
    scale: Annotated[
        float, typer.Option("--scale", help="Multiply every case count (e.g. 0.01 for a demo).")
    ] = 1.0,
    seed: Annotated[int | None, typer.Option("--seed", help="Override the spec's seed.")] = None,
    subset: Annotated[
        str | None,
        typer.Option(
            "--subset",
            help="Build only these subsets of the spec (comma list, e.g. S1,S2: spall windows "
            "for train --race-dataset in half the time).",
            show_default=False,
        ),
    ] = None,
    threads: Annotated[
        int | None,
        typer.Option(
            "--threads",
            help="Simulator threads (default: all cores; with --executor dask, 1 per task).",
        ),
    ] = None,
    chunk: Annotated[
        int,
        typer.Option("--chunk", help="Cases per simulator call (the unit of progress and resume)."),
    ] = 256,
    resume: Annotated[
        bool, typer.Option("--resume", help="Complete the interrupted build of OUT (OUT.partial).")
    ] = False,
    force: Annotated[
        bool,
        typer.Option(
            "--force", help="Overwrite an existing OUT; without --resume, also discard OUT.partial."
        ),
    ] = False,
    executor: Annotated[
        Executor,
        typer.Option(
            "--executor",
            help="Where the chunks run: this process, or a Dask cluster (see docs/dask.md).",
        ),
    ] = Executor.local,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help=(
                "With --executor dask: a running scheduler (tcp://HOST:PORT); "
                "default: a LocalCluster here."
            ),
            show_default=False,
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            help=(
                "With --executor dask and no --scheduler: LocalCluster worker processes "
                "(default 2)."
            ),
            show_default=False,
        ),
    ] = None,
) -> None:
    """Simulate every case of a spec and write the HDF5 dataset file (see docs/dataset_format.md).

    With --executor dask each chunk is a task on a Dask cluster; the file is the same.
    """
    from antpoint.dataset import build_dataset, load_spec, partial_path, scaled, with_seed
    from antpoint.dataset.executors import make_executor
    from antpoint.dataset.spec import BUILTIN_SPECS, only

    # An existing OUT is the builder's to judge (--resume of a complete file is no error).
    spec_file = None if spec in BUILTIN_SPECS else Path(spec)
    check_outputs([("--out", out, HDF5)], [("--spec", spec_file)], force=force or resume)
    check_threads(threads)
    check_threads(workers, "--workers")
    the_spec = scaled(load_spec(spec), scale)
    if seed is not None:
        the_spec = with_seed(the_spec, seed)
    if subset is not None:
        the_spec = only(the_spec, subset)
    # Checked (and dask imported) before the bar: a wrong option is one line, nothing started.
    try:
        the_executor = make_executor(executor.value, scheduler, workers)
    except AntpointError as exc:
        # Printed here without markup: the entry point's rich markup would swallow the
        # "[dask]" of "pip install 'antpoint[dask]'".
        err_console.print(Text.assemble(("error:", "bold red"), f" {exc}"), soft_wrap=True)
        raise typer.Exit(1) from None

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        _CasesPerSecond(),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    # The bar starts with the first progress call, so that a spec or file error found before
    # any work prints its one line without an empty bar above it.
    bar = Progress(*columns, console=err_console)
    task = bar.add_task("starting", total=the_spec.total_cases)
    done = [0]

    def on_progress(p) -> None:
        if not bar.live.is_started:  # the first call says how many cases a resume found done
            bar.reset(task, total=p.total, completed=p.done)
            bar.start()
        bar.update(task, completed=p.done, description=p.subset)
        done[0] = p.done

    try:
        report = build_dataset(
            the_spec,
            out,
            threads=threads,
            chunk=chunk,
            resume=resume,
            force=force,
            progress=on_progress,
            executor=the_executor,
        )
    except KeyboardInterrupt:
        # Said on one line with what was kept; the entry point exits with status 130 (143
        # after SIGTERM), so that `build && train` stops here.
        bar.stop()
        partial = partial_path(out)
        if not partial.exists():
            raise Interrupted("") from None
        raise Interrupted(
            f"{done[0]} of {the_spec.total_cases} cases are saved in {partial}; run the same "
            "command with --resume to complete it"
        ) from None
    finally:
        bar.stop()

    table = Table(title=f"{report.path}", title_justify="left")
    for col in ("subset", "cases", "ok", "dropped", "retried", "train", "test"):
        table.add_column(col, justify="right" if col != "subset" else "left")
    for s in report.subsets:
        table.add_row(
            s.name, *(str(v) for v in (s.cases, s.ok, s.dropped, s.retried, s.train, s.test))
        )
    console.print(table)
    if report.already_complete:
        console.print("already complete: nothing to do", highlight=False)
        return
    rate = report.computed / report.wall_s if report.wall_s > 0 else float("nan")
    console.print(
        f"{report.computed} cases simulated in {report.wall_s:.1f} s ({rate:,.0f} cases/s)"
        + (f", {report.resumed} resumed from the partial file" if report.resumed else ""),
        highlight=False,
    )


EXAMPLES_INFO = """
Examples:

  antpoint dataset info paper.h5

  antpoint dataset info paper.h5 --json
"""


@dataset_app.command("info", epilog=EXAMPLES_INFO)
def info(
    file: Annotated[
        Path,
        typer.Argument(help="A dataset file (or an interrupted OUT.partial).", show_default=False),
    ],
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of tables.")
    ] = False,
    show_spec: Annotated[
        bool, typer.Option("--spec/--no-spec", help="Print the spec the file was built from.")
    ] = True,
) -> None:
    """Subsets, case counts, label statistics and the spec of a dataset file."""
    from antpoint.dataset import dataset_info

    summary = dataset_info(file)
    if json_output:
        echo_json(summary)
        return
    state = "complete" if summary["complete"] else "[bold yellow]incomplete[/] (resume the build)"
    console.print(
        f"[bold]{summary['file']}[/]: {state}; spec {summary['spec_name']!r}, "
        f"seed {summary['seed']}, "
        f"antpoint {summary['antpoint_version']}, format {summary['format_version']}",
        highlight=False,
    )
    machine = summary.get("machine")
    if machine:
        console.print(
            f"machine: {machine['description'] or machine['preset']}; "
            f"{machine['n_balls']} balls of "
            f"{machine['ball_diameter_mm']:g} mm on {machine['pitch_diameter_mm']:g} mm, "
            f"{machine['speed_rpm']:g} r/min, L = {machine['support_distance_m']:g} m "
            f"(config sha256 {str(machine['config_sha256'])[:12]})",
            highlight=False,
            markup=False,
        )
    counts = Table(title="subsets", title_justify="left")
    for col in ("subset", "kind", "cases", "ok", "dropped", "pending", "train", "test", "signals"):
        counts.add_column(
            col, justify="left" if col in ("subset", "kind") else "right", no_wrap=True
        )
    labels = Table(
        title="labels over the ok cases (arcsec; fault_visibility_db dB, wear_depth_um um): "
        "min / mean / max",
        title_justify="left",
    )
    for col in ("subset", "label", "min", "mean", "max"):
        labels.add_column(col, justify="left" if col in ("subset", "label") else "right")
    for name, s in summary["subsets"].items():
        counts.add_row(
            name,
            str(s["kind"]),
            *(
                str(s[k]) if s[k] is not None else "-"
                for k in ("cases", "ok", "dropped", "pending", "train", "test")
            ),
            " x ".join(map(str, s["signals_shape"])),
        )
        channels = ", ".join(s["channels"] or [])
        for label, st in s["labels"].items():
            labels.add_row(name, label, _fmt(st["min"]), _fmt(st["mean"]), _fmt(st["max"]))
    console.print(counts)
    console.print(
        f"signals: cases x samples x channels ({channels}), float32 m/s^2", highlight=False
    )
    console.print(labels)
    if show_spec and summary["spec"]:
        console.print("[bold]spec[/]")
        console.print(summary["spec"], highlight=False, markup=False)
