"""The local executor: a pool of worker processes on this machine.

Each process imports biarticular once and runs many tasks
(``concurrent.futures.ProcessPoolExecutor``); its initializer ignores SIGINT
(the parent, which owns the table, handles Ctrl-C and stops the pool) and
loads the kernels of the sweep's first run from the numba cache
(``worker.warm_up``): kernel loading is paid once per process. On POSIX the
processes are forked from the parent, which has biarticular imported and
the kernels loaded already (``warm_up`` in the parent, before the pool
starts: on a cold cache they are compiled once, not once per process);
elsewhere they are spawned and each loads them from the numba cache.

A process that dies (killed, out of memory) breaks the pool: the runs in
flight and those not started are yielded as ``LostRun`` and the sweep stops;
what finished is in the table, and a re-run does the rest.
"""

from __future__ import annotations

import concurrent.futures as cf
import gc
import multiprocessing
import os
import signal
from collections.abc import Iterator
from concurrent.futures.process import BrokenProcessPool

from .executor import Executor, LostRun, Task
from .worker import run_one, warm_up


def default_workers() -> int:
    """The number of CPUs this process may use (``os.sched_getaffinity``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _initialize(scenario) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if scenario is not None:
        warm_up(scenario)


class ProcessPoolExecutor(Executor):
    """``workers`` local processes (module docstring).

    Args:
        workers: number of processes, >= 1 (``default_workers()`` if None).
        warm: a scenario whose kernels each process loads before its first task.
    """

    def __init__(self, workers: int | None = None, warm=None) -> None:
        if workers is None:
            workers = default_workers()
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        if method == "fork" and warm is not None:
            # Loaded (or, on a cold cache, compiled) once here, before the
            # fork: every process starts with the kernels in memory.
            warm_up(warm)
        if method == "fork":
            # What the parent holds now (biarticular, numba, Pinocchio, the
            # loaded kernels) lives as long as it does: moved out of the
            # collector's reach, the children's collections do not write to
            # (and copy) those shared pages, and the parent's exit does not
            # walk them (0.2 s here; Python's gc.freeze documentation).
            gc.freeze()
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_initialize,
            initargs=(warm,),
        )
        self.description = f"{workers} local process{'es' if workers > 1 else ''}"

    def rows(self, tasks: list[Task]) -> Iterator[dict | LostRun]:
        futures = {
            self._pool.submit(run_one, t.index, t.scenario, t.metrics, t.npz): t.index
            for t in tasks
        }
        for future in cf.as_completed(futures):
            try:
                yield future.result()
            except BrokenProcessPool:
                yield LostRun(futures[future], "a worker process died")
            except KeyboardInterrupt as exc:
                yield LostRun(futures[future], f"interrupted in its worker ({exc})")

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        # The workers ignore SIGINT (the parent owns Ctrl-C); end them, or the
        # shutdown would wait for every run in flight. concurrent.futures has
        # no public way to reach its processes.
        for process in list(getattr(self._pool, "_processes", {}).values()):
            process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
