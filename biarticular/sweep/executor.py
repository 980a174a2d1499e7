"""Where a sweep's runs execute: the small interface both executors keep.

An ``Executor`` is given all the runs still to do and yields each one's row
as it finishes, in any order (``rows``); ``close`` stops the workers, runs
in flight included (a Ctrl-C or an error in the caller). The local process
pool (``process_pool.ProcessPoolExecutor``) and the Dask cluster
(``dask_cluster.DaskExecutor``) implement it; ``run_sweep`` does not know
which one it drives.

A run whose worker died (killed, out of memory) before it finished is not a
row: the executor yields a ``LostRun`` for it, and the sweep, resumed, runs
it again.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator
from dataclasses import dataclass


@dataclass(frozen=True)
class Task:
    """One run to do: ``worker.run_one(index, scenario, metrics, npz)``."""

    index: int
    scenario: object
    metrics: tuple[str, ...]
    npz: str | None = None


@dataclass(frozen=True)
class LostRun:
    """A run that did not finish: its worker died or was stopped (``reason``)."""

    index: int
    reason: str


class Executor(abc.ABC):
    """Runs tasks on workers and yields their rows as they finish (module docstring)."""

    #: How the progress line names the executor ("4 processes", "Dask at tcp://...").
    description: str = ""

    @abc.abstractmethod
    def rows(self, tasks: list[Task]) -> Iterator[dict | LostRun]:
        """Each task's row (``worker.run_one``'s dict) or ``LostRun``, as they finish."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop the workers (and any run still in flight); idempotent."""

    def abort(self) -> None:
        """Stop at once, without waiting for runs in flight (after Ctrl-C); then ``close``."""
        self.close()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
