"""The kind of fault a record shows, and the size of a spall: what the model's added heads learn.

Kinds: ``none``, ``inner`` (an inner race spall), ``outer`` (an outer race spall), ``wear``.
The kind of a case is **what its record can show**, not the subset it was built in: a spall
that no ball rolls over during the 20 ms record leaves the vibration exactly as without it, and
light wear tilts the axis while its vibration barely changes. The rule (:class:`KindRule`) reads
the two labels a dataset build stores per case (:mod:`antpoint.dataset.visibility`):

* a spall (subset kind ``inner`` or ``outer``) shows when its ``fault_visibility_db``, the
  energy it adds to the clean record against the record without it, is at least
  ``spall_shows_db``; at or below ``spall_hidden_db`` the case is ``none``;
* wear shows when ``wear_depth_um``, the most worn bearing's raceway depth, is at least
  ``wear_shows_um``; at or below ``wear_hidden_um`` the case is ``none``;
* a case between the two bounds of its kind is **ambiguous** (:data:`AMBIGUOUS`): the record
  shows it sometimes, depending on where the balls and the cage happen to be. Ambiguous cases
  train the axis error as every case does, but neither the kind head nor the kind metrics use
  them; evaluation counts them and says how they were classified.

A case without a spall and without wear (a healthy subset: ``kind = "wear"`` with
``wear_hours = 0``) is ``none``. The bounds and how they were measured (the distribution of the
visibility per subset, the share of worn records a detector tells from healthy ones per depth):
docs/learning.md. The rule a model learnt with is stored in its checkpoint.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from antpoint.dataset.visibility import LABEL as VISIBILITY_LABEL
from antpoint.dataset.visibility import WEAR_LABEL
from antpoint.errors import ModelError

KINDS = ("none", "inner", "outer", "wear")
AMBIGUOUS = -1
SPALL_KINDS = ("inner", "outer")

#: The weight names of the added heads (``kind_head.weight``, ``width_head.bias``, ...).
KIND_HEAD = "kind_head"
WIDTH_HEAD = "width_head"
WIDTH_PARAM = "defect_width_mm"


@dataclass(frozen=True)
class KindRule:
    """The bounds of :mod:`antpoint.ml.kinds` (docs/learning.md: how each was set)."""

    #: A spall whose added energy is at least this (dB against the record without it) shows.
    spall_shows_db: float = 0.0
    #: At or below this it is none: in the paper spec such a spall adds exactly nothing.
    spall_hidden_db: float = -30.0
    #: Wear at least this deep (um, inner plus outer raceway) shows.
    wear_shows_um: float = 2.8
    #: Wear at most this deep is none.
    wear_hidden_um: float = 1.1

    def __post_init__(self) -> None:
        if not (self.spall_hidden_db <= self.spall_shows_db and
                0.0 <= self.wear_hidden_um <= self.wear_shows_um):  # fmt: skip
            raise ModelError(f"kind rule: a bound is reversed ({self})")

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> KindRule:
        try:
            return cls(**{k: float(d[k]) for k in cls.__dataclass_fields__})
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"the checkpoint's kind rule is malformed ({exc})") from None


def has_kind_labels(labels: dict[str, np.ndarray]) -> bool:
    """Whether a subset's file holds what the rule reads (files built before it do not)."""
    return VISIBILITY_LABEL in labels and WEAR_LABEL in labels


def kind_labels(
    fault_kind: str, labels: dict[str, np.ndarray], rule: KindRule = KindRule()
) -> np.ndarray:
    """The kind index (into :data:`KINDS`) of every case of a subset, :data:`AMBIGUOUS`
    between the bounds or where a label is NaN.

    ``fault_kind`` is the subset's (inner, outer, wear); ``labels`` its labels by name.
    """
    if not has_kind_labels(labels):
        raise ModelError(
            f"no {VISIBILITY_LABEL}/{WEAR_LABEL} labels: the dataset was built before antpoint "
            "stored what a record shows; rebuild it to learn the fault's kind"
        )
    vis = np.asarray(labels[VISIBILITY_LABEL], dtype=float)
    depth = np.asarray(labels[WEAR_LABEL], dtype=float)
    out = np.full(vis.shape, AMBIGUOUS, dtype=np.int64)
    with np.errstate(invalid="ignore"):
        if fault_kind in SPALL_KINDS:
            out[vis >= rule.spall_shows_db] = KINDS.index(fault_kind)
            out[vis <= rule.spall_hidden_db] = KINDS.index("none")
        elif fault_kind == "wear":
            out[depth >= rule.wear_shows_um] = KINDS.index("wear")
            out[depth <= rule.wear_hidden_um] = KINDS.index("none")
        else:
            raise ModelError(f"subset kind {fault_kind!r}: expected inner, outer or wear")
    return out


def shows_its_kind(fault_kind: str, labels: dict[str, np.ndarray], rule: KindRule) -> bool:
    """Whether some case of a subset built with ``fault_kind`` shows that kind by ``rule``
    (a healthy subset built as zero wear shows none): a subset an expert of its kind learns
    from, and is scored with (``evaluate``'s ``kind_given``)."""
    return bool(np.any(kind_labels(fault_kind, labels, rule) == KINDS.index(fault_kind)))


