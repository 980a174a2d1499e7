"""Static optimization: muscle activations of least effort with the Hill model.

At a state (q, q') and a joint torque tau, find the activations a (n,) in
[0, 1] (and the activations of optional reserve actuators) that minimise a
criterion subject to

    sum_i (a_i g_i + p_i) r_i + reserves = tau,
    g_i = F_max,i f_L f_V cos(alpha_i),   p_i = F_max,i f_PE cos(alpha_i),

the force-length-velocity capacity and passive force of ``biarticular.hill``
at the fibre state of (q, q') (docs/hill.md), the moment arms r_i of
``MuscleSet`` (docs/distribution.md, "Static optimization"). OpenSim's Static
Optimization solves this with sum a^2 and no passive force; here the passive
force is in (``passive=True``), five criteria are offered, and every answer is
exact to its KKT conditions. One concept per file:

* ``hill_terms``: g and p at one state, through ``biarticular.hill`` and compiled;
* ``problem``: the criterion's variables, rows, bounds and weights, and back;
* ``criteria``: the five criteria and their weights;
* ``quadratic``: "activation2", "force2", "volume2" by the exact dual Newton
  solver of ``box_qp`` (lower bounds), warm-started, and the loop's fused kernel;
* ``cubic``: "activation3" by Newton on its two-dimensional dual;
* ``minmax``: "minmax", the smallest peak in closed form, then a least-squares
  tie-break;
* ``least_violation``: the closest admissible answer to an unreachable torque;
* ``result``: ``StaticOptimizationResult``, a ``Distribution`` with activations,
  passive forces and reserve torques;
* ``optimizer``: ``StaticOptimization``, ``solve`` and the fast path
  ``solve_unchecked``.
"""

from __future__ import annotations

from .criteria import CRITERIA, QUADRATIC
from .hill_terms import HillTerms, hill_terms
from .optimizer import StaticOptimization
from .result import StaticOptimizationResult

__all__ = [
    "CRITERIA",
    "QUADRATIC",
    "HillTerms",
    "StaticOptimization",
    "StaticOptimizationResult",
    "hill_terms",
]
