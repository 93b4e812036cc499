"""A trained model ready to predict, in numpy: what a checkpoint loads into (no torch).

:class:`Predictor` holds the input recipe (:class:`~antpoint.ml.inputs.InputSpec`), the training
statistics (:class:`~antpoint.ml.inputs.Normalisation`), the network's weights
(:class:`~antpoint.ml.gru.NumpyGRU`) and the checkpoint's header: the machine the model learnt
(config, bearing, speeds, channels and units, noise), its training and its extensions (the
sections later issues add: calibration, out-of-distribution statistics, more heads). Training
(:mod:`antpoint.ml.train`, torch) ends by turning its network into one of these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from antpoint.errors import ModelError
from antpoint.ml.gru import REGRESSION_HEAD, NumpyGRU
from antpoint.ml.inputs import InputSpec, Normalisation, build_inputs

if TYPE_CHECKING:
    from antpoint.ml.experts import Experts
    from antpoint.ml.kinds import FaultHeads
    from antpoint.ml.race import RaceNetwork


class Model(Protocol):
    """What evaluation and prediction need of a model: a :class:`Predictor` (numpy, from a
    checkpoint) or a freshly trained :class:`~antpoint.ml.model.TrainedModel` (torch)."""

    spec: InputSpec
    norm: Normalisation
    targets: tuple[str, ...]

    @property
    def fault_heads(self) -> FaultHeads | None: ...

    @property
    def experts(self) -> Experts | None: ...

    @property
    def race(self) -> RaceNetwork | None: ...

    def heads(self, inputs: np.ndarray, batch_size: int = 4096) -> dict[str, np.ndarray]: ...

    def predict_inputs(
        self, inputs: np.ndarray, batch_size: int = 4096, windows: np.ndarray | None = None
    ) -> np.ndarray: ...

    def predict_windows(self, signals: np.ndarray) -> np.ndarray: ...

    def target_index(self, name: str = "total_arcsec") -> int: ...


def head_outputs(
    model: Model,
    inputs: np.ndarray,
    windows: np.ndarray | None = None,
    batch_size: int = 4096,
) -> dict[str, np.ndarray]:
    """Every head's raw output for unstandardised sequences (n, steps, n_inputs), the kind
    logits split between the races where the model has a race network (antpoint.ml.race),
    which also reads ``windows``, the signal windows (n, samples, channels) of the inputs."""
    raw = model.heads(inputs, batch_size)
    race = model.race
    if race is not None:
        from antpoint.ml.kinds import KIND_HEAD

        if windows is None or len(windows) != len(inputs):
            raise ModelError("the model's race network reads the signal windows: pass them")
        raw = {**raw, KIND_HEAD: race.split(raw[KIND_HEAD], windows)}
    return raw


def predict_with_heads(
    model: Model,
    inputs: np.ndarray,
    batch_size: int = 4096,
    kind: str | None = None,
    windows: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """One pass of the network over unstandardised sequences (n, steps, n_inputs): the
    predictions (n, targets) in arcsec and every head's raw output (for the kind and width,
    :func:`antpoint.ml.kinds.fault_outputs`). With ``kind`` (one the model has an expert for),
    the predictions are that expert's alone.

    A model with a race network (antpoint.ml.race) also reads ``windows``, the signal windows
    (n, samples, channels) the inputs were built from; its kind logits come back split."""
    if inputs.shape[0] == 0:
        return np.empty((0, len(model.targets))), {}
    raw = head_outputs(model, inputs, windows, batch_size)
    predicted = model.norm.unscale_targets(raw[REGRESSION_HEAD])
    experts = model.experts
    if experts is not None and kind is not None:
        predicted = experts.given(kind, inputs, windows)
    elif experts is not None:  # per-kind experts, mixed by the kind head (antpoint.ml.experts)
        from antpoint.ml.kinds import KIND_HEAD

        predicted = experts.mix(predicted, raw[KIND_HEAD], inputs, windows)
    return predicted, raw


class Predicts:
    """What a model with ``heads``, ``norm``, ``spec`` and ``targets`` predicts from them: the
    same for the numpy :class:`Predictor` and the freshly trained torch model."""

    spec: InputSpec
    targets: tuple[str, ...]

    def predict_inputs(
        self, inputs: np.ndarray, batch_size: int = 4096, windows: np.ndarray | None = None
    ) -> np.ndarray:
        """Unstandardised sequences (n, steps, n_inputs) -> predictions (n, targets) in arcsec
        (``windows``: the signal windows they were built from, for a race network)."""
        # The subclasses are the Model (heads, norm, fault_heads, experts); this base is not.
        return predict_with_heads(self, inputs, batch_size, windows=windows)[0]  # type: ignore[arg-type]

    def predict_windows(self, signals: np.ndarray) -> np.ndarray:
        """Windows (n, window_samples, channels) -> predictions (n, targets) in arcsec."""
        return self.predict_inputs(build_inputs(signals, self.spec), windows=signals)

    def target_index(self, name: str = "total_arcsec") -> int:
        """Index of a target; the first one when ``name`` is not among them."""
        return self.targets.index(name) if name in self.targets else 0


@dataclass
class Predictor(Predicts):
    """Everything prediction needs; loads from a checkpoint without torch."""

    spec: InputSpec
    norm: Normalisation
    targets: tuple[str, ...]
    network: NumpyGRU
    #: The checkpoint header (docs/model_format.md): machine, training, history, extensions.
    header: dict[str, Any] = field(default_factory=dict)
    #: The arrays beyond the weights and the normalisation, by name (e.g. "ood/mean").
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    #: The weights by PyTorch name, as stored (the network was built from them).
    weights: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def subsets(self) -> tuple[str, ...]:
        return tuple(self.header.get("subsets", ()))

    @property
    def machine(self) -> dict[str, Any]:
        return dict(self.header.get("machine", {}))

    @property
    def history(self) -> dict[str, list[float]]:
        return dict(self.header.get("history", {}))

    @property
    def fault_heads(self) -> FaultHeads | None:
        """The kind and width heads (antpoint.ml.kinds), or None for a regression-only model."""
        from antpoint.ml.kinds import FaultHeads

        return FaultHeads.from_header(self.header.get("network", {}).get("heads", {}))

    @property
    def extensions(self) -> dict[str, Any]:
        return self.header.setdefault("extensions", {})

    @cached_property
    def experts(self) -> Experts | None:
        """The per-kind experts (antpoint.ml.experts), or None for a model without them."""
        from antpoint.ml.experts import Experts

        return Experts.from_model(self)

    @cached_property
    def race(self) -> RaceNetwork | None:
        """The race network (antpoint.ml.race), or None for a model without one."""
        from antpoint.ml.race import RaceNetwork

        return RaceNetwork.from_model(self)

    def heads(self, inputs: np.ndarray, batch_size: int = 4096) -> dict[str, np.ndarray]:
        """Every head's raw output for unstandardised sequences (n, steps, n_inputs)."""
        return self.network.forward_in_batches(self.norm.standardise(inputs), batch_size)
