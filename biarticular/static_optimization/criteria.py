"""The static-optimization criteria: names, variables, weights per muscle.

* ``"activation2"``: sum w_i a_i^2, OpenSim's static optimization (Anderson &
  Pandy 2001); in activations, by the dual Newton solver (``quadratic``);
* ``"force2"``: sum w_i (F_i / F_max,i)^2, ``QPDistributor``'s criterion with
  the Hill model's bounds; in forces, dual Newton;
* ``"volume2"``: sum w_i V_i a_i^2, V_i = F_max,i l_opt,i / mean(V); in
  activations, dual Newton;
* ``"activation3"``: sum w_i a_i^3 (Crowninshield & Brand 1981); in
  activations, Newton on the dual in numpy (``cubic``);
* ``"minmax"``: max_i w_i a_i (Rasmussen et al. 2001), then sum w_i a_i^2
  among its minimisers; closed form plus dual Newton (``minmax``).

A reserve's activation a_j enters each like a muscle's with weight 1 (a_j^2,
|a_j|^3, |a_j| in the peak; for "force2", (tau_j / T_j)^2). w = ``weights``
(ones by default).
"""

from __future__ import annotations

import numpy as np

from .problem import ACTIVATION, FORCE

__all__ = ["CRITERIA", "QUADRATIC", "muscle_costs", "space_of"]

#: Every criterion, in the order of the module docstring's table.
CRITERIA = ("activation2", "force2", "volume2", "activation3", "minmax")
#: Those solved by the compiled quadratic kernel (the loop's fast path).
QUADRATIC = ("activation2", "force2", "volume2")


def space_of(criterion: str) -> int:
    """``problem.FORCE`` for "force2", ``problem.ACTIVATION`` for the others."""
    return FORCE if criterion == "force2" else ACTIVATION


def muscle_costs(criterion: str, weights: np.ndarray, f_max: np.ndarray,
                 f_max_nominal: np.ndarray, l_opt: np.ndarray) -> np.ndarray:
    """(n,) the criterion's weight c_i of each muscle's variable (``problem``).

    "force2": w_i / F_max,i^2 (1/N^2; a failed muscle, F_max = 0, gets
    w_i / max(F_max)^2: finite, and irrelevant since its force is fixed);
    "volume2": w_i V_i / mean(V) with the nominal F_max (a failure does not
    change the others' weights); the rest: w_i.
    """
    if criterion == "force2":
        ref = float(np.max(f_max)) if np.any(f_max > 0) else 1.0
        return np.ascontiguousarray(weights / np.where(f_max > 0, f_max, ref) ** 2)
    if criterion == "volume2":
        volume = f_max_nominal * l_opt
        return np.ascontiguousarray(weights * volume / float(np.mean(volume)))
    return np.ascontiguousarray(weights, dtype=float)
