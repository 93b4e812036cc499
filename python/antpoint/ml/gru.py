"""The forward pass of the trained network in numpy: predictions without importing torch.

The network is PyTorch's ``nn.GRU`` (stacked layers, batch first) followed by linear heads on
the last step's hidden state. PyTorch's GRU computes, per layer and step (gates stacked r, z, n
in its weight matrices):

    r = sigmoid(W_ir x + b_ir + W_hr h + b_hr)
    z = sigmoid(W_iz x + b_iz + W_hz h + b_hz)
    n = tanh(W_in x + b_in + r * (W_hn h + b_hn))
    h' = (1 - z) * n + z * h

(the paper's Eq 42, with z weighting the old state rather than the candidate; NOTES item 17).
The weights come from a checkpoint under the names PyTorch gives them (``gru.weight_ih_l0``,
``head.weight``, ...). Tested against torch to 1e-6.
"""

from __future__ import annotations

import numpy as np

from antpoint.errors import ModelError

#: The name of the regression head in the weights (``head.weight``, ``head.bias``).
REGRESSION_HEAD = "head"


def _sigmoid(x: np.ndarray) -> np.ndarray:
    # Written with tanh, which neither overflows nor loses precision for large |x|.
    return 0.5 * (1.0 + np.tanh(0.5 * x))


class NumpyGRU:
    """A stacked GRU with linear heads, from a weight dictionary (float32 arrays)."""

    def __init__(self, weights: dict[str, np.ndarray], layers: int, heads: tuple[str, ...]):
        try:
            self.layers = [
                tuple(
                    np.asarray(weights[f"gru.{name}_l{k}"], dtype=np.float64)
                    for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")
                )
                for k in range(layers)
            ]
            self.heads = {
                head: (
                    np.asarray(weights[f"{head}.weight"], dtype=np.float64),
                    np.asarray(weights[f"{head}.bias"], dtype=np.float64),
                )
                for head in heads
            }
        except KeyError as exc:
            raise ModelError(f"the checkpoint lacks the weights {exc}") from None
        self.hidden = self.layers[0][1].shape[1]
        for w_ih, w_hh, b_ih, b_hh in self.layers:
            h = self.hidden
            if w_hh.shape != (3 * h, h) or w_ih.shape[0] != 3 * h or b_ih.shape != (3 * h,):
                raise ModelError("the checkpoint's GRU weights do not fit together")
            if b_hh.shape != (3 * h,):
                raise ModelError("the checkpoint's GRU weights do not fit together")

    @property
    def n_inputs(self) -> int:
        return int(self.layers[0][0].shape[1])

    def last_hidden(self, x: np.ndarray) -> np.ndarray:
        """(batch, steps, n_inputs) -> the last layer's hidden state at the last step."""
        seq = np.asarray(x, dtype=np.float64)
        if seq.ndim != 3 or seq.shape[2] != self.n_inputs:
            raise ModelError(f"the network reads (batch, steps, {self.n_inputs}), got {seq.shape}")
        batch, steps, _ = seq.shape
        h_size = self.hidden
        for w_ih, w_hh, b_ih, b_hh in self.layers:
            # The input projections of every step at once; the recurrence one step at a time.
            gi = seq @ w_ih.T + b_ih  # (batch, steps, 3H)
            h = np.zeros((batch, h_size))
            outputs = np.empty((batch, steps, h_size))
            for t in range(steps):
                gh = h @ w_hh.T + b_hh
                r = _sigmoid(gi[:, t, :h_size] + gh[:, :h_size])
                z = _sigmoid(gi[:, t, h_size : 2 * h_size] + gh[:, h_size : 2 * h_size])
                n = np.tanh(gi[:, t, 2 * h_size :] + r * gh[:, 2 * h_size :])
                h = (1.0 - z) * n + z * h
                outputs[:, t] = h
            seq = outputs
        return seq[:, -1, :]

    def forward(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Every head's output for a batch of sequences: {head: (batch, outputs)}."""
        last = self.last_hidden(x)
        return {head: last @ w.T + b for head, (w, b) in self.heads.items()}

    def forward_in_batches(self, x: np.ndarray, batch_size: int = 4096) -> dict[str, np.ndarray]:
        """:meth:`forward` over ``batch_size`` sequences at a time (the recurrence's working
        arrays stay that size), concatenated; (0, 0) arrays for no sequences."""
        parts: dict[str, list[np.ndarray]] = {head: [] for head in self.heads}
        for start in range(0, x.shape[0], batch_size):
            for head, out in self.forward(x[start : start + batch_size]).items():
                parts[head].append(out)
        return {
            head: np.concatenate(chunks) if chunks else np.empty((0, 0))
            for head, chunks in parts.items()
        }
