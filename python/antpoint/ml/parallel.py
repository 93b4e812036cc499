"""Networks trained in worker processes beside the main one (``antpoint train --workers``).

A model with experts (:mod:`antpoint.ml.experts`) is four networks: the main one with the kind
head, and one regression network per fault kind. The experts depend neither on the main
network nor on one another, and each reseeds torch when it starts, so an expert trained in a
spawned process of its own comes out the same, to the last bit, as one trained in turn after
the main network (tests/test_train_workers.py). On a machine with two cores the experts then
train while the main network does, instead of after it.

:class:`Lanes` runs the jobs of each lane (a list of tasks) in one spawned process, one task
after the other, and hands their progress back to the caller's callbacks from a thread of the
parent process, with each report stamped with its network's name and its lane (lane 0 is the
parent), and a last batch report marked ``done`` when a network has finished. It never imports
what it runs: each task names its function, and pickled by its qualified name, as
:mod:`multiprocessing` does; its reports need only be frozen dataclasses with the fields
``network``, ``lane``, ``batch``, ``batches`` and ``done``.

A worker's tasks, with their data, go down a pipe of their own once it has started, from a
thread: a worker that fails before it reads them (a script without the ``__main__`` guard that
spawning needs) is then reported by its exit status, where sending them with the start would
block the parent for good.

Ctrl-C reaches only the parent: the workers start with SIGINT ignored (a spawned interpreter
keeps an ignored signal ignored), so that they print no traceback of their own, and the parent
ends them when it stops, for any reason. A worker that fails sends its traceback; one that dies
(killed for memory, say) is noticed by its exit status. The parent's own network checks for a
failed worker after every optimiser step (:meth:`Lanes.check`), so that it does not train on
for minutes towards a model that cannot be finished.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import queue
import signal
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from antpoint import interrupts
from antpoint.errors import AntpointError

#: At most this many batch reports a second from each worker: its progress bar needs no more,
#: and a report per optimiser step would cost the pipe more than the step.
BATCH_REPORTS_PER_SECOND = 5.0

#: How long the parent waits for a worker to end after asking it to, before killing it.
STOP_SECONDS = 5.0


@dataclass(frozen=True)
class Task:
    """One network to train in a worker: ``fn(*args, on_epoch=..., on_batch=...)``."""

    name: str  # the network's name, as its progress reports carry it
    fn: Callable[..., Any]  # pickled by its qualified name: a module-level function
    args: tuple


class WorkerFailed(AntpointError):
    """A worker process ran out of memory, or ended (was killed) without handing back its
    result: the machine's doing, said in one line. A worker that raised anything else hit a
    bug, and :meth:`Lanes.results` raises a RuntimeError with the worker's traceback."""


def balanced(sizes: dict[str, int], lanes: int) -> list[list[str]]:
    """The names split into at most ``lanes`` lists of about equal total size: the largest
    first, each to the lightest lane so far (empty lanes dropped)."""
    load = [0] * max(lanes, 1)
    split: list[list[str]] = [[] for _ in load]
    for name in sorted(sizes, key=lambda n: (-sizes[n], n)):
        lane = min(range(len(load)), key=lambda i: (load[i], i))
        split[lane].append(name)
        load[lane] += sizes[name]
    return [names for names in split if names]


class _Relay:
    """A task's progress callbacks in the worker: each report, stamped, onto the queue."""

    def __init__(self, out: Any, name: str, lane: int):
        self._out, self._name, self._lane = out, name, lane
        self._last = 0.0
        self._report: Any = None  # the last batch report, sent or not

    def _put(self, kind: str, report: Any) -> None:
        self._out.put((kind, dataclasses.replace(report, network=self._name, lane=self._lane)))

    def on_epoch(self, report: Any) -> None:
        self._put("epoch", report)

    def on_batch(self, report: Any) -> None:
        self._report = report
        now = time.monotonic()
        if report.batch < report.batches and now - self._last < 1.0 / BATCH_REPORTS_PER_SECOND:
            return
        self._last = now
        self._put("batch", report)

    def finished(self) -> None:
        """The network's last report again, marked ``done``: its progress bar can go."""
        if self._report is not None:
            self._put("batch", dataclasses.replace(self._report, done=True))


