"""Where the population is evaluated: in this process, a process pool, or a Dask cluster.

Besides the GA's :meth:`Runner.evaluate`, every runner maps any picklable
function over a list of tasks with :meth:`Runner.map_unordered` (the
robustness campaigns use it); results come back as they complete, so a
task's result must say which task it belongs to.

A runner splits the rows of one generation into chunks of even work
(:func:`split_rows`), evaluates each chunk with :func:`evaluate_chunk` and
puts the results back in the original order. A chunk of (P, 4) impedance gains with
eq. (75)'s :class:`~multifinger.tuning.FitnessWeights` goes to
:func:`multifinger.tuning.evaluate.evaluate_population`, a chunk of gain-set
values with a :class:`~multifinger.tuning.TuningObjective` to
:func:`multifinger.tuning.objective.evaluate_objective` (both looked up at
call time, so a faster evaluator swapped in there is used). The evaluation of an
individual does not depend on its chunk, so every runner gives the same
fitness for the same population.

Runners hold live resources (a pool, a client) that cannot be pickled:
:meth:`Runner.__getstate__` drops them, and they are created again on first
use after loading (or :meth:`Runner.attach` does it explicitly).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import ArgumentError, MultifingerError
from multifinger.lifecycle import pool_worker_init
from multifinger.scenarios import Scenario
from multifinger.tuning.fitness import FitnessWeights

if TYPE_CHECKING:
    from multifinger.tuning.objective import TuningObjective

log = logging.getLogger(__name__)

#: What a chunk is scored by: eq. (75)'s weights (impedance gains) or an objective.
Objective = Union[FitnessWeights, "TuningObjective"]


class RunnerError(MultifingerError):
    """A pool or cluster cannot be started or reached."""


def evaluate_chunk(
    scenario: Scenario, gains: np.ndarray, weights: Objective
) -> tuple[np.ndarray, int]:
    """Evaluate one chunk (runs in a worker).

    Args:
        scenario: The scenario tuned.
        gains: (P, 4) impedance gains with eq. (75)'s weights, or (P, n_var)
            gain-set values with an objective.
        weights: :class:`~multifinger.tuning.FitnessWeights` (the current
            ``evaluate_population``) or a :class:`~multifinger.tuning.TuningObjective`
            (the current ``evaluate_objective``).
    """
    from multifinger.tuning import evaluate, objective

    if isinstance(weights, objective.TuningObjective):
        return objective.evaluate_objective(scenario, gains, weights)
    return evaluate.evaluate_population(scenario, gains, weights)


def split_rows(
    scenario: Scenario, gains: np.ndarray, weights: Objective, n_chunks: int
) -> list[np.ndarray]:
    """Row indices of at most ``n_chunks`` chunks of one generation, with even work.

    A chunk runs its rows in lockstep, so its time is set by how many of them
    are simulated (:func:`~multifinger.tuning.objective.simulated_rows`); rows
    that score a penalty without simulating are shared out separately. Each
    chunk's indices are increasing; together they cover every row once.
    """
    from multifinger.tuning.objective import simulated_rows

    n_chunks = max(1, min(n_chunks, len(gains)))
    if n_chunks == 1:
        return [np.arange(len(gains))]
    simulated = simulated_rows(scenario, gains, weights)
    busy = np.array_split(np.flatnonzero(simulated), n_chunks)
    idle = np.array_split(np.flatnonzero(~simulated), n_chunks)[::-1]  # fill the short ones
    chunks = [np.sort(np.concatenate([b, i])) for b, i in zip(busy, idle)]
    return [c for c in chunks if len(c)]


def _merge(
    parts: list[tuple[np.ndarray, int]], chunks: list[np.ndarray], size: int
) -> tuple[np.ndarray, int]:
    """The chunks' fitness back in row order, and their total simulated steps."""
    fitness = np.empty(size)
    for (f, _), rows in zip(parts, chunks):
        fitness[rows] = np.asarray(f, dtype=float)
    return fitness, int(sum(int(n) for _, n in parts))


