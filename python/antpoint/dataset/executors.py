"""Where the chunks of a build are computed: in this process, or on a Dask cluster.

An executor turns a list of chunks ``(subset, start, stop)`` into their
:class:`~antpoint.dataset.chunk.ChunkResult` s. It never touches the file: the builder
(:mod:`antpoint.dataset.build`) writes each result at its case indices, in whatever order the
results arrive. Since :func:`~antpoint.dataset.chunk.compute_chunk` is a pure function of
(spec, subset, start, stop), the file is the same whichever executor computed it.

An executor is a context manager: entering it starts (or connects to) whatever computes the
chunks, so that a scheduler that cannot be reached is found before any file is written.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from concurrent.futures import CancelledError, Future, ThreadPoolExecutor
from typing import Any, Protocol

from antpoint.build_identity import build_identity
from antpoint.dataset.chunk import (
    ChunkResult,
    IntegratedChunk,
    compute_chunk,
    finish_chunk,
    integrate_chunk,
    prepare_chunk,
)
from antpoint.dataset.spec import DatasetSpec
from antpoint.errors import ConfigError, DatasetError
from antpoint.limits import usable_cores

Piece = tuple[str, int, int]  # (subset name, first case, one past the last case)
ChunkFunction = Callable[[DatasetSpec, str, int, int, "int | None"], ChunkResult]

EXECUTORS = ("local", "dask")

MISSING_DASK = "the dask executor needs the optional dependency: pip install 'antpoint[dask]'"


class Executor(Protocol):
    name: str

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...

    def results(
        self, spec: DatasetSpec, pieces: list[Piece], threads: int | None
    ) -> Iterator[ChunkResult]:
        """The results of ``pieces``, each once, in any order."""
        ...


class LocalExecutor:
    """The chunks in this process, the core on ``threads`` threads (None: all cores).

    With one thread every stage of a chunk runs in turn on it. With more, the chunks are
    pipelined: two chunks at a time are integrated by the core (the GIL released), each on all
    ``threads``, while this thread prepares the next chunks, labels and adds the noise to the
    finished ones and hands them to the writer. So the Python stages overlap with the
    integration; while one chunk is handed over (its cases converted for the core, its results
    back) or finishes its last cases, the other keeps the cores busy; and the last chunk of a
    build still runs on every core. The results come in file order either way and are the
    same, chunk for chunk (a case's integration does not depend on the thread that runs it).
    """

    name = "local"

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def results(
        self, spec: DatasetSpec, pieces: list[Piece], threads: int | None
    ) -> Iterator[ChunkResult]:
        cores = threads if threads is not None else usable_cores()
        if cores == 1 or len(pieces) < 2:
            for subset, start, stop in pieces:
                yield compute_chunk(spec, subset, start, stop, threads)
            return
        yield from _pipelined(spec, pieces, threads)


#: Chunks in the core at once in a pipelined build.
IN_FLIGHT = 2


def _pipelined(
    spec: DatasetSpec, pieces: list[Piece], threads: int | None
) -> Iterator[ChunkResult]:
    """compute_chunk of each piece, :data:`IN_FLIGHT` integrations at a time (each on
    ``threads`` core threads) on threads of their own, one more prepared and queued so that a
    thread that finishes starts the next at once."""
    waiting = collections.deque(pieces)
    running: collections.deque[Future[IntegratedChunk]] = collections.deque()
    cancel = threading.Event()
    pool = ThreadPoolExecutor(max_workers=IN_FLIGHT, thread_name_prefix="antpoint-core")

    def submit() -> None:
        subset, start, stop = waiting.popleft()
        prepared = prepare_chunk(spec, subset, start, stop)
        running.append(pool.submit(integrate_chunk, prepared, threads, cancel))

    try:
        while waiting and len(running) <= IN_FLIGHT:
            submit()
        while running:
            t0 = time.perf_counter()
            integrated = running.popleft().result()
            waited = time.perf_counter() - t0
            if waiting:
                submit()
            result = finish_chunk(integrated)
            result.timings["waiting"] = waited
            yield result
    finally:
        # An error, Ctrl-C or a consumer that stops early: the chunks queued are dropped, the
        # ones in the core stop within a fraction of a second.
        cancel.set()
        pool.shutdown(wait=True, cancel_futures=True)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise DatasetError(MISSING_DASK) from None
    return distributed


class DaskExecutor:
    """Each chunk a task on a Dask cluster; the results gathered here as they complete.

    ``scheduler`` is the address of a running scheduler (``tcp://host:8786``); without it a
    LocalCluster of ``workers`` processes (default 2) with ``threads_per_worker`` threads each is
    started on this machine and closed at the end.

    Each task runs the core on ``threads`` threads (default 1: the workers' threads are the
    parallelism). A task that raises is retried ``retries`` times. A worker that dies is the
    scheduler's business: it recomputes the tasks the worker held on another worker (up to
    ``distributed.scheduler.allowed-failures`` deaths per task, 3 by default).

    At most about two tasks per worker thread are in flight at a time: enough to keep every
    worker busy, few enough that finished results wait on the workers, not in this process,
    while the writer catches up. ``chunk_function`` replaces ``compute_chunk`` in tests.
    """

    name = "dask"

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        workers: int | None = None,
        threads_per_worker: int = 1,
        retries: int = 2,
        connect_timeout: float | None = None,
        chunk_function: ChunkFunction = compute_chunk,
    ) -> None:
        self._distributed = _import_distributed()  # fail before anything is started
        if workers is not None and scheduler is not None:
            raise ConfigError(
                "--workers: only for the LocalCluster started without --scheduler; "
                "a running scheduler has the workers it has"
            )
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise ConfigError(f"--workers: expected a positive integer, got {workers!r}")
        self.scheduler = scheduler
        self.workers = 2 if workers is None else workers
        self.threads_per_worker = threads_per_worker
        self.retries = retries
        self.connect_timeout = connect_timeout
        self.chunk_function = chunk_function
        self._cluster: Any = None
        self._client: Any = None

    def __enter__(self) -> DaskExecutor:
        distributed = self._distributed
        try:
            if self.scheduler is None:
                # processes: the chunks hold the GIL between core calls (case set-up, noise).
                # Silenced logs: a restarted worker's warnings would tear the progress bar.
                # Port 0 for the scheduler's HTTP server: 8787 may be taken (another cluster),
                # and the warning that says so would too.
                self._cluster = distributed.LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=self.threads_per_worker,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.ERROR,
                )
                self._client = distributed.Client(self._cluster, set_as_default=False)
            else:
                timeout = {} if self.connect_timeout is None else {"timeout": self.connect_timeout}
                try:
                    self._client = distributed.Client(
                        self.scheduler, set_as_default=False, **timeout
                    )
                except (OSError, TimeoutError, ValueError) as exc:
                    raise DatasetError(
                        f"cannot reach the Dask scheduler at {self.scheduler}: {exc}"
                    ) from None
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        # Closing the client cancels the tasks still in flight (after an error or Ctrl-C).
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def _window(self) -> int:
        # Asked again at each refill: workers may join or leave a running cluster.
        return max(4, 2 * sum(self._client.nthreads().values()))

    def results(
        self, spec: DatasetSpec, pieces: list[Piece], threads: int | None
    ) -> Iterator[ChunkResult]:
        distributed = self._distributed
        client = self._client
        # One core thread per task unless told: a worker runs as many tasks at once as it has
        # threads, so its threads already share out the cores; "all cores" in every task would
        # start cores x cores threads on each machine.
        task_threads = 1 if threads is None else threads
        build = uuid.uuid4().hex[:8]  # keys of two builds on one scheduler never collide
        waiting = list(reversed(pieces))  # popped from the end: submitted in file order
        running = distributed.as_completed(loop=client.loop)  # this client, not a default one
        chunk_of = {}

        def refill() -> None:
            window = self._window()
            while waiting and running.count() < window:
                subset, start, stop = waiting.pop()
                future = client.submit(
                    self.chunk_function,
                    spec,
                    subset,
                    start,
                    stop,
                    task_threads,
                    key=f"antpoint-chunk-{subset}-{start}-{stop}-{build}",
                    retries=self.retries,
                    pure=False,
                )
                chunk_of[future.key] = (subset, start, stop)
                running.add(future)

        refill()
        for future in running:
            try:
                result = future.result()
            except distributed.KilledWorker:
                subset, start, stop = chunk_of[future.key]
                raise DatasetError(
                    f"chunk {subset} {start}..{stop}: the workers that ran it died each time; "
                    "the chunks written so far are kept, run again with --resume"
                ) from None
            except CancelledError as exc:  # the scheduler went away, or cancelled the task
                subset, start, stop = chunk_of[future.key]
                raise DatasetError(
                    f"chunk {subset} {start}..{stop}: lost by the Dask cluster ({exc}); "
                    "the chunks written so far are kept, run again with --resume"
                ) from None
            subset, start, stop = chunk_of.pop(future.key)
            future.release()  # the worker may drop it now
            if result.build != build_identity():
                # One file, one physics: a worker with another antpoint or core build (an older
                # install on a remote machine, a core rebuilt under a running cluster) is refused.
                raise DatasetError(
                    f"chunk {subset} {start}..{stop} was computed by antpoint {result.build}, "
                    f"this process runs {build_identity()}: install the same build on every "
                    "worker; the chunks written so far are kept, run again with --resume"
                )
            refill()
            yield result


def make_executor(name: str, scheduler: str | None = None, workers: int | None = None) -> Executor:
    """The executor the command line asks for; ConfigError on options that do not fit it."""
    if name == "local":
        for option, value in (("--scheduler", scheduler), ("--workers", workers)):
            if value is not None:
                raise ConfigError(f"{option}: only with --executor dask")
        return LocalExecutor()
    if name == "dask":
        return DaskExecutor(scheduler, workers=workers)
    raise ConfigError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {name!r}")
