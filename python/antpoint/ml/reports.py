"""What a training tells its caller as it goes: one report after each epoch and one after each
optimiser step, for every network it trains (the main network, an expert, the race network),
in this process or in a worker (antpoint.ml.parallel), each naming its network and process."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EpochReport:
    """What the progress callback receives after each epoch."""

    epoch: int  # 1-based
    epochs: int  # the most there may be
    loss: float  # mean training loss over the epoch (the scaled target's MSE; cross-entropy)
    val_loss: float  # the same loss on the validation part after the epoch
    seconds: float
    best: bool  # a new best validation loss: these weights are kept
    network: str = ""  # which network: "" for the main one, "expert for wear", ...
    lane: int = 0  # the process training it: 0 this one, 1... a worker (antpoint.ml.parallel)
    #: The share of validation windows read right, for a network that classifies (the race
    #: network); None for a regression.
    val_accuracy: float | None = None


@dataclass(frozen=True)
class BatchReport:
    """What the batch callback receives after each optimiser step (for a progress bar)."""

    epoch: int  # 1-based
    epochs: int
    batch: int  # batches done in this epoch
    batches: int  # batches per epoch
    network: str = ""  # as in EpochReport
    lane: int = 0
    done: bool = False  # the network has finished (a worker's last report of it)
