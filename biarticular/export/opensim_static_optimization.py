"""OpenSim's StaticOptimization analysis run on an exported model, its activations read back.

``opensim_static_optimization(model_file, times, q)`` writes the joint
angles as a coordinates file, runs OpenSim's ``AnalyzeTool`` with a
``StaticOptimization`` analysis on the .osim file (use the model's force set,
activation exponent 2, muscle physiology on, the convergence criterion
tightened from OpenSim's 1e-4) and reads the activations from the
``*_StaticOptimization_activation.sto`` storage file it writes.

OpenSim's formulation, per frame (a rigid tendon):

    minimise  sum_i a_i^2   subject to   sum_i a_i F_max,i f_L,i f_V,i cos(alpha_i) R_i
                                          + (passive forces) = tau(q, q', q''),  0 <= a_i <= 1

with tau from its inverse dynamics and q', q'' from splines through the
coordinates, so the analysed window should lie inside the data (the
splines are least accurate at the ends). ``ignore_passive=True`` turns the
muscles' passive fibre force off (``ignore_passive_fiber_force``), which is
then the QP of ``biarticular.box_qp`` on the moment arms scaled by
F_max f_L f_V cos(alpha) (docs/export.md, "Static optimization in OpenSim").
(OpenSim's analysis overrides each muscle's tension by a_i times that
scale, so the passive force does not enter it either way: the activations are
the same with the flag on or off, tests/test_osim_static_optimization.py.)

Needs the ``opensim`` package (``pip install opensim``; in the ``test`` extra).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ..errors import ModelError

#: StaticOptimization's optimizer_convergence_criterion (OpenSim's default 1e-4).
CONVERGENCE = 1e-10
#: StaticOptimization's optimizer_max_iterations (OpenSim's default 100).
MAX_ITERATIONS = 1000


def write_coordinates(path: Path, times: np.ndarray, q: np.ndarray, names) -> Path:
    """An OpenSim storage file of joint angles: time (s) and one column (rad) per coordinate."""
    lines = [
        "coordinates",
        "version=1",
        f"nRows={len(times)}",
        f"nColumns={1 + len(names)}",
        "inDegrees=no",
        "endheader",
        "\t".join(["time", *names]),
    ]
    for t, row in zip(times, q, strict=True):
        lines.append("\t".join(repr(float(x)) for x in (t, *row)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_storage(path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(times (n,), column labels, values (n, k)) of an OpenSim .sto file (after ``endheader``)."""
    text = Path(path).read_text(encoding="utf-8").splitlines()
    try:
        start = next(i for i, line in enumerate(text) if line.strip().lower() == "endheader")
    except StopIteration:
        raise ModelError(f"{path}: not an OpenSim storage file (no 'endheader' line)") from None
    labels = text[start + 1].split("\t")
    body = [line for line in text[start + 2 :] if line.strip()]
    rows = np.array([[float(x) for x in line.split()] for line in body])
    return rows[:, 0], [s.strip() for s in labels[1:]], rows[:, 1:]


def opensim_static_optimization(
    model_file: str | Path,
    times,
    q,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    ignore_passive: bool = True,
    results_dir: str | Path | None = None,
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Run OpenSim's StaticOptimization on ``model_file`` over the motion ``q(times)``.

    Args:
        model_file: an .osim file (e.g. from ``export_osim``).
        times: (n,) s, increasing. q: (n, 2) joint angles (rad), one column
            per coordinate of the model, in the model's coordinate order.
        t_start, t_end: the analysed window (s); default the whole motion.
        ignore_passive: turn the muscles' passive fibre force off.
        results_dir: where OpenSim writes its files; default a temporary
            directory removed afterwards.

    Returns:
        (times (k,), actuator names, activations (k, m)) read from
        OpenSim's activation storage file, one row per analysed frame.

    Raises:
        ModelError: OpenSim wrote no activation file.
    """
    import opensim as osim

    times = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    t0 = float(times[0] if t_start is None else t_start)
    t1 = float(times[-1] if t_end is None else t_end)
    with tempfile.TemporaryDirectory(prefix="biarticular-so-") as tmp:
        out = Path(results_dir) if results_dir is not None else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        model = osim.Model(str(model_file))
        names = [model.getCoordinateSet().get(j).getName() for j in range(q.shape[1])]
        coordinates = write_coordinates(out / "coordinates.sto", times, q, names)
        if ignore_passive:
            muscles = model.updMuscles()
            for i in range(muscles.getSize()):
                muscle = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(i))
                if muscle is not None:
                    muscle.set_ignore_passive_fiber_force(True)
        model.initSystem()
        so = osim.StaticOptimization()
        so.setName("StaticOptimization")
        so.setStartTime(t0)
        so.setEndTime(t1)
        so.setUseModelForceSet(True)
        so.setActivationExponent(2.0)
        so.setUseMusclePhysiology(True)
        so.setConvergenceCriterion(CONVERGENCE)
        so.setMaxIterations(MAX_ITERATIONS)
        model.addAnalysis(so)
        tool = osim.AnalyzeTool(model)
        tool.setName("so")
        tool.setModel(model)
        tool.setCoordinatesFileName(str(coordinates))
        tool.setLoadModelAndInput(True)
        tool.setLowpassCutoffFrequency(-1.0)
        tool.setInitialTime(t0)
        tool.setFinalTime(t1)
        tool.setResultsDir(str(out))
        tool.run()
        found = sorted(out.glob("*_StaticOptimization_activation.sto"))
        if not found:
            raise ModelError(f"{model_file}: OpenSim's StaticOptimization wrote no activation file")
        return read_storage(found[0])