def _work(lane: int, tasks_in: Any, out: Any) -> None:
    """A worker's whole life: its tasks read from ``tasks_in``, each run in turn, its reports
    and result put on ``out``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C for both
    try:
        tasks = tasks_in.recv()
    except EOFError:  # the parent could not send them, and says why
        raise SystemExit(1) from None
    tasks_in.close()
    for task in tasks:
        relay = _Relay(out, task.name, lane)
        try:
            result = task.fn(*task.args, on_epoch=relay.on_epoch, on_batch=relay.on_batch)
        except MemoryError:
            out.put(("error", task.name, None))
            return
        except BaseException:
            out.put(("error", task.name, traceback.format_exc()))
            return
        relay.finished()
        out.put(("result", task.name, result))


class Lanes:
    """Run each lane's tasks in a spawned process per lane, beside the caller.

    Use as a context manager: the processes start on entry and are ended on exit, whether the
    results were collected or not (a Ctrl-C in the parent, an error in its own training).
    :meth:`results` waits for every task and returns their results by name.
    """

    def __init__(
        self,
        lanes: Sequence[Sequence[Task]],
        on_epoch: Callable[[Any], None] | None = None,
        on_batch: Callable[[Any], None] | None = None,
        on_stage: Callable[[str], None] | None = None,
        describe: Callable[[str, Any], str] | None = None,
    ):
        self._lanes = [list(tasks) for tasks in lanes if tasks]
        self._callbacks = {"epoch": on_epoch, "batch": on_batch}
        self._on_stage = on_stage
        self._describe = describe
        self._context = multiprocessing.get_context("spawn")
        self._queue: Any = self._context.Queue()
        self._processes: list[Any] = []
        self._results: dict[str, Any] = {}
        self._error: Exception | None = None
        self._stop = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="antpoint-lanes", daemon=True)

    @property
    def names(self) -> list[str]:
        return [task.name for tasks in self._lanes for task in tasks]

    def __enter__(self) -> Lanes:
        if not self._lanes:
            self._done.set()
            return self
        # Ignored while the workers start, so that they inherit it (see the module's docstring).
        previous = signal.getsignal(signal.SIGINT)
        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        pipes = []
        try:
            for lane in range(1, len(self._lanes) + 1):
                reader, writer = self._context.Pipe(duplex=False)
                process = self._context.Process(
                    target=_work,
                    args=(lane, reader, self._queue),
                    name=f"antpoint-lane-{lane}",
                    daemon=True,
                )
                process.start()
                reader.close()  # the worker's end: a worker that dies closes the pipe
                self._processes.append(process)
                pipes.append(writer)
        finally:
            if in_main:
                signal.signal(signal.SIGINT, previous)
        # The tasks (their data: hundreds of MB) go down a pipe of their own, from a thread,
        # once the worker has started: in the start's own pipe, a worker that failed before it
        # read them (its interpreter starting, say) would block the parent for good.
        for writer, tasks in zip(pipes, self._lanes, strict=True):
            threading.Thread(target=self._send, args=(writer, tasks), daemon=True).start()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        for process in self._processes:
            if process.is_alive():
                process.terminate()
        for process in self._processes:
            process.join(STOP_SECONDS)
            if process.is_alive():
                process.kill()
                process.join()
        if self._thread.is_alive():
            self._thread.join()
        self._queue.close()
        self._queue.join_thread()

    @property
    def pids(self) -> list[int]:
        """The workers' process ids (empty before the block or without tasks)."""
        return [p.pid for p in self._processes if p.pid is not None]

    @property
    def finished(self) -> bool:
        """Whether every task has handed back its result (or one failed)."""
        return self._done.is_set()

    def results(self) -> dict[str, Any]:
        """Every task's result by its name, once all are done; WorkerFailed if one failed."""
        self._wait_until(lambda: False)
        return dict(self._results)

    def result(self, name: str) -> Any:
        """One task's result, once it is done (the others may still run); WorkerFailed if a
        worker failed first."""
        self._wait_until(lambda: name in self._results)
        return self._results[name]

    def _wait_until(self, ready: Callable[[], bool]) -> None:
        """Wait until ``ready()`` or every task is done, then raise a worker's failure. The
        wait is timed, so that Ctrl-C reaches the main thread, and checks for one that a C
        extension swallowed."""
        while not ready() and not self._done.wait(0.2):
            interrupts.check()
        self.check()

    def check(self) -> None:
        """Raise the failure of a worker, if one has failed (without waiting)."""
        if self._error is not None:
            raise self._error

    def _send(self, writer: Any, tasks: list[Task]) -> None:
        """The tasks to a worker. A worker that has died already is noticed by its exit
        status; tasks that cannot be pickled (a bug) are the error the caller sees."""
        try:
            writer.send(tasks)
        except OSError:
            pass
        except Exception as exc:
            self._error = RuntimeError(f"sending {', '.join(t.name for t in tasks)} to its "
                                       f"worker process failed: {exc!r}")  # fmt: skip
        finally:
            writer.close()

    def _drain(self) -> None:
        expected = set(self.names)
        try:
            while not self._stop.is_set() and not expected <= set(self._results):
                try:
                    message = self._queue.get(timeout=0.2)
                except queue.Empty:
                    self._check_alive(expected)
                    if self._error is not None:
                        return
                    continue
                kind = message[0]
                if kind in self._callbacks:
                    callback = self._callbacks[kind]
                    if callback is not None:
                        callback(message[1])
                elif kind == "result":
                    _, name, result = message
                    self._results[name] = result
                    if self._on_stage is not None and self._describe is not None:
                        self._on_stage(self._describe(name, result))
                else:  # "error": the traceback, or None for out of memory
                    _, name, text = message
                    self._error = (
                        WorkerFailed(f"{name}: out of memory in its worker process")
                        if text is None
                        else RuntimeError(f"{name} failed in its worker process:\n{text}")
                    )
                    return
        except BaseException as exc:  # a callback that failed: report it, never hang results()
            self._error = RuntimeError(f"relaying a worker's progress failed: {exc!r}")
        finally:
            self._done.set()

    def _check_alive(self, expected: set[str]) -> None:
        if self._error is not None:  # the tasks could not be sent: that, not the exit, is why
            return
        for process in self._processes:
            if process.exitcode not in (None, 0):
                missing = sorted(expected - set(self._results))
                self._error = WorkerFailed(
                    f"the worker process training {', '.join(missing)} ended with status "
                    f"{process.exitcode} before it finished"
                    + (" (killed: out of memory?)" if process.exitcode == -signal.SIGKILL else "")
                )
                return
