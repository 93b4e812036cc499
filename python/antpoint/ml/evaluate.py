"""RMSE and R^2 of a trained model on the held-out test split, beside a non-deep baseline.

For each subset, the model predicts the cases of ``split/test`` (never seen in training). The
baseline is a histogram gradient-boosting regressor (scikit-learn) fitted on the *same* input
sequences - the same features, flattened over the frames, standardised with the model's own
training statistics - and on the same training cases the model was trained on (the whole
stored training split of the same subsets), then scored on the same test cases. So the gap
between the two is what the recurrent network adds, not a difference of data.

Gradient boosting, not ridge: the axis error is a non-linear function of the features (it
saturates with defect size, peaks at a position), and a linear baseline would make any
non-linear model look good.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from antpoint.ml.data import Dataset
from antpoint.ml.inputs import build_inputs
from antpoint.ml.predictor import Model, predict_with_heads

if TYPE_CHECKING:
    from antpoint.ml.calibration import Calibration

BASELINE_NAME = "hist_gradient_boosting"


def rmse(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(y_pred) - np.asarray(y_true)) ** 2)))


def r2(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    """Coefficient of determination 1 - SS_res / SS_tot (NaN when the truth is constant)."""
    y_true = np.asarray(y_true, dtype=float)
    ss_tot = float(np.sum((y_true - y_true.mean()) ** 2))
    ss_res = float(np.sum((np.asarray(y_pred) - y_true) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


#: Below this spread of a subset's labels (arcsec) R^2 says nothing (a healthy subset's axis
#: errors all lie within a few thousandths of an arcsecond): the table shows n/a, the RMSE stays.
FLAT_LABELS_ARCSEC = 0.01


def r2_text(r2_value: float, label_std: float | None) -> str:
    """R^2 for a table: n/a where the labels are flat (:data:`FLAT_LABELS_ARCSEC`)."""
    if label_std is not None and label_std < FLAT_LABELS_ARCSEC:
        return "n/a"
    return f"{r2_value:.4f}"


@dataclass
class SubsetResult:
    """Test-split results of one subset, per target (columns in model.targets order)."""

    name: str
    test_idx: np.ndarray
    y_true: np.ndarray  # (n_test, targets)
    y_pred: np.ndarray
    baseline_pred: np.ndarray | None
    baseline_train_idx: np.ndarray | None  # the training cases the baseline was fitted on
    #: Every head's raw output on the test windows (the network's one pass; the kind and
    #: width heads are scored from it by :func:`classify`).
    heads: dict[str, np.ndarray] | None = None
    #: The model's inputs of the test windows, as the network read them (the interval's
    #: features and the experts read them again without rebuilding them).
    inputs: np.ndarray | None = None

    def metrics(self, j: int = 0) -> dict:
        out: dict[str, object] = {
            "n_test": int(self.y_true.shape[0]),
            "rmse_arcsec": rmse(self.y_true[:, j], self.y_pred[:, j]),
            "r2": r2(self.y_true[:, j], self.y_pred[:, j]),
            "label_std_arcsec": float(np.std(self.y_true[:, j])) if self.y_true.size else None,
        }
        if self.baseline_pred is not None:
            out["baseline"] = {
                "name": BASELINE_NAME,
                "rmse_arcsec": rmse(self.y_true[:, j], self.baseline_pred[:, j]),
                "r2": r2(self.y_true[:, j], self.baseline_pred[:, j]),
            }
        return out


@dataclass
class Evaluation:
    targets: tuple[str, ...]
    subsets: dict[str, SubsetResult] = field(default_factory=dict)


def _flat(model: Model, signals: np.ndarray, inputs: np.ndarray | None = None) -> np.ndarray:
    """The baseline's features: the standardised network inputs of ``signals``, flattened
    (``inputs``: those inputs where the caller has them)."""
    z = model.norm.standardise(build_inputs(signals, model.spec) if inputs is None else inputs)
    return z.reshape(z.shape[0], -1)


def fit_baseline(x_train: np.ndarray, y_train: np.ndarray, seed: int = 0) -> list:
    """One gradient-boosting regressor per target, fixed settings, no internal early stopping
    (which would draw its own random validation part)."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    models = []
    for j in range(y_train.shape[1]):
        m = HistGradientBoostingRegressor(
            max_iter=300, learning_rate=0.1, early_stopping=False, random_state=seed
        )
        models.append(m.fit(x_train, y_train[:, j]))
    return models


