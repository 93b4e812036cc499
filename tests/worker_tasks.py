"""Tasks for the worker-process tests (tests/test_train_workers.py), in a module of their own:
a spawned worker imports what it runs by name, and this one imports nothing heavy."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Report:
    """A progress report as the training's are: a frozen dataclass with network and lane."""

    epoch: int
    epochs: int
    batch: int = 1
    batches: int = 1
    network: str = ""
    lane: int = 0
    done: bool = False


def squares(n: int, on_epoch=None, on_batch=None) -> list[int]:
    """n 'epochs', each reported; the result is the squares up to n."""
    for epoch in range(1, n + 1):
        on_batch(Report(epoch, n))
        on_epoch(Report(epoch, n))
    return [k * k for k in range(n + 1)]


def fails(on_epoch=None, on_batch=None) -> None:
    raise ValueError("planted failure")


def dies(on_epoch=None, on_batch=None) -> None:
    os._exit(3)  # as a process killed outright ends: no exception, no result


def sleeps(seconds: float, on_epoch=None, on_batch=None) -> None:
    on_epoch(Report(1, 1))  # the parent knows it has started
    time.sleep(seconds)


def length(blob, on_epoch=None, on_batch=None) -> int:
    """The length of a (large) argument: its data must reach the worker whole."""
    return len(blob)
