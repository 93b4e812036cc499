"""The evaluation figure: predicted against true per subset (paper Figs. 20-22), loss curves;
the confusion matrix of the fault's kind."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from antpoint.atomic import save_figure
from antpoint.ml.evaluate import Evaluation


def plot_evaluation(
    result: Evaluation, history: dict, path: str | Path, target_index: int = 0
) -> Path:
    """Write the figure atomically (hidden sibling, then rename); return the path.

    Per subset: the test cases sorted by their true axis error, the truth as a line and the GRU
    (and baseline) predictions as points, as the paper draws them. Last panel: training and
    validation loss per epoch, from the checkpoint's history.
    """
    from matplotlib.figure import Figure

    p = Path(path)
    n = len(result.subsets) + 1
    fig = Figure(figsize=(4.2 * n, 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n))
    name = result.targets[target_index]
    for ax, (sub, r) in zip(axes, result.subsets.items()):
        order = np.argsort(r.y_true[:, target_index])
        x = np.arange(order.size)
        ax.plot(x, r.y_true[order, target_index], color="tab:blue", label="true")
        ax.plot(x, r.y_pred[order, target_index], ".", color="tab:red", ms=3, label="GRU")
        if r.baseline_pred is not None:
            ax.plot(
                x, r.baseline_pred[order, target_index], ".", color="0.6", ms=2, label="baseline"
            )
        m = r.metrics(target_index)
        ax.set(
            title=f"{sub}: RMSE {m['rmse_arcsec']:.3g}, R² {m['r2']:.4f}",
            xlabel="test case (sorted by true value)",
            ylabel=f"{name} (arcsec)",
        )
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    ax = axes[-1]
    loss, val = history.get("loss", []), history.get("val_loss", [])
    epochs = np.arange(1, len(loss) + 1)
    if len(loss):
        ax.semilogy(epochs, loss, label="training")
        ax.semilogy(epochs, val, label="validation")
        ax.legend(fontsize="small")
    with_heads = "val_kind_ce" in history
    ax.set(
        title="loss (scaled target" + (", + kind and width terms)" if with_heads else ", MSE)"),
        xlabel="epoch",
        ylabel="loss",
    )
    ax.grid(alpha=0.3)

    save_figure(fig, p)
    return p


def plot_confusion(classification: dict, path: str | Path, title: str | None = None) -> Path:
    """The confusion matrix of ``evaluate --json``'s ``classification`` entry: counts, each
    row shaded by its share of the kind shown, the recall per row. Written atomically."""
    from matplotlib.figure import Figure

    p = Path(path)
    classes = classification["classes"]
    counts = np.asarray(classification["confusion_matrix"]["counts"], dtype=float)
    share = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1.0)
    fig = Figure(figsize=(5.2, 4.4), layout="constrained")
    ax = fig.subplots()
    ax.imshow(share, cmap="Blues", vmin=0.0, vmax=1.0)
    for i in range(len(classes)):
        for j in range(len(classes)):
            ax.text(j, i, f"{int(counts[i, j])}", ha="center", va="center",
                    color="white" if share[i, j] > 0.5 else "black")  # fmt: skip
    recall = classification["recall"]
    ax.set_xticks(range(len(classes)), classes)
    ax.set_yticks(
        range(len(classes)),
        [f"{c}\n{recall[c]:.2%}" if recall.get(c) is not None else c for c in classes],
    )
    acc = classification.get("accuracy")
    ax.set(
        xlabel="predicted",
        ylabel="shown by the record (recall)",
        title=title or (f"fault kind, accuracy {acc:.2%}" if acc is not None else "fault kind"),
    )
    save_figure(fig, p)
    return p