def evaluate(
    model: Model,
    data: Dataset,
    *,
    baseline: bool = True,
    seed: int = 0,
    threads: int | None = None,
) -> Evaluation:
    """Score ``model`` on the test split of every subset in ``data``.

    ``data`` must hold the model's channels and targets (load it with them). The baseline is
    fitted once on the pooled training splits of all subsets in ``data`` - for a model trained
    on those subsets, exactly its training cases. ``threads`` caps the baseline's OpenMP
    threads (scikit-learn's own threadpoolctl); None leaves them alone.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=threads):
        return _evaluate(model, data, baseline, seed)


def _evaluate(model: Model, data: Dataset, baseline: bool, seed: int) -> Evaluation:
    result = Evaluation(tuple(model.targets))
    base = None
    if baseline:
        x_tr = np.concatenate([_flat(model, s.signals[s.train]) for s in data.subsets.values()])
        y_tr = np.concatenate([s.labels[s.train] for s in data.subsets.values()])
        base = fit_baseline(x_tr, y_tr, seed)
    for name, sub in data.subsets.items():
        windows = sub.signals[sub.test]
        inputs = build_inputs(windows, model.spec)
        y_pred, heads = predict_with_heads(model, inputs, windows=windows)
        b_pred = None
        if base is not None:
            x_te = _flat(model, windows, inputs)
            b_pred = np.stack([m.predict(x_te) for m in base], axis=-1)
        result.subsets[name] = SubsetResult(
            name,
            sub.test.copy(),
            sub.labels[sub.test],
            y_pred,
            b_pred,
            sub.train.copy() if baseline else None,
            heads,
            inputs,
        )
    return result


def calibration_metrics(
    model: Model, result: SubsetResult, windows: np.ndarray | None = None, j: int = 0
) -> dict[str, float | None]:
    """How the checkpoint's calibrated 90 % interval does on a subset's test cases
    (``windows``, their signals, for the localized interval): ``coverage_90``, the share whose
    true value lies inside its interval (0.9 is the goal), and the interval's mean width. None
    where the model carries no calibration for this target (:mod:`antpoint.ml.calibration`)."""
    from antpoint.ml.calibration import Calibration

    cal = Calibration.from_model(model)
    return _coverage(model, cal, result.y_pred[:, j], result, windows, j)


def _coverage(
    model: Model,
    cal: Calibration | None,
    predicted: np.ndarray,
    result: SubsetResult,
    windows: np.ndarray | None,
    j: int,
) -> dict[str, float | None]:
    from antpoint.ml.calibration import non_negative_targets
    from antpoint.ml.ood import model_features

    if cal is None or cal.target != model.targets[j]:
        return {"coverage_90": None, "interval_90_mean_width_arcsec": None}
    pred = np.maximum(predicted, 0.0) if non_negative_targets(model)[j] else predicted
    q = None
    if windows is not None and cal.localized:
        # The features of the model's own inputs, as training calibrated and predict reads them.
        features = model_features(model, windows, _inputs(model, result, windows))
        q = cal.local_quantiles(features)
    iv = cal.interval(pred, q)
    truth = result.y_true[:, j]
    inside = (truth >= iv[:, 0]) & (truth <= iv[:, 1])
    return {
        "coverage_90": float(inside.mean()) if inside.size else None,
        "interval_90_mean_width_arcsec": float(np.mean(iv[:, 1] - iv[:, 0])),
    }


def kind_given_metrics(
    model: Model, subset: Any, result: SubsetResult, windows: np.ndarray, j: int = 0
) -> dict[str, Any] | None:
    """A subset's test cases as ``predict --kind`` reads them, its fault kind given: the RMSE,
    R^2 and the coverage of the expert's own interval (``evaluate --json``:
    ``subsets.<S>.kind_given``). None where the model has no expert for the subset's kind, or
    where no case of it shows that kind (a healthy subset built as zero wear: its kind is
    none, which has no expert)."""
    from antpoint.ml.kinds import has_kind_labels, shows_its_kind

    experts = model.experts
    kind = subset.fault_kind
    heads = getattr(model, "fault_heads", None)
    if experts is None or heads is None or kind not in experts.experts:
        return None
    if has_kind_labels(subset.all_labels) and not shows_its_kind(
        kind, subset.all_labels, heads.rule
    ):
        return None
    expert = experts.experts[kind]
    predicted = expert.predict(_inputs(model, result, windows), windows)[:, j]
    truth = result.y_true[:, j]
    return {
        "kind": kind,
        "rmse_arcsec": rmse(truth, predicted),
        "r2": r2(truth, predicted),
        **_coverage(model, expert.calibration, predicted, result, windows, j),
    }


def _inputs(model: Model, result: SubsetResult, windows: np.ndarray) -> np.ndarray:
    """The test windows' model inputs: those :func:`evaluate` kept, or built from ``windows``."""
    if result.inputs is None:
        return build_inputs(windows, model.spec)
    if result.inputs.shape[0] != windows.shape[0]:
        raise ValueError(
            f"{result.name}: {windows.shape[0]} windows but {result.inputs.shape[0]} kept inputs; "
            "cut every per-window field of the result alike"
        )
    return result.inputs


# ------------------------------------------------------------------ the fault's kind and width


@dataclass
class SubsetClassification:
    """One subset's test cases: the kind each shows (-1 ambiguous) and the one predicted, the
    true and predicted spall widths (NaN where the case's kind is not a spall that shows)."""

    name: str
    true_kind: np.ndarray  # (n_test,) index into classes, -1 ambiguous
    pred_kind: np.ndarray  # (n_test,)
    probability: np.ndarray  # (n_test,) of the predicted kind
    true_width: np.ndarray  # (n_test,) mm
    pred_width: np.ndarray | None  # (n_test,) mm, the width head's output on every case


