"""``antpoint evaluate``: RMSE and R^2 of a checkpoint on a dataset's held-out split.

Loads the model (:mod:`antpoint.ml.checkpoint`), the subsets it was trained on with its
channels and targets, scores it beside the gradient-boosting baseline
(:mod:`antpoint.ml.evaluate`) and renders a table, JSON or a plot. A model with the kind and
width heads (:mod:`antpoint.ml.kinds`) is also scored on the fault's kind and width: the
``classification`` entries (:func:`add_classification`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from antpoint.cli.app import app
from antpoint.cli.options import IMAGE, check_outputs, check_threads, echo_json
from antpoint.errors import ModelError

EXAMPLES_EVALUATE = """
Examples:

  antpoint evaluate --model s1.pt --dataset paper.h5

  antpoint evaluate --model model.pt --dataset paper.h5 --json --plot evaluate.png

  antpoint evaluate --model model.pt --dataset paper.h5 --confusion confusion.png
"""


@app.command("evaluate", epilog=EXAMPLES_EVALUATE)
def evaluate_command(
    model_path: Annotated[
        Path, typer.Option("--model", help="Checkpoint from antpoint train.", show_default=False)
    ],
    dataset: Annotated[
        Path, typer.Option("--dataset", help="Dataset HDF5 file.", show_default=False)
    ],
    subset: Annotated[
        str | None,
        typer.Option(
            "--subset",
            help="Subsets to score, e.g. S1 or S1,S2 (default: those the model was trained on).",
        ),
    ] = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of a table.")
    ] = False,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot", help="Write predicted-against-true and the loss curves to this image."
        ),
    ] = None,
    confusion: Annotated[
        Path | None,
        typer.Option(
            "--confusion",
            help="Write the fault kind's confusion matrix (counts, recall per kind) to this "
            "image; for a model with the kind head.",
        ),
    ] = None,
    baseline: Annotated[
        bool,
        typer.Option(
            "--baseline/--no-baseline", help="Fit and score the gradient-boosting baseline."
        ),
    ] = True,
    threads: Annotated[
        int | None, typer.Option("--threads", help="CPU threads for torch and the baseline.")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing --plot or --confusion.")
    ] = False,
) -> None:
    """RMSE, R^2, interval coverage and fault-kind accuracy on the held-out test split.

    Per subset, for the GRU and a gradient-boosting baseline; the coverage of the calibrated
    90 % interval (coverage_90); the kind and width heads' accuracy and confusion matrix
    (classification) where the model has them."""
    check_outputs(
        [("--plot", plot, IMAGE), ("--confusion", confusion, IMAGE)],
        [("--model", model_path), ("--dataset", dataset)],
        force=force,
    )
    check_threads(threads)
    import torch

    from antpoint.ml.checkpoint import load_model
    from antpoint.ml.data import EVALUATE_COPIES, load_datasets
    from antpoint.ml.evaluate import calibration_metrics, evaluate, kind_given_metrics
    from antpoint.ml.train import subsets_argument

    if threads is not None:
        torch.set_num_threads(threads)
    model = load_model(model_path)
    if confusion is not None and model.fault_heads is None:
        raise ModelError(f"--confusion: {model_path} has no kind head (trained with --no-kinds)")
    wanted = subsets_argument(subset) if subset is not None else list(model.subsets)
    data = load_datasets(
        [dataset],
        wanted,
        channels=model.spec.channels,
        targets=model.targets,
        copies=EVALUATE_COPIES,
    )
    if not math.isclose(data.fs, model.spec.fs) or data.n_samples != model.spec.window_samples:
        raise ModelError(
            f"{model_path}: the model reads {model.spec.window_samples} samples at "
            f"{model.spec.fs:g} Hz, the dataset holds {data.n_samples} at {data.fs:g} Hz"
        )
    result = evaluate(model, data, baseline=baseline, threads=threads)

    j = model.target_index()
    subsets: dict[str, dict] = {}
    out: dict[str, Any] = {
        "model": str(model_path),
        "dataset": str(dataset),
        "target": model.targets[j],
        "trained_on": list(model.subsets),
        "subsets": subsets,
    }
    for name, r in result.subsets.items():
        entry = r.metrics(j)
        windows = data.subsets[name].signals[r.test_idx]
        entry.update(calibration_metrics(model, r, windows, j))
        given = kind_given_metrics(model, data.subsets[name], r, windows, j)
        if given is not None:  # a model with experts: the subset as predict --kind reads it
            entry["kind_given"] = given
        if len(model.targets) > 1:
            entry["targets"] = {t: r.metrics(k) for k, t in enumerate(model.targets)}
        subsets[name] = entry

    classified = add_classification(model, data, out, result)
    if confusion is not None and "classification" not in out:
        raise ModelError(
            f"--confusion: {model_path} has no kind head, or {dataset} lacks the labels of "
            "what each record shows: there is no confusion matrix to draw"
        )

    if plot is not None:
        from antpoint.ml.plotting import plot_evaluation

        plot_evaluation(result, model.history, plot, target_index=j)
    if confusion is not None:
        from antpoint.ml.plotting import plot_confusion

        c = out["classification"]
        title = f"{model_path.name} on {dataset.name}\nfault kind, accuracy {c['accuracy']:.2%}"
        plot_confusion(c, confusion, title)
    if json_output:
        echo_json(out)
        return
    table = Table(title=f"{model_path.name} on {dataset.name}: {out['target']} on the test split")
    for col in (
        "subset",
        "test cases",
        "GRU RMSE (arcsec)",
        "GRU R²",
        "baseline RMSE (arcsec)",
        "baseline R²",
        "90 % interval coverage",
    ):
        table.add_column(col, justify="left" if col == "subset" else "right")
    from antpoint.ml.evaluate import r2_text

    for name, e in subsets.items():
        b = e.get("baseline")
        spread = e.get("label_std_arcsec")
        table.add_row(
            name,
            str(e["n_test"]),
            f"{e['rmse_arcsec']:.4g}",
            r2_text(e["r2"], spread),
            f"{b['rmse_arcsec']:.4g}" if b else "-",
            r2_text(b["r2"], spread) if b else "-",
            f"{e['coverage_90']:.3f}" if e.get("coverage_90") is not None else "-",
        )
    Console().print(table)
    given_lines = [
        f"{name} ({e['kind_given']['kind']}) R² {e['kind_given']['r2']:.4f}"
        + (
            f", coverage {e['kind_given']['coverage_90']:.3f}"
            if e["kind_given"].get("coverage_90") is not None
            else ""
        )
        for name, e in subsets.items()
        if e.get("kind_given")
    ]
    if given_lines:
        Console().print(
            "with the kind given (predict --kind, each subset's own expert): "
            + "; ".join(given_lines),
            highlight=False,
        )
    if classified:
        print_classification(out)


def add_classification(model, data, out: dict, evaluation=None) -> bool:
    """Add the kind and width scores to ``out``: ``classification`` at the top level and
    ``subsets.<S>.classification``; False (nothing added) for a model without the heads or a
    dataset without the kind labels."""
    from antpoint.ml.evaluate import classification_metrics, classify

    c = classify(model, data, evaluation)
    if c is None:
        return False
    top, per_subset = classification_metrics(c)
    out["classification"] = top
    for name, entry in per_subset.items():
        out["subsets"][name]["classification"] = entry
    return True


def print_classification(out: dict) -> None:
    c = out["classification"]
    console = Console()
    classes = c["classes"]
    acc = c["accuracy"]
    console.print(
        f"fault kind on the test split: accuracy {acc:.4f} over {c['n']} cases"
        if acc is not None
        else "fault kind: no case whose kind is clear",
        highlight=False,
    )
    table = Table(title="confusion matrix (rows: the kind the record shows; columns: predicted)")
    table.add_column("shown", justify="left")
    for k in classes:
        table.add_column(k, justify="right")
    table.add_column("recall", justify="right")
    for k, row in zip(classes, c["confusion_matrix"]["counts"]):
        r = c["recall"][k]
        table.add_row(k, *(str(n) for n in row), "-" if r is None else f"{r:.4f}")
    console.print(table)
    amb = c["ambiguous"]
    if amb["n"]:
        said = ", ".join(f"{k} {n}" for k, n in amb["predicted"].items() if n)
        console.print(
            f"{amb['n']} ambiguous case(s) (between the rule's bounds) predicted as: {said}",
            highlight=False,
        )
    widths = [
        f"{name} {e['classification']['defect_width_rmse_mm']:.3g} mm"
        for name, e in out["subsets"].items()
        if e.get("classification", {}).get("defect_width_rmse_mm") is not None
    ]
    if widths:
        console.print(f"defect width RMSE: {', '.join(widths)}", highlight=False)
