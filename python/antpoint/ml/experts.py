"""Per-kind experts: one regression network per fault kind, mixed by the kind head.

Under drawn conditions a 20 ms window often leaves the fault's kind open (docs/learning.md:
an unseen inner spall, a faint outer one and light wear all look healthy, but their axis errors
differ), and one pooled regression head pays for that: told the kind, the same features predict
the axis error markedly better. A model trained with experts (``antpoint train --experts``)
therefore carries, beside its pooled network with the kind head, one regression network per
fault kind, each trained on that kind's subsets alone, and predicts

    y = p_none * pooled(x) + sum over kinds k of p_k * expert_k(x)

with p the kind head's probabilities, tempered: softmax(logits / T), with T fitted at training
(antpoint.ml.temperature; 1 in checkpoints from before it). A kind without an expert (none, or
a kind the dataset lacks) keeps the pooled prediction; a window whose probability for a kind is
below ``SKIP_WEIGHT`` is not run through that kind's expert (prediction time). Each expert
reads the same inputs as the pooled network with its own standardisation and target scaling,
or, for the kinds trained with ``--raw-experts``, the window's samples (antpoint.ml.raw_expert).

In the checkpoint (docs/model_format.md) the experts are the extension ``experts``:
``{"mix": "kind_probability", "temperature": T, "temperature_fit": {...}, "kinds": {kind:
{"subsets": [...], "hidden": H, "layers": L, "training": {...}, "calibration": {...}}}}`` and
their arrays
``experts/<kind>/weights/<torch name>``, ``experts/<kind>/normalisation/<statistic>`` and
``experts/<kind>/calibration/<array>`` (the expert's own interval, for a record whose kind the
user gives: ``predict --kind``); a raw-window expert's entry says ``"network": "raw_window"``
(antpoint.ml.raw_expert). numpy only: prediction never imports torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from antpoint.errors import ModelError
from antpoint.ml.calibration import Calibration
from antpoint.ml.gru import REGRESSION_HEAD, NumpyGRU
from antpoint.ml.inputs import Normalisation
from antpoint.ml.kinds import KINDS
from antpoint.ml.raw_expert import NETWORK as RAW_WINDOW
from antpoint.ml.raw_expert import RawExpert
from antpoint.ml.temperature import tempered

EXTENSION = "experts"
MIX = "kind_probability"
#: The kinds an expert can stand for (``none`` keeps the pooled network's prediction).
EXPERT_KINDS = tuple(k for k in KINDS if k != "none")
#: The kind probability below which a window skips that kind's expert (prediction time).
SKIP_WEIGHT = 1e-6


@dataclass(frozen=True)
class Expert:
    """One kind's regression network: its weights and its own training statistics."""

    network: NumpyGRU
    norm: Normalisation
    #: Its own calibrated interval (on its subsets' calibration part), for the kind given
    #: (``predict --kind``); None where that part was too small, or in checkpoints from before
    #: it (``fitted_interval`` tells the two apart: training tried to fit one).
    calibration: Calibration | None = None
    fitted_interval: bool = False

    def predict(
        self, inputs: np.ndarray, windows: np.ndarray | None = None, batch_size: int = 4096
    ) -> np.ndarray:
        """Unstandardised sequences (n, steps, n_inputs) -> predictions (n, targets), arcsec
        (the windows they were built from are for a raw-window expert: not read here)."""
        raw = self.network.forward_in_batches(self.norm.standardise(inputs), batch_size)
        return self.norm.unscale_targets(raw[REGRESSION_HEAD])