class Runner:
    """Evaluates a population; the base class runs everything in this process."""

    #: Shown in reports.
    kind = "serial"

    def evaluate(
        self, scenario: Scenario, gains: np.ndarray, weights: Objective
    ) -> tuple[np.ndarray, int]:
        """Fitness (P,) of the rows of ``gains`` and the simulated steps."""
        return evaluate_chunk(scenario, np.asarray(gains, dtype=float), weights)

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]]
    ) -> Iterator[Any]:
        """Yield ``fn(*task)`` for every task, in the order they complete.

        The base class runs them one after the other in this process.
        """
        for task in tasks:
            yield fn(*task)

    def attach(self) -> None:
        """(Re)create the live resources, if any."""

    def close(self) -> None:
        """Release the live resources, if any."""

    def describe(self) -> dict[str, Any]:
        """JSON description."""
        return {"kind": self.kind}

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialRunner(Runner):
    """The whole population as one call, in this process."""


class ProcessRunner(Runner):
    """Local processes (:class:`concurrent.futures.ProcessPoolExecutor`).

    Args:
        workers: Number of processes (and chunks per generation), >= 1.
    """

    kind = "processes"

    def __init__(self, workers: int) -> None:
        self.workers = v.integer(workers, "workers", 1, error=ArgumentError)
        self._pool: Executor | None = None

    def attach(self) -> None:
        """Start the pool (if not running); its workers die with this process."""
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                initializer=pool_worker_init,
                initargs=(os.getpid(),),
            )

    def evaluate(
        self, scenario: Scenario, gains: np.ndarray, weights: Objective
    ) -> tuple[np.ndarray, int]:
        """One chunk per worker, results in row order."""
        gains = np.asarray(gains, dtype=float)
        if len(gains) == 0:
            return np.zeros(0), 0
        self.attach()
        assert self._pool is not None
        chunks = split_rows(scenario, gains, weights, self.workers)
        futures = [self._pool.submit(evaluate_chunk, scenario, gains[c], weights) for c in chunks]
        try:
            return _merge([f.result() for f in futures], chunks, len(gains))
        except BaseException as e:
            for f in futures:
                f.cancel()
            if isinstance(e, KeyboardInterrupt):  # Ctrl-C or SIGTERM: do not wait for them
                self.terminate()
            raise

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]]
    ) -> Iterator[Any]:
        """Yield ``fn(*task)`` for every task as the pool's workers complete them.

        An interruption (Ctrl-C, SIGTERM) stops the workers at once; another
        error cancels the tasks not yet started.
        """
        if not tasks:
            return
        self.attach()
        assert self._pool is not None
        futures = [self._pool.submit(fn, *task) for task in tasks]
        try:
            for future in as_completed(futures):
                yield future.result()
        except BaseException as e:
            for f in futures:
                f.cancel()
            if isinstance(e, KeyboardInterrupt):
                self.terminate()
            raise
        finally:  # a consumer that stops early (GeneratorExit) cancels the rest
            for f in futures:
                f.cancel()

    def terminate(self) -> None:
        """Stop the workers now, abandoning the chunks they are evaluating."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # concurrent.futures has no public way to stop running tasks.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for p in processes:
            with contextlib.suppress(Exception):
                p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(Exception):
                p.join(timeout=5)

    def close(self) -> None:
        """Shut the pool down (interrupted: stop the workers, as :meth:`terminate`)."""
        if self._pool is None:
            return
        try:
            self._pool.shutdown(wait=True, cancel_futures=True)
        except BaseException:
            self.terminate()
            raise
        self._pool = None

    def describe(self) -> dict[str, Any]:
        """JSON description."""
        return {"kind": self.kind, "workers": self.workers}

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_pool"] = None
        return state


class DaskRunner(Runner):
    """A Dask distributed cluster (``dask scheduler`` + ``dask worker``).

    Args:
        scheduler: Scheduler address such as ``tcp://10.0.0.5:8786``, or a
            :class:`distributed.Client` (not closed by :meth:`close`).
        chunks: Chunks per generation (default: the cluster's worker threads).
        timeout: Seconds to wait for the scheduler.
    """

    kind = "dask"

    def __init__(self, scheduler: Any, chunks: int | None = None, timeout: float = 10.0) -> None:
        if chunks is not None:
            v.integer(chunks, "workers", 1, error=ArgumentError)
        self.chunks = chunks
        self.timeout = timeout
        if isinstance(scheduler, str):
            self.address: str | None = scheduler
            self._client: Any = None
            self._own = True
        else:
            try:
                self.address = scheduler.scheduler.address
            except AttributeError:
                self.address = None
            self._client = scheduler
            self._own = False

    def attach(self) -> None:
        """Connect to the scheduler (if not connected).

        Raises:
            RunnerError: If the scheduler cannot be reached.
        """
        if self._client is not None:
            return
        if not self.address:
            raise RunnerError("no Dask scheduler address to connect to")
        try:
            from distributed import Client
        except ImportError as e:  # pragma: no cover - distributed is installed here
            raise RunnerError(f"--scheduler needs the 'distributed' package ({e})") from None
        try:
            self._client = Client(self.address, timeout=self.timeout)
        except (OSError, TimeoutError, ValueError) as e:
            raise RunnerError(f"cannot reach the Dask scheduler at {self.address}: {e}") from None
        self._own = True

    def _n_chunks(self, population: int) -> int:
        if self.chunks is not None:
            return min(self.chunks, population)
        threads = sum(self._client.nthreads().values()) if self._client is not None else 1
        return max(1, min(threads, population))

    def evaluate(
        self, scenario: Scenario, gains: np.ndarray, weights: Objective
    ) -> tuple[np.ndarray, int]:
        """One task per chunk on the cluster, results in row order."""
        gains = np.asarray(gains, dtype=float)
        if len(gains) == 0:
            return np.zeros(0), 0
        self.attach()
        client = self._client
        chunks = split_rows(scenario, gains, weights, self._n_chunks(len(gains)))
        futures = [
            client.submit(evaluate_chunk, scenario, gains[c], weights, pure=False) for c in chunks
        ]
        try:
            return _merge(client.gather(futures), chunks, len(gains))
        except BaseException:
            client.cancel(futures)
            raise

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]]
    ) -> Iterator[Any]:
        """Yield ``fn(*task)`` for every task (one Dask task each) as they complete."""
        if not tasks:
            return
        self.attach()
        from distributed import as_completed as dask_as_completed

        client = self._client
        futures = [client.submit(fn, *task, pure=False) for task in tasks]
        try:
            for future in dask_as_completed(futures):
                yield future.result()
        finally:  # done, failed, interrupted or abandoned: nothing left running
            client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        """Close the client if this runner opened it."""
        if self._client is not None and self._own:
            self._client.close()
        self._client = None if self._own else self._client

    def describe(self) -> dict[str, Any]:
        """JSON description."""
        return {"kind": self.kind, "scheduler": self.address, "chunks": self.chunks}

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_client"] = None
        state["_own"] = True
        return state


def make_runner(workers: int = 1, scheduler: Any = None) -> Runner:
    """The runner for ``--workers`` / ``--scheduler``.

    Args:
        workers: Local processes (1: in this process); with a scheduler, the
            number of chunks per generation (1: one per cluster thread).
        scheduler: Dask scheduler address or client, or None.
    """
    v.integer(workers, "workers", 1, error=ArgumentError)
    if scheduler is not None:
        return DaskRunner(scheduler, chunks=workers if workers > 1 else None)
    if workers > 1:
        return ProcessRunner(workers)
    return SerialRunner()


__all__ = [
    "DaskRunner",
    "ProcessRunner",
    "Runner",
    "RunnerError",
    "SerialRunner",
    "evaluate_chunk",
    "make_runner",
    "split_rows",
]
