"""The GRU regressor of the paper and a trained model bundled with what it needs to run.

Network (paper Fig. 19, Table 7): the input sequence (one step per frame) goes through two
stacked GRU layers of 50 units; the last step's hidden state feeds a linear layer with one
output per target. PyTorch's GRU implements Eqs (39)-(42) with the candidate state in Eq (42),
h_t = (1 - z_t) h_{t-1} + z_t h~_t (NOTES item 17; the printed equation lost the tilde).

The head is linear, without a squashing function: the targets are min-max scaled to [0, 1] on
the training set, and a test case slightly beyond the training extremes should come out
slightly beyond [0, 1] rather than be clipped to the training range.

Two more linear heads read the same last hidden state (:mod:`antpoint.ml.kinds`): ``kind_head``
gives one logit per fault kind (none, inner, outer, wear; softmax), ``width_head`` the spall's
width, min-max scaled over the training spalls. A model trained on a dataset without the kind
labels has the regression head alone, as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from antpoint.ml.data import ACCELERATION_UNIT
from antpoint.ml.experts import Experts
from antpoint.ml.gru import NumpyGRU
from antpoint.ml.inputs import InputSpec, Normalisation
from antpoint.ml.kinds import KIND_HEAD, WIDTH_HEAD, FaultHeads
from antpoint.ml.predictor import REGRESSION_HEAD, Predictor, Predicts
from antpoint.ml.race import RaceNetwork

HIDDEN_UNITS = 50
GRU_LAYERS = 2


class GRURegressor(nn.Module):
    """(batch, steps, n_inputs) -> (batch, n_outputs); with ``n_kinds`` and ``width`` also the
    kind logits and the scaled spall width (:meth:`forward_heads`)."""

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        hidden: int = HIDDEN_UNITS,
        layers: int = GRU_LAYERS,
        n_kinds: int = 0,
        width: bool = False,
        dropout: float = 0.0,
    ):
        super().__init__()
        self.gru = nn.GRU(n_inputs, hidden, num_layers=layers, batch_first=True, dropout=dropout)
        self.head = nn.Linear(hidden, n_outputs)
        # Created after the regression head, so that a model without them draws the same
        # initial weights as before for the same seed.
        self.kind_head = nn.Linear(hidden, n_kinds) if n_kinds else None
        self.width_head = nn.Linear(hidden, 1) if width else None

    def last_hidden(self, x: torch.Tensor) -> torch.Tensor:
        out, _ = self.gru(x)
        return out[:, -1, :]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.last_hidden(x))

    def forward_heads(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Every head's output, by its weight name."""
        h = self.last_hidden(x)
        out = {REGRESSION_HEAD: self.head(h)}
        if self.kind_head is not None:
            out[KIND_HEAD] = self.kind_head(h)
        if self.width_head is not None:
            out[WIDTH_HEAD] = self.width_head(h)
        return out

    @property
    def head_names(self) -> tuple[str, ...]:
        return tuple(
            name
            for name, present in (
                (REGRESSION_HEAD, True),
                (KIND_HEAD, self.kind_head is not None),
                (WIDTH_HEAD, self.width_head is not None),
            )
            if present
        )

    def arch(self) -> dict:
        return {
            "n_inputs": self.gru.input_size,
            "n_outputs": self.head.out_features,
            "hidden": self.gru.hidden_size,
            "layers": self.gru.num_layers,
        }


@dataclass
class TrainedModel(Predicts):
    """A torch network with its input recipe, normalisation and provenance, as training leaves
    it. :meth:`predictor` turns it into what a checkpoint holds and prediction runs."""

    net: GRURegressor
    spec: InputSpec
    norm: Normalisation
    targets: tuple[str, ...]
    subsets: tuple[str, ...] = ()
    history: dict = field(default_factory=dict)  # per epoch: loss, val_loss, seconds
    meta: dict = field(default_factory=dict)  # training settings, dataset provenance, machine
    #: The checkpoint's extensions and their arrays ("ood/...", "calibration/..."), as a
    #: Predictor holds them: filled after training (antpoint.ml.calibration.after_training).
    extensions: dict = field(default_factory=dict)
    arrays: dict = field(default_factory=dict)
    #: The kind and width heads' meaning, or None for a regression-only model.
    fault_heads: FaultHeads | None = None

    def heads(self, inputs: np.ndarray, batch_size: int = 4096) -> dict[str, np.ndarray]:
        """Every head's raw output for unstandardised sequences (n, steps, n_inputs)."""
        self.net.eval()
        device = next(self.net.parameters()).device
        z = self.norm.standardise(inputs)
        parts: dict[str, list[np.ndarray]] = {h: [] for h in self.net.head_names}
        with torch.no_grad():
            for start in range(0, z.shape[0], batch_size):
                xb = torch.from_numpy(z[start : start + batch_size]).to(device)
                for name, out in self.net.forward_heads(xb).items():
                    parts[name].append(out.cpu().numpy().astype(float))
        return {h: np.concatenate(v) if v else np.empty((0, 0)) for h, v in parts.items()}

    @property
    def experts(self) -> Experts | None:
        """The per-kind experts attached after training (antpoint.ml.experts), or None."""
        return Experts.from_model(self)

    @property
    def race(self) -> RaceNetwork | None:
        """The race network attached after training (antpoint.ml.race), or None."""
        return RaceNetwork.from_model(self)

    def predictor(self) -> Predictor:
        """The numpy model of a checkpoint: these weights, this recipe, and the header that
        says what the model learnt (docs/model_format.md)."""
        weights = {
            k: v.detach().cpu().numpy().astype(np.float32) for k, v in self.net.state_dict().items()
        }
        arch = self.net.arch()
        header = {
            "network": {
                "kind": "gru",
                "n_inputs": arch["n_inputs"],
                "hidden": arch["hidden"],
                "layers": arch["layers"],
                "heads": {
                    REGRESSION_HEAD: {"outputs": arch["n_outputs"], "of": "targets"},
                    **(self.fault_heads.header() if self.fault_heads is not None else {}),
                },
            },
            "subsets": list(self.subsets),
            "machine": dict(self.meta.get("machine", {})),
            "channels": list(self.spec.channels),
            "channel_units": [ACCELERATION_UNIT] * len(self.spec.channels),
            "fs_hz": float(self.spec.fs),
            "training": self.meta.get("training", {}),
            "dataset": self.meta.get("dataset", {}),
            "history": {k: [float(x) for x in v] for k, v in self.history.items()},
            "extensions": dict(self.extensions),
        }
        return Predictor(
            self.spec,
            self.norm,
            tuple(self.targets),
            NumpyGRU(weights, arch["layers"], self.net.head_names),
            header,
            dict(self.arrays),
            weights,
        )
