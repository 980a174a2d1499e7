"""The Dask executor: the same runs on a dask.distributed cluster.

``DaskExecutor("tcp://host:8786")`` connects a ``distributed.Client`` to a
running scheduler; ``DaskExecutor("local")`` starts a ``LocalCluster`` of
``workers`` single-threaded worker processes on this machine (and stops it
on ``close``). Each task is ``worker.run_one`` (pure=False: two runs of one
scenario are two runs), gathered with ``as_completed`` as they finish.
Dask retries a task whose worker died on another worker; a task that keeps
killing its workers (``distributed.scheduler.allowed-failures``) is yielded
as a ``LostRun``.

Kernel loading: a Dask worker process lives for the whole sweep and keeps
biarticular imported, so it loads the kernels once, from the numba cache
(``_jit.cache_dir``) of its own installation; workers of one machine share
that cache directory.

dask is imported here only, when this executor is made: ``import
biarticular`` does not need it (``pip install biarticular[cluster]``).
"""

from __future__ import annotations

from collections.abc import Iterator

from .executor import Executor, LostRun, Task
from .worker import run_one


def _distributed():
    try:
        import distributed
    except ImportError as exc:
        raise ModuleNotFoundError(
            "a sweep on a Dask cluster needs dask.distributed: pip install 'dask[distributed]' "
            f"(or biarticular[cluster]); {exc}"
        ) from exc
    return distributed


class DaskExecutor(Executor):
    """Runs on a Dask cluster (module docstring).

    Args:
        scheduler: ``"local"`` (a new ``LocalCluster``) or a scheduler address
            (``tcp://host:port``).
        workers: with ``"local"``, the number of worker processes (None: one
            per CPU); ignored for a running cluster.
    """

    def __init__(self, scheduler: str, workers: int | None = None) -> None:
        if not isinstance(scheduler, str) or not scheduler:
            raise ValueError(
                f"scheduler must be 'local' or an address like 'tcp://host:8786', got {scheduler!r}"
            )
        distributed = _distributed()
        self._cluster = None
        if scheduler == "local":
            from .process_pool import default_workers

            n = default_workers() if workers is None else workers
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
            self._cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            )
            self._client = distributed.Client(self._cluster)
            self.description = f"a Dask LocalCluster of {n} worker process{'es' if n > 1 else ''}"
        else:
            try:
                self._client = distributed.Client(scheduler, timeout=30)
            except OSError as exc:
                raise OSError(f"Dask scheduler {scheduler}: cannot connect ({exc})") from exc
            self.description = f"the Dask cluster at {scheduler}"
        self._futures: list = []

    def rows(self, tasks: list[Task]) -> Iterator[dict | LostRun]:
        distributed = _distributed()
        futures = {}
        for t in tasks:
            future = self._client.submit(
                run_one, t.index, t.scenario, t.metrics, t.npz, pure=False
            )
            futures[future] = t.index
        self._futures = list(futures)
        for future in distributed.as_completed(futures):
            try:
                yield future.result()
            except distributed.client.FutureCancelledError:
                yield LostRun(futures[future], "cancelled")
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # KilledWorker: the task killed its workers
                yield LostRun(futures[future], f"{type(exc).__name__}: {exc}")
            finally:
                future.release()

    def close(self) -> None:
        if self._futures:
            self._client.cancel(self._futures)
            self._futures = []
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