@dataclass
class Classification:
    classes: tuple[str, ...]
    rule: dict
    subsets: dict[str, SubsetClassification] = field(default_factory=dict)


def classify(
    model: Model, data: Dataset, evaluation: Evaluation | None = None
) -> Classification | None:
    """The kind (and width) head on the test split of every subset, against the kind each
    case's record shows by the rule the model learnt with; None for a model without the heads
    or a dataset without the kind labels. With the :func:`evaluate` of the same model and
    data, its heads' outputs are used rather than run again."""
    from antpoint.ml.kinds import (
        KIND_HEAD,
        SPALL_KINDS,
        WIDTH_HEAD,
        WIDTH_PARAM,
        has_kind_labels,
        kind_labels,
        softmax,
    )

    heads = getattr(model, "fault_heads", None)
    if heads is None or not all(has_kind_labels(s.all_labels) for s in data.subsets.values()):
        return None
    result = Classification(heads.classes, heads.rule.to_dict())
    for name, sub in data.subsets.items():
        kinds = kind_labels(sub.fault_kind, sub.all_labels, heads.rule)[sub.test]
        done = evaluation.subsets.get(name) if evaluation is not None else None
        raw = done.heads if done is not None and done.heads else None
        if raw is None:
            windows = sub.signals[sub.test]
            raw = predict_with_heads(model, build_inputs(windows, model.spec), windows=windows)[1]
        probs = softmax(raw[KIND_HEAD])
        spall = np.isin(kinds, [heads.classes.index(k) for k in SPALL_KINDS])
        width = sub.params.get(WIDTH_PARAM, np.full(sub.signals.shape[0], np.nan))[sub.test]
        result.subsets[name] = SubsetClassification(
            name,
            kinds,
            np.argmax(probs, axis=1),
            probs.max(axis=1),
            np.where(spall, width, np.nan),
            heads.unscale_width(raw[WIDTH_HEAD]) if heads.has_width else None,
        )
    return result


def recall_and_matrix(
    classes: tuple[str, ...], true: np.ndarray, pred: np.ndarray
) -> tuple[dict[str, float | None], list[list[int]]]:
    """Recall per class (None where a class has no case) and the confusion matrix, rows the
    true class and columns the predicted one, of kind indices ``true`` and ``pred``."""
    k = len(classes)
    matrix = np.zeros((k, k), dtype=np.int64)
    np.add.at(matrix, (true, pred), 1)
    recall = {
        c: (float(matrix[i, i] / matrix[i].sum()) if matrix[i].sum() else None)
        for i, c in enumerate(classes)
    }
    return recall, matrix.tolist()


def classification_metrics(c: Classification) -> tuple[dict, dict[str, dict]]:
    """The ``classification`` entries of ``evaluate --json``: the top level (accuracy over
    every subset's test cases whose kind is not ambiguous, recall per kind, the confusion
    matrix, rows the kind shown and columns the kind predicted, the ambiguous cases and how they
    were classified, the width's RMSE) and one entry per subset (accuracy, width RMSE)."""
    true = np.concatenate([s.true_kind for s in c.subsets.values()])
    pred = np.concatenate([s.pred_kind for s in c.subsets.values()])
    known = true >= 0
    recall, matrix = recall_and_matrix(c.classes, true[known], pred[known])
    ambiguous = np.bincount(pred[~known], minlength=len(c.classes))

    def width_rmse(subs) -> float | None:
        t = np.concatenate([s.true_width for s in subs])
        p = [s.pred_width for s in subs]
        if any(x is None for x in p):
            return None
        q = np.concatenate(p)
        shown = np.isfinite(t)
        return rmse(t[shown], q[shown]) if shown.any() else None

    top = {
        "classes": list(c.classes),
        "n": int(known.sum()),
        "accuracy": float(np.mean(true[known] == pred[known])) if known.any() else None,
        "recall": recall,
        "confusion_matrix": {"rows": "shown", "columns": "predicted", "counts": matrix},
        "ambiguous": {
            "n": int((~known).sum()),
            "predicted": {k: int(n) for k, n in zip(c.classes, ambiguous)},
        },
        "defect_width_rmse_mm": width_rmse(list(c.subsets.values())),
        "rule": c.rule,
    }
    per_subset = {}
    for name, s in c.subsets.items():
        k = s.true_kind >= 0
        counts = np.bincount(s.true_kind[k], minlength=len(c.classes))
        per_subset[name] = {
            "n": int(k.sum()),
            "accuracy": float(np.mean(s.true_kind[k] == s.pred_kind[k])) if k.any() else None,
            "shown": {cls: int(n) for cls, n in zip(c.classes, counts)},
            "ambiguous": int((~k).sum()),
            "defect_width_rmse_mm": width_rmse([s]),
        }
    return top, per_subset
