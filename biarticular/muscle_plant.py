"""The plant's muscles in muscle mode: activations as states, Hill forces at the true state.

With ``Scenario.actuation = "muscle"`` the simulated arm is driven by its own
muscles (docs/control.md, "Muscle mode"). Each muscle i has an activation a_i,
a state integrated with q and q' in the same RK4 step (``plant.rk4_step`` with
``activations``), driven by the excitation u_i the controller holds over the
control period (``biarticular.activation_dynamics``)::

    d/dt (q, q', a) = (q', ABA(q, q', tau(q, q', a)), r(u, a))

    tau(q, q', a) = R(q)^T F + tau_reserve,   F_i = a_i g_i(q, q') + p_i(q, q')
    g_i = F_max,i f_L(l~_i) f_V(v~_i) cos(alpha_i),   p_i = F_max,i f_PE(l~_i) cos(alpha_i)

the rigid-tendon Hill model of ``biarticular.hill`` (De Groote et al. 2016,
eq. S1, passive force included) at the plant's true fibre length and speed:
the musculotendon length L(q) and lengthening speed L' = -R(q) q' of the
plant's own ``MuscleSet`` (``Scenario.plant_muscles``: another muscle file, or
the controller's muscles with scaled parameters), evaluated at every RK4
stage. f_V is clipped at 0 beyond the maximum shortening speed, as in the
static optimization's ``hill_terms`` (a muscle shortening faster than v_max
makes no active force). A failed muscle has F_max = 0: no force at all.

``plant_muscle_kernel`` is the compiled one-state evaluation (the geometry of
``muscle_kernel.one_posture_geometry``, the curves of ``hill_terms_kernel``,
the rates of ``activation_dynamics.rate_kernel``); ``PlantMuscles`` holds the
state and calls it at each stage and at each control instant (the record).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import float64, int64, types

from ._jit import EntryPoint, kernel
from .activation_dynamics import SMOOTHING, rate_kernel
from .muscle_kernel import one_posture_geometry
from .plant import rk4_step
from .static_optimization.hill_terms import hill_terms_kernel, muscle_table

__all__ = ["MuscleSample", "PlantMuscles", "plant_muscle_entry", "plant_muscle_kernel"]


@kernel
def plant_muscle_kernel(q0: float, q1: float, v0: float, v1: float, r0: float, r1: float,
                        a, u, elbow_sign: float, elbow0_x: float, elbow0_y: float, seg_int,
                        seg_real, table, b: float, out) -> int:
    """The plant's muscles at one state (q, q', a), compiled (module docstring).

    The state as floats and the activations and excitations as they are:
    numba's call overhead grows with the array arguments, and packing the
    state into one array costs more in Python than it saves (this runs at
    every RK4 stage).

    Args:
        (q0, q1): q (rad); (v0, v1): q' (rad/s); (r0, r1): a torque added at
            the joints (the reserve actuators', N m).
        a, u: (n,) the activations and the excitations (held over the period).
        elbow_sign ... seg_real: ``MuscleSet.kernel_tables`` of the plant's muscles.
        table: (8, n) the six rows of ``hill_terms.muscle_table`` (F_max 0 for a
            failed muscle), then tau_act and tau_deact (s).
        b: the tanh switch's smoothness.
        out: (4n + 2,) output: forces F (N), fibre lengths l_M (m), fibre
            velocities v_M (m/s, lengthening positive), da/dt (1/s), and the
            torque R^T F + reserve (N m).

    Returns:
        -1, or the first muscle whose fibre length is <= 0 (outputs unset).
    """
    n = table.shape[1]
    L = np.empty(n)
    R = np.empty((n, 2))
    one_posture_geometry(q0, q1, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, L, R)
    for i in range(n):
        R[i, 0], R[i, 1] = -R[i, 0], -R[i, 1]
    g = np.empty(n)
    p = np.empty(n)
    bad = hill_terms_kernel(L, R, v0, v1, table, True, True, g, p)
    if bad >= 0:
        return bad
    t0, t1 = r0, r1
    for i in range(n):
        f = a[i] * g[i] + p[i]
        out[i] = f
        t0 += R[i, 0] * f
        t1 += R[i, 1] * f
        along = L[i] - table[2, i]
        height = table[4, i]
        l_m = math.sqrt(along * along + height * height)
        out[n + i] = l_m
        out[2 * n + i] = -(R[i, 0] * v0 + R[i, 1] * v1) * (along / l_m)
        out[3 * n + i] = rate_kernel(u[i], a[i], table[6, i], table[7, i], b)
    out[4 * n] = t0
    out[4 * n + 1] = t1
    return -1


# The types ``PlantMuscles`` calls the kernel with (``_jit.EntryPoint``: no per-call
# typing; it runs at every RK4 stage): a and u (n,) float64 (the ``activations``
# property and ``advance`` see to it), the geometry as ``muscle_kernel.segment_tables``
# makes it, C tables.
plant_muscle_entry = EntryPoint(plant_muscle_kernel, int64(
    float64, float64, float64, float64, float64, float64, float64[:], float64[:], float64,
    float64, float64, types.Array(int64, 2, "C"), types.Array(float64, 2, "C"),
    types.Array(float64, 2, "C"), float64, float64[::1]))


class MuscleSample(NamedTuple):
    """The plant's muscles at one instant: forces (n,) N, the joint torque (2,) N m
    they (and the reserves) apply, fibre lengths (n,) m and velocities (n,) m/s."""

    forces: np.ndarray
    tau: np.ndarray
    fiber_lengths: np.ndarray
    fiber_velocities: np.ndarray


class PlantMuscles:
    """The muscles that drive the plant in muscle mode (module docstring).

    Args:
        muscles: the plant's ``MuscleSet`` (its Hill parameters, time constants
            ``activation_time_constant`` / ``deactivation_time_constant`` and
            geometry; possibly not the controller's).

    Attributes:
        names: the muscle names.
        activations: (n,) the current activation states (set by ``start``,
            advanced by ``advance``).
        reserve: (2,) torque of the reserve actuators held over the period (N m).
    """

    def __init__(self, muscles) -> None:
        self.muscles = muscles
        self.names = tuple(muscles.names)
        self.n = len(self.names)
        self._geometry = muscles.kernel_tables
        self.t_act = np.ascontiguousarray(muscles.activation_time_constant, dtype=float)
        self.t_deact = np.ascontiguousarray(muscles.deactivation_time_constant, dtype=float)
        self._table = np.ascontiguousarray(np.vstack([muscle_table(muscles), self.t_act,
                                                      self.t_deact]))  # fmt: skip
        self.activations = np.zeros(self.n)
        self.reserve = np.zeros(2)
        self._none = np.zeros(self.n)

    def fail(self, name: str) -> None:
        """Muscle ``name`` makes no force from now on (F_max = 0; its activation goes on)."""
        self._table[0, self.names.index(name)] = 0.0

    @property
    def activations(self) -> np.ndarray:
        """(n,) float64: the current activation states (a copy is stored on assignment
        when the value is not already a float64 (n,) array)."""
        return self._activations

    @activations.setter
    def activations(self, value) -> None:
        self._activations = self._vector("activations", value)

    def _vector(self, name: str, value) -> np.ndarray:
        # what the kernel's entry point reads as (n,) float64, checked here once
        if not (type(value) is np.ndarray and value.dtype == np.float64
                and value.shape == (self.n,)):  # fmt: skip
            value = np.asarray(value, dtype=float)
            if value.shape != (self.n,):
                raise ValueError(f"PlantMuscles.{name} must be ({self.n},) (one per muscle: "
                                 f"{', '.join(self.names)}), got shape {value.shape}")
        return value

    def start(self, activations: np.ndarray) -> None:
        """Set the activation states (n,) (the run's start)."""
        self.activations = np.array(activations, dtype=float)

    def _evaluate(self, q0, q1, v0, v1, a, u) -> np.ndarray:
        """``plant_muscle_kernel``'s output (4n + 2,) at q, q' (floats) and a, u (n,)."""
        out = np.empty(4 * self.n + 2)
        r0, r1 = self.reserve.tolist()
        code = plant_muscle_entry.call(q0, q1, v0, v1, r0, r1, a, u, *self._geometry,
                                       self._table, SMOOTHING, out)  # fmt: skip
        if code >= 0:
            raise ValueError(
                f"the plant's muscle {self.names[code]} is not longer than its tendon at "
                f"q = [{q0:.6g}, {q1:.6g}] rad: with a rigid tendon its fibre length would be <= 0"
            )
        return out

    def sample(self, q: np.ndarray, v: np.ndarray) -> MuscleSample:
        """Forces, torque, fibre lengths and speeds at the true state q, v (2,) and the
        current activations (the record of a control instant)."""
        q0, q1 = q.tolist()
        v0, v1 = v.tolist()
        out, n = self._evaluate(q0, q1, v0, v1, self.activations, self._none), self.n
        return MuscleSample(out[:n], out[4 * n:], out[n:2 * n], out[2 * n:3 * n])

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque (2,) N m of ``sample`` alone (R^T F + reserve at q, v and the
        current activations): the controller's belief in muscle mode, every period."""
        q0, q1 = q.tolist()
        v0, v1 = v.tolist()
        return self._evaluate(q0, q1, v0, v1, self.activations, self._none)[4 * self.n:]

    def advance(self, plant, q, v, u: np.ndarray, h: float, steps: int):
        """Integrate (q, q', a) over ``steps`` RK4 steps of h (s) with the excitations u
        (n,) held; returns the new (q, v) and updates ``activations``."""
        u = self._vector("excitations", u)
        evaluate, n = self._evaluate, self.n

        def stage(x, w, a):
            out = evaluate(x[0], x[1], w[0], w[1], a, u)
            return out[4 * n:], out[3 * n:4 * n]

        q, v, self.activations = rk4_step(plant.model, plant.data, q, v, h, stage, steps,
                                          activations=self.activations)  # fmt: skip
        return q, v