@dataclass(frozen=True)
class Experts:
    """The experts of a model by kind, and how their predictions are mixed."""

    experts: dict[str, Expert | RawExpert]
    #: The kind head's logits are divided by it before they weigh the experts.
    temperature: float = 1.0

    def mix(
        self,
        pooled: np.ndarray,
        kind_logits: np.ndarray,
        inputs: np.ndarray,
        windows: np.ndarray | None = None,
    ) -> np.ndarray:
        """The mixture of the pooled predictions (n, targets) and every expert's, weighted by
        the kind head's tempered probabilities (from its logits, (n, kinds)); a raw-window
        expert reads the signal ``windows`` (n, samples, channels) of the inputs."""
        p = tempered(kind_logits, self.temperature)
        out = np.array(pooled, dtype=float, copy=True)
        for kind, expert in self.experts.items():
            w = p[:, KINDS.index(kind)]
            # A window whose kind head gives this kind next to nothing is not run through its
            # expert: it would move the mixture by under SKIP_WEIGHT times the experts' spread.
            used = w >= SKIP_WEIGHT
            if used.any():
                mine = expert.predict(inputs[used], None if windows is None else windows[used])
                out[used] += w[used, None] * (mine - pooled[used])
        return out

    @staticmethod
    def arrays_of(kind: str, weights: dict[str, np.ndarray], statistics: dict) -> dict:
        """One expert's checkpoint arrays, by their names under ``arrays/``: its weights and
        its standardisation's statistics (Normalisation.arrays(), RawExpert's)."""
        out = {f"{EXTENSION}/{kind}/weights/{k}": np.asarray(v) for k, v in weights.items()}
        for k, v in statistics.items():
            out[f"{EXTENSION}/{kind}/normalisation/{k}"] = np.asarray(v)
        return out

    def given(self, kind: str, inputs: np.ndarray, windows: np.ndarray | None = None) -> np.ndarray:
        """Every window's prediction (n, targets) by the expert of ``kind``, the record's
        kind as the user knows it (``predict --kind``), whatever the kind head reads."""
        return self.experts[kind].predict(inputs, windows)

    @classmethod
    def from_model(cls, model: Any) -> Experts | None:
        """A model's experts from its extensions and arrays, or None where it has none.

        Raises ModelError where the header names experts whose arrays are missing or do not
        fit the model's inputs and targets, or where the model has no kind head to mix them.
        """
        section = (getattr(model, "extensions", None) or {}).get(EXTENSION)
        if not section:
            return None
        if section.get("mix") != MIX:
            raise ModelError(f"the experts mix by {section.get('mix')!r}, expected {MIX!r}")
        if model.fault_heads is None:
            raise ModelError("the model has experts but no kind head to mix them")
        temperature = section.get("temperature", 1.0)
        if (
            isinstance(temperature, bool)
            or not isinstance(temperature, (int, float))
            or not 0 < temperature < float("inf")
        ):
            raise ModelError(
                f"the experts' temperature must be a positive number, got {temperature!r}"
            )
        arrays = model.arrays
        experts: dict[str, Expert | RawExpert] = {}
        for kind, info in dict(section.get("kinds", {})).items():
            if kind not in EXPERT_KINDS:
                raise ModelError(f"an expert for kind {kind!r}: expected one of {EXPERT_KINDS}")
            prefix = f"{EXTENSION}/{kind}/"
            weights = {
                k[len(prefix + "weights/") :]: v
                for k, v in arrays.items()
                if k.startswith(prefix + "weights/")
            }
            norm = {
                k[len(prefix + "normalisation/") :]: v
                for k, v in arrays.items()
                if k.startswith(prefix + "normalisation/")
            }
            try:
                calibration = Calibration.from_section(
                    info.get("calibration"), arrays, f"{prefix}calibration"
                )
                if info.get("network", "gru") == RAW_WINDOW:
                    experts[kind] = RawExpert.from_entry(
                        info, weights, norm, calibration, model.spec, len(model.targets)
                    )
                    continue
                network = NumpyGRU(weights, int(info["layers"]), (REGRESSION_HEAD,))
                norms = Normalisation.from_arrays(norm)
                expert = Expert(network, norms, calibration, "calibration" in info)
            except (KeyError, TypeError, ValueError) as exc:
                raise ModelError(f"the {kind} expert is incomplete ({exc})") from None
            except ModelError as exc:
                raise ModelError(f"the {kind} expert: {exc}") from None
            if network.n_inputs != model.spec.n_inputs:
                raise ModelError(f"the {kind} expert does not read the model's inputs")
            if network.heads[REGRESSION_HEAD][0].shape[0] != len(model.targets):
                raise ModelError(f"the {kind} expert does not predict the model's targets")
            experts[kind] = expert
        return cls(experts, float(temperature)) if experts else None
