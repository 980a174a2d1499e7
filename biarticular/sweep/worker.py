"""One run of a sweep, in a worker: simulate, summarise, never raise.

``run_one`` is what an executor sends to its workers (a process of the local
pool or a Dask worker): it simulates the run's scenario and returns the
table row, whatever happens. A run that diverges is a row with status
``"diverged"``; one whose muscles could not produce the torque (an
``InfeasibleTorque`` raised, or steps of the run recorded infeasible) is
``"infeasible"`` with its metrics; any other exception is ``"error"`` with
its message. Only an interrupt (Ctrl-C, a worker being shut down) escapes:
such a run did not finish and is not written, so that a resumed sweep runs
it again.

Kernel loading: a worker process imports biarticular once and keeps it, and
the compiled kernels come from the numba cache on disk (``_jit.cache_dir``,
the same directory for every process of one source tree), so a worker pays
for loading them once, at its first run (``warm_up`` does it before the
first run), never per run, and nothing is compiled when the cache is warm.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

from ..errors import InfeasibleTorque, SimulationDiverged, SimulationInterrupted
from ..scenario import Scenario
from ..simulation import simulate

#: Statuses of a table row.
ROW_STATUSES = ("ok", "diverged", "infeasible", "error")

_WARM: set[tuple] = set()


def warm_up(scenario: Scenario) -> None:
    """Load the kernels ``scenario``'s runs use (two control periods), once per
    process and kind of run (adaptation law, distribution, solver)."""
    key = (scenario.adaptation, scenario.distribution, scenario.qp_solver, scenario.prediction)
    if key in _WARM:
        return
    short = scenario.replace(duration=2.0 / scenario.control_rate, payload=[],
                             muscle_failures={})  # fmt: skip
    try:
        simulate(short, progress=False)
    except (ValueError, RuntimeError):
        pass  # the run itself will report it
    _WARM.add(key)


def run_one(index: int, scenario: Scenario, metrics: tuple[str, ...],
            npz: str | None = None) -> dict:  # fmt: skip
    """Simulate one run and return its row (never raises but for an interrupt).

    Args:
        index: the run's index (the row's ``run``).
        scenario: the run's scenario.
        metrics: the ``Result.summary()`` keys to keep.
        npz: where to save the run's result (``Result.save``, with its JSON),
            or None.

    Returns:
        ``{"run": index, "status": ..., "message": ..., "wall_s": s,
        "metrics": {key: value or None}}``; ``wall_s`` is the run's own
        wall time (simulation, summary and saving), kernel loading excluded.
    """
    warm_up(scenario)
    start = time.perf_counter()
    status, message, summary = "ok", "", {}
    try:
        with _one_thread():  # simulate computes the activations of the run
            result = simulate(scenario, progress=False)
            summary = result.summary()
        if summary["infeasible_steps"] > 0:
            status = "infeasible"
            message = (f"{summary['infeasible_steps']} of {len(result.t)} steps: the muscles "
                       "could not produce the torque")  # fmt: skip
        if npz is not None:
            result.save(Path(npz), overwrite=True, with_json=True)
    except SimulationInterrupted:
        raise
    except SimulationDiverged as exc:
        status, message = "diverged", str(exc)
        if exc.result is not None and len(exc.result.t) > 1:
            try:  # the samples up to the divergence
                summary = exc.result.summary()
            except Exception:  # a record too short or too broken to summarise
                summary = {}
    except InfeasibleTorque as exc:
        status, message = "infeasible", str(exc)
    except Exception as exc:  # a row, not a crash of the sweep
        status, message = "error", f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - start
    return {
        "run": index,
        "status": status,
        "message": " ".join(message.split()),  # one line: a row is a line of the table
        "wall_s": wall,
        "metrics": {m: _plain(summary.get(m)) for m in metrics},
    }


@contextmanager
def _one_thread():
    """numba's parallel kernels on one thread for the block (numba's thread count is
    per thread; restored after). A sweep's parallelism is its worker processes: a
    run's batched muscle geometry (its activations after the run) stays on the
    run's core instead of taking the other workers' cores from them."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def _plain(value):
    """A summary value as plain Python (float, int, None, nested lists)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
