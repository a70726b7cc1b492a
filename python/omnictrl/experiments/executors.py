"""Where a study's runs go: threads of this process, or a Dask cluster.

An :class:`Executor` maps a function over items and returns the results in
item order; the engine (:func:`omnictrl.experiments.engine.run_variants`)
maps one picklable task per variant over it. Two executors ship with the
package:

- :class:`ThreadExecutor`: threads of this process (the native core
  releases the GIL while it simulates, so runs go in parallel without
  copying anything between processes);
- :class:`DaskExecutor`: the workers of a Dask distributed cluster, a
  running one (:meth:`DaskExecutor.connect`) or worker processes started on
  this machine (:meth:`DaskExecutor.local`). Work is shipped in chunks of
  items, one Dask task per chunk, so that a short run does not pay a
  scheduler round trip of its own.

A run depends only on its task, never on where it runs: the same study
gives the same table on either executor, bit for bit (wall times aside).

Dask is an optional dependency (the ``studies`` extra) and is imported only
when a Dask executor is made.

Example
-------
>>> from omnictrl.experiments.executors import open_executor
>>> with open_executor(workers=2) as executor:
...     executor.map(abs, [-1, 2, -3])
[1, 2, 3]
"""

from __future__ import annotations

import logging
import math
import os
import re
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

from ..errors import ConfigError

if TYPE_CHECKING:
    from distributed import Client

__all__ = [
    "CHUNKS_PER_THREAD",
    "DEFAULT_CONNECT_TIMEOUT_S",
    "MAX_DASK_WORKERS",
    "DaskExecutor",
    "Executor",
    "Progress",
    "ThreadExecutor",
    "open_executor",
]

T = TypeVar("T")
R = TypeVar("R")

#: Progress callback: ``progress(done, total)``, counting items.
Progress = Callable[[int, int], None]

#: Computes a chunk of items at once, ``[fn(item) for item in chunk]``.
Batch = Callable[[Sequence[T]], list[R]]

#: Most items in one batch of closed loops (lanes are 4 to 16 wide; larger
#: batches only coarsen the progress and the load balance).
MAX_BATCH = 256

#: The widest lane vector (16 f32 on AVX-512; 4 or 8 f64): chunks of batches
#: hold a multiple of it.
LANE_MULTIPLE = 16

#: Chunks per worker thread when :class:`DaskExecutor` chooses the chunk size.
CHUNKS_PER_THREAD = 4

#: Seconds :meth:`DaskExecutor.connect` waits for the scheduler by default.
DEFAULT_CONNECT_TIMEOUT_S = 5.0

#: Most worker processes :meth:`DaskExecutor.local` starts.
MAX_DASK_WORKERS = 256

_INSTALL_HINT = "the Dask executor needs dask[distributed]: pip install 'omnictrl[studies]'"

#: The Dask setting that makes a nanny start its worker with glibc's trim threshold set.
_TRIM_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"

#: A scheduler address: protocol, host (name, IPv4 or [IPv6]) and port.
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


class Executor(Protocol):
    """Runs a function over items, in any order, and returns results in item order."""

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Progress | None = None,
        batch: Batch[T, R] | None = None,
    ) -> list[R]:
        """``[fn(item) for item in items]``, computed however the executor likes.

        With ``batch``, a chunk of items is computed at once as
        ``batch(chunk)`` (which must equal ``[fn(item) for item in chunk]``):
        the engine runs a chunk's closed loops in lockstep on the core's
        SIMD lanes.
        """
        ...


def _check_chunk_size(chunk_size: int | None) -> None:
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ConfigError(f"chunk_size = {chunk_size!r}: allowed range: >= 1", "chunk_size")


def _chunks(items: Sequence[T], size: int) -> list[list[T]]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def _run_chunk(
    fn: Callable[[T], R], chunk: Sequence[T], batch: Batch[T, R] | None = None
) -> list[R]:
    """``fn`` over one chunk of items, in order (one task on a worker)."""
    if batch is not None:
        return batch(chunk)
    return [fn(item) for item in chunk]


