"""``run_sweep``: every run of a sweep not yet in its table, on an executor.

The order of work: the sweep is validated (``Sweep.load`` / ``from_dict``,
every run's scenario), the output directory opened (``RunTable.open``:
resumed, or refused if it holds another sweep), then the runs not in the
table are sent to the executor (the local process pool, or Dask with
``scheduler``) and each row is appended as it arrives. Ctrl-C stops the
workers and keeps every row written; the next call with the same sweep and
directory runs only the missing runs and reports the others as reused.
Progress is a tqdm bar in this process (runs done, failed, time left), the
same whichever executor runs them.
"""

from __future__ import annotations

import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from .executor import Executor, LostRun, Task
from .spec import Sweep
from .table import RunTable

#: Where ``save_results`` puts each run's result: ``DIR/results/run-NNNNN.npz`` (+ .json).
RESULTS = "results"


@dataclass
class SweepReport:
    """What ``run_sweep`` did.

    Attributes:
        table: ``DIR/runs.csv``.
        total: runs in the sweep.
        reused: runs already in the table (not run again).
        ran: runs done by this call (rows written).
        lost: runs that did not finish (a worker died, Ctrl-C): not in the
            table; a re-run does them.
        statuses: rows by status over the whole table.
        figures: the figure files written.
        wall_s: this call's wall time (s).
        interrupted: stopped by Ctrl-C.
    """

    table: Path
    total: int
    reused: int = 0
    ran: int = 0
    lost: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)
    wall_s: float = 0.0
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        """Every run of the sweep has its row."""
        return sum(self.statuses.values()) == self.total

    def text(self) -> str:
        """A few lines for the terminal."""
        counts = ", ".join(f"{n} {s}" for s, n in sorted(self.statuses.items())) or "none"
        lines = [
            f"{self.total} runs: {self.ran} ran, {self.reused} reused from {self.table}"
            + (f", {self.lost} lost (re-run to do them)" if self.lost else ""),
            f"table: {sum(self.statuses.values())} rows ({counts}), {self.wall_s:.1f} s",
        ]
        lines += [f"figure: {p}" for p in self.figures]
        return "\n".join(lines)


def run_sweep(
    sweep,
    out,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    save_results: bool = False,
    progress: bool = True,
    figures: bool = True,
    executor: Executor | None = None,
) -> SweepReport:
    """Run every run of ``sweep`` not yet in ``out/runs.csv``; returns a ``SweepReport``.

    Args:
        sweep: a ``Sweep`` or the path of a sweep TOML file (``Sweep.load``).
        out: the output directory (created).
        workers: local worker processes (default: one per CPU), or with
            ``scheduler="local"`` the LocalCluster's workers.
        scheduler: None for the local process pool; ``"local"`` for a new Dask
            LocalCluster; ``"tcp://host:port"`` for a running Dask scheduler.
        force: start afresh in a directory that holds another sweep's table.
        save_results: also save each run's result as
            ``out/results/run-NNNNN.npz`` (and its .json).
        progress: a tqdm bar on stderr (runs done, failed, time left).
        figures: draw the figures (``figures.draw``) once the table is whole.
        executor: an ``Executor`` to use instead (``workers`` / ``scheduler``
            ignored; closed when done).

    Raises:
        ModelError / ValueError: a bad sweep (before any run, naming the axis
            and field).
        FileExistsError: ``out`` holds another sweep's table and not ``force``.
        KeyboardInterrupt: Ctrl-C; every row already written is kept (the
            report of what was kept is on stderr).
    """
    start = time.perf_counter()
    if isinstance(sweep, (str, os.PathLike)):
        sweep = Sweep.load(sweep)
    if not isinstance(sweep, Sweep):
        raise TypeError(f"sweep must be a biarticular.Sweep or a sweep file path, got {sweep!r}")
    runs = sweep.runs()
    table = RunTable.open(sweep, out, force=force)
    report = SweepReport(table=table.path, total=len(runs), reused=len(table.done))
    todo = [r for r in runs if r.index not in table.done]
    results = Path(out) / RESULTS
    tasks = [
        Task(r.index, r.scenario, sweep.metrics,
             str(results / f"run-{r.index:05d}.npz") if save_results else None)
        for r in todo
    ]  # fmt: skip
    by_index = {r.index: r for r in runs}
    failed = sum(1 for c in table.done.values() if c[-3] != "ok")
    if tasks:
        if executor is None:
            executor = _executor(workers, scheduler, todo[0].scenario, len(tasks))
        bar = tqdm(total=len(runs), initial=len(table.done), unit="run", file=sys.stderr,
                   disable=not progress, dynamic_ncols=True,
                   desc=f"sweep on {executor.description}")  # fmt: skip
        bar.set_postfix(failed=failed, refresh=False)
        try:
            for row in executor.rows(tasks):
                if isinstance(row, LostRun):
                    report.lost += 1
                    continue
                table.append(by_index[row["run"]], row)
                report.ran += 1
                failed += row["status"] != "ok"
                bar.set_postfix(failed=failed, refresh=False)
                bar.update(1)
        except KeyboardInterrupt:
            report.interrupted = True
            executor.abort()
            bar.close()
            _finish(report, table, sweep, start, figures=False)
            print(f"sweep interrupted (Ctrl-C): {report.text()}", file=sys.stderr)
            raise
        bar.close()
        executor.close()
    _finish(report, table, sweep, start, figures)
    return report


def _executor(workers, scheduler, warm, n_tasks) -> Executor:
    if scheduler is None:
        from .process_pool import ProcessPoolExecutor, default_workers

        n = default_workers() if workers is None else workers
        if isinstance(n, int) and not isinstance(n, bool) and n > n_tasks:
            n = max(1, n_tasks)  # no idle process to start
        return ProcessPoolExecutor(n, warm=warm)
    from .dask_cluster import DaskExecutor

    return DaskExecutor(scheduler, workers)


def _finish(report: SweepReport, table: RunTable, sweep, start: float, figures: bool) -> None:
    report.statuses = dict(Counter(c[-3] for c in table.done.values()))
    if report.complete:
        table.finish()
        if figures:
            from .figures import draw

            report.figures = draw(sweep, table.rows(), table.directory)
    report.wall_s = time.perf_counter() - start