@dataclass(frozen=True)
class FaultHeads:
    """What a model's kind and width heads mean: the classes, the rule they were learnt with,
    and the width head's training range (it learns the min-max scaled width)."""

    classes: tuple[str, ...] = KINDS
    rule: KindRule = KindRule()
    width_min: float | None = None
    width_max: float | None = None

    @property
    def has_width(self) -> bool:
        return self.width_min is not None and self.width_max is not None

    def header(self) -> dict[str, dict[str, Any]]:
        """The entries of the checkpoint header's ``network.heads``."""
        heads: dict[str, dict[str, Any]] = {
            KIND_HEAD: {
                "outputs": len(self.classes),
                "of": "kinds",
                "classes": list(self.classes),
                "activation": "softmax",
                "rule": self.rule.to_dict(),
            }
        }
        if self.has_width:
            heads[WIDTH_HEAD] = {
                "outputs": 1,
                "of": WIDTH_PARAM,
                "unit": "mm",
                "min": float(self.width_min),  # type: ignore[arg-type]
                "max": float(self.width_max),  # type: ignore[arg-type]
                "applies_to": list(SPALL_KINDS),
            }
        return heads

    @classmethod
    def from_header(cls, heads: dict[str, Any]) -> FaultHeads | None:
        """From ``network.heads``; None for a model without a kind head."""
        if KIND_HEAD not in heads:
            return None
        try:
            kind = heads[KIND_HEAD]
            classes = tuple(str(c) for c in kind["classes"])
            width = heads.get(WIDTH_HEAD)
            out = cls(
                classes,
                KindRule.from_dict(kind["rule"]),
                None if width is None else float(width["min"]),
                None if width is None else float(width["max"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"the checkpoint's kind head is malformed ({exc})") from None
        if len(classes) != int(kind.get("outputs", len(classes))):
            raise ModelError("the checkpoint's kind head does not fit its classes")
        return out

    def scale_width(self, width_mm: np.ndarray) -> np.ndarray:
        lo, hi = float(self.width_min), float(self.width_max)  # type: ignore[arg-type]
        return ((np.asarray(width_mm, dtype=float) - lo) / (hi - lo)).astype(np.float32)

    def unscale_width(self, scaled: np.ndarray) -> np.ndarray:
        lo, hi = float(self.width_min), float(self.width_max)  # type: ignore[arg-type]
        return np.asarray(scaled, dtype=float).reshape(-1) * (hi - lo) + lo


def softmax(logits: np.ndarray) -> np.ndarray:
    z = np.asarray(logits, dtype=float)
    z = z - z.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


@dataclass
class FaultOutputs:
    """Per window: the kind probabilities (windows, classes) and the spall width (mm) where the
    model has a width head (NaN where the most probable kind is not a spall)."""

    classes: tuple[str, ...]
    probabilities: np.ndarray
    width_mm: np.ndarray | None

    @property
    def kind_index(self) -> np.ndarray:
        return np.argmax(self.probabilities, axis=1)


def fault_outputs(
    model: Any, inputs: np.ndarray, raw: dict[str, np.ndarray] | None = None
) -> FaultOutputs | None:
    """The kind and width of each (unstandardised) input sequence, or None for a model without
    a kind head. ``model`` is a checkpoint's Predictor or a freshly trained model; ``raw``, its
    heads' output for ``inputs`` where the caller has it already."""
    heads: FaultHeads | None = getattr(model, "fault_heads", None)
    if heads is None:
        return None
    if raw is None:
        if getattr(model, "race", None) is not None:  # its kind logits need the windows too
            raise ModelError("a model with a race network: pass raw from predict_with_heads")
        raw = model.heads(inputs)
    probs = softmax(raw[KIND_HEAD]) if len(inputs) else np.empty((0, len(heads.classes)))
    width = None
    if heads.has_width:
        width = heads.unscale_width(raw[WIDTH_HEAD]) if len(inputs) else np.empty(0)
        spall = np.isin(np.asarray(heads.classes)[np.argmax(probs, axis=1)], SPALL_KINDS)
        width = np.where(spall, width, np.nan)
    return FaultOutputs(heads.classes, probs, width)


def concatenate_outputs(parts: list[FaultOutputs | None]) -> FaultOutputs | None:
    """The windows of several blocks as one."""
    if not parts or any(p is None for p in parts):
        return None
    done = [p for p in parts if p is not None]
    widths = [p.width_mm for p in done]
    return FaultOutputs(
        done[0].classes,
        np.concatenate([p.probabilities for p in done]),
        None if any(w is None for w in widths) else np.concatenate(widths),  # type: ignore[arg-type]
    )


def record_fault(outputs: FaultOutputs) -> dict[str, Any]:
    """One record's kind from its windows: the class of the highest mean probability over the
    windows, that probability, and for a spall the median width of the windows that see one."""
    mean = outputs.probabilities.mean(axis=0)
    k = int(np.argmax(mean))
    kind = outputs.classes[k]
    out: dict[str, Any] = {
        "kind": kind,
        "probability": float(mean[k]),
        "probabilities": {c: float(p) for c, p in zip(outputs.classes, mean)},
    }
    if kind in SPALL_KINDS and outputs.width_mm is not None:
        seen = outputs.width_mm[outputs.kind_index == k]
        out["defect_width_mm"] = float(np.median(seen)) if seen.size else None
    return out