def _batch_chunk_size(n: int, threads: int) -> int:
    """Items per chunk when chunks run as batches: about
    :data:`CHUNKS_PER_THREAD` chunks per thread, at most
    :data:`MAX_BATCH`, so the lanes are full and the load still balances;
    past :data:`LANE_MULTIPLE` items, a multiple of it (no lane of a chunk's
    last vector idles)."""
    size = math.ceil(n / (CHUNKS_PER_THREAD * max(threads, 1)))
    if size > LANE_MULTIPLE:
        size = LANE_MULTIPLE * math.ceil(size / LANE_MULTIPLE)
    return max(1, min(MAX_BATCH, size))


# ----------------------------------------------------------------------------
# threads
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ThreadExecutor:
    """Threads of this process (the native core releases the GIL while it simulates).

    Attributes
    ----------
    workers : int or None
        Threads at once; ``None``: the number of CPUs.
    chunk_size : int
        Items a thread takes at a time (default 1: a thread costs next to
        nothing per item, so chunks only coarsen the progress).
    """

    workers: int | None = None
    chunk_size: int = 1

    def __post_init__(self) -> None:
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1
        ):
            raise ConfigError(f"workers = {self.workers!r}: allowed range: >= 1", "workers")
        _check_chunk_size(self.chunk_size)

    def describe(self) -> str:
        """Where the runs go, in a few words: ``"2 threads"``."""
        return f"{self.workers or os.cpu_count() or 1} threads"

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Progress | None = None,
        batch: Batch[T, R] | None = None,
    ) -> list[R]:
        """Run ``fn`` on every item; on Ctrl-C, cancel what has not started and re-raise.

        Parameters
        ----------
        fn : callable
            Applied to each item.
        items : sequence
            The work.
        progress : callable, optional
            ``progress(done, total)`` after each finished chunk, counting items.
        batch : callable, optional
            Computes a chunk at once (see :meth:`Executor.map`); chunks are
            then at least :func:`_batch_chunk_size` items.

        Returns
        -------
        list
            ``fn(item)`` in item order.
        """
        n = len(items)
        threads = self.workers or os.cpu_count() or 1
        size = (
            self.chunk_size
            if batch is None
            else max(self.chunk_size, _batch_chunk_size(n, threads))
        )
        chunks = _chunks(items, size)
        results: list[list[R] | None] = [None] * len(chunks)
        pool = ThreadPoolExecutor(max_workers=self.workers or os.cpu_count() or 1)
        try:
            futures: dict[Future[list[R]], int] = {
                pool.submit(_run_chunk, fn, chunk, batch): k for k, chunk in enumerate(chunks)
            }
            pending = set(futures)
            done_count = 0
            while pending:
                # a timeout keeps the main thread responsive to Ctrl-C
                finished, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for future in finished:
                    k = futures[future]
                    results[k] = future.result()
                    done_count += len(chunks[k])
                    if progress is not None:
                        progress(done_count, n)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        return [r for chunk in results if chunk is not None for r in chunk]


# ----------------------------------------------------------------------------
# Dask
# ----------------------------------------------------------------------------


def _import_distributed() -> Any:
    """The ``distributed`` module, or an ImportError saying how to install it."""
    try:
        import distributed
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    return distributed


def _check_address(address: str) -> None:
    """Raise ConfigError unless ``address`` reads ``PROTOCOL://HOST:PORT``."""
    text = address if isinstance(address, str) else repr(address)
    match = _ADDRESS.match(text.strip()) if isinstance(address, str) else None
    if match is None:
        raise ConfigError(
            f"scheduler {text}: not a scheduler address (expected tcp://HOST:PORT)", "scheduler"
        )
    port = int(match.group(3))
    if not 1 <= port <= 65535:
        raise ConfigError(
            f"scheduler {text}: port {port} outside 1..65535 (expected tcp://HOST:PORT)",
            "scheduler",
        )


def _reason(exc: BaseException) -> str:
    """Why a connection failed, in a few words: the innermost cause's message."""
    seen: list[BaseException] = []
    cause: BaseException | None = exc
    while cause is not None and cause not in seen:
        seen.append(cause)
        cause = cause.__cause__ or cause.__context__
    root = seen[-1]
    if isinstance(root, OSError) and root.strerror:
        return root.strerror
    text = str(root).splitlines()[0] if str(root) else ""
    return text or type(root).__name__


class DaskExecutor:
    """The workers of a Dask distributed cluster, fed in chunks of items.

    Make one with :meth:`connect` (a running scheduler) or :meth:`local`
    (worker processes on this machine), and use it as a context manager: on
    exit it closes its client and the cluster it started.

    Parameters
    ----------
    client : distributed.Client
        A connected client.
    chunk_size : int, optional
        Items per Dask task. Default: chosen per :meth:`map` so that there
        are about :data:`CHUNKS_PER_THREAD` chunks per worker thread.
    cluster : object, optional
        A cluster this executor started and closes with its client.

    Attributes
    ----------
    client : distributed.Client
        The client.
    chunk_size : int or None
        As given.
    """

    def __init__(
        self, client: Client, *, chunk_size: int | None = None, cluster: Any = None
    ) -> None:
        _check_chunk_size(chunk_size)
        self.client = client
        self.chunk_size = chunk_size
        self._cluster = cluster

    # -- constructors ----------------------------------------------------

    @classmethod
    def connect(
        cls,
        address: str,
        *,
        timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S,
        chunk_size: int | None = None,
    ) -> DaskExecutor:
        """An executor on a running scheduler.

        Parameters
        ----------
        address : str
            ``tcp://HOST:PORT`` (or ``tls://``, ``ws://``, ``wss://``).
        timeout_s : float, optional
            How long to try to reach the scheduler, s.
        chunk_size : int, optional
            Items per Dask task (default: see :class:`DaskExecutor`).

        Returns
        -------
        DaskExecutor

        Raises
        ------
        ConfigError
            ``scheduler ...``: a malformed address, or no scheduler reached
            within ``timeout_s``; or ``timeout_s`` not a positive number.
        ImportError
            If Dask is not installed.
        """
        _check_chunk_size(chunk_size)
        if isinstance(timeout_s, bool) or not (
            isinstance(timeout_s, int | float) and 0 < timeout_s < math.inf
        ):
            raise ConfigError(f"timeout_s = {timeout_s!r}: allowed range: > 0", "timeout_s")
        _check_address(address)
        address = address.strip()
        distributed = _import_distributed()
        try:
            client = distributed.Client(address, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                f"scheduler {address}: cannot connect within {timeout_s:g} s ({_reason(exc)})",
                "scheduler",
            ) from None
        return cls(client, chunk_size=chunk_size)

    @classmethod
    def local(cls, n_workers: int, *, chunk_size: int | None = None) -> DaskExecutor:
        """An executor on worker processes started on this machine.

        Starts a ``LocalCluster`` of ``n_workers`` processes of one thread
        each, listening on 127.0.0.1, without a dashboard; it is closed with
        the executor.

        Parameters
        ----------
        n_workers : int
            Worker processes, 1..:data:`MAX_DASK_WORKERS`.
        chunk_size : int, optional
            Items per Dask task (default: see :class:`DaskExecutor`).

        Returns
        -------
        DaskExecutor

        Raises
        ------
        ConfigError
            ``dask_workers`` out of range, or ``chunk_size`` < 1.
        ImportError
            If Dask is not installed.
        """
        if (
            isinstance(n_workers, bool)
            or not isinstance(n_workers, int)
            or not 1 <= n_workers <= MAX_DASK_WORKERS
        ):
            raise ConfigError(
                f"dask_workers = {n_workers!r}: allowed range: 1..{MAX_DASK_WORKERS}",
                "dask_workers",
            )
        _check_chunk_size(chunk_size)
        distributed = _import_distributed()
        import dask

        # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_ set, which turns off
        # glibc's adaptive mmap threshold: every large array of a run is then mapped and
        # faulted in afresh, and a run takes about twice as long. Start these without it.
        with dask.config.set({_TRIM_KEY: None}):
            cluster = distributed.LocalCluster(
                n_workers=n_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                # no dashboard; the scheduler's remaining HTTP routes (health, metrics)
                # on a free loopback port rather than on 8787, which may be taken
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                # the cluster's own log (a cancelled task, a busy worker killed on
                # close, a heartbeat lost while closing) is not the study's: a task's
                # error comes back to the caller as the exception it raised
                silence_logs=logging.CRITICAL,
            )
        try:
            client = distributed.Client(cluster, set_as_default=False)
        except BaseException:
            cluster.close()
            raise
        return cls(client, chunk_size=chunk_size, cluster=cluster)

    # -- context manager -------------------------------------------------

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close the client, and the cluster this executor started."""
        try:
            self.client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None

    # -- work ------------------------------------------------------------

    def describe(self) -> str:
        """Where the runs go, in a few words: ``"Dask, 2 workers (2 threads)"``."""
        workers = len(self.client.scheduler_info().get("workers", {}))
        return f"Dask, {workers} workers ({self.threads()} threads)"

    def threads(self) -> int:
        """Worker threads the scheduler has now (at least 1)."""
        return max(sum(self.client.nthreads().values()), 1)

    def chunk_size_for(self, n: int) -> int:
        """Items per Dask task for ``n`` items.

        Parameters
        ----------
        n : int
            Number of items.

        Returns
        -------
        int
            :attr:`chunk_size` if set, else ``ceil(n / (CHUNKS_PER_THREAD *
            threads))``, at least 1.
        """
        if self.chunk_size is not None:
            return self.chunk_size
        return max(1, math.ceil(n / (CHUNKS_PER_THREAD * self.threads())))

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Progress | None = None,
        batch: Batch[T, R] | None = None,
    ) -> list[R]:
        """Run ``fn`` on every item on the cluster, one Dask task per chunk of items.

        ``fn`` and the items must be picklable (a module-level function and
        plain data); the workers must have omnictrl installed. On Ctrl-C (or
        any error) the outstanding tasks are cancelled and the exception is
        re-raised.

        Parameters
        ----------
        fn : callable
            Applied to each item.
        items : sequence
            The work.
        progress : callable, optional
            ``progress(done, total)`` as chunks finish, counting items.
        batch : callable, optional
            Computes a chunk at once on a worker (see :meth:`Executor.map`).

        Returns
        -------
        list
            ``fn(item)`` in item order.
        """
        distributed = _import_distributed()
        n = len(items)
        if n == 0:
            return []
        chunks = _chunks(items, self.chunk_size_for(n))
        token = uuid.uuid4().hex[:12]
        futures = [
            self.client.submit(_run_chunk, fn, chunk, batch, key=f"omnictrl-chunk-{token}-{k}")
            for k, chunk in enumerate(chunks)
        ]
        where = {future.key: k for k, future in enumerate(futures)}
        results: list[list[R] | None] = [None] * len(chunks)
        try:
            done_count = 0
            for future in distributed.as_completed(futures, loop=self.client.loop):
                k = where[future.key]
                results[k] = future.result()
                done_count += len(chunks[k])
                if progress is not None:
                    progress(done_count, n)
        except BaseException:
            self.client.cancel(futures)
            raise
        return [r for chunk in results if chunk is not None for r in chunk]


# ----------------------------------------------------------------------------
# choosing one
# ----------------------------------------------------------------------------


@contextmanager
def open_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_workers: int | None = None,
    chunk_size: int | None = None,
) -> Iterator[Executor]:
    """The executor a study asks for, closed when the block ends.

    Parameters
    ----------
    workers : int, optional
        Threads of this process (default: every CPU), when neither
        ``scheduler`` nor ``dask_workers`` is given.
    scheduler : str, optional
        A running Dask scheduler, ``tcp://HOST:PORT``.
    dask_workers : int, optional
        Start that many local Dask worker processes.
    chunk_size : int, optional
        Items per task (threads: default 1; Dask: default about
        :data:`CHUNKS_PER_THREAD` chunks per worker thread).

    Yields
    ------
    Executor
        A :class:`ThreadExecutor` or a :class:`DaskExecutor`; the scheduler
        is reached (or the workers started) before the block runs.

    Raises
    ------
    ConfigError
        For both ``scheduler`` and ``dask_workers``, an unreachable or
        malformed scheduler, or a value out of range.
    """
    if scheduler is not None and dask_workers is not None:
        raise ConfigError(
            f"scheduler {scheduler} and dask_workers = {dask_workers}: "
            "use a running scheduler or start local workers, not both",
            "scheduler",
        )
    if scheduler is not None:
        with DaskExecutor.connect(scheduler, chunk_size=chunk_size) as executor:
            yield executor
    elif dask_workers is not None:
        with DaskExecutor.local(dask_workers, chunk_size=chunk_size) as executor:
            yield executor
    else:
        yield ThreadExecutor(workers, chunk_size=1 if chunk_size is None else chunk_size)
