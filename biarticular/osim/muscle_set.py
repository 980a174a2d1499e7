"""``OsimMuscleSet``: an imported OpenSim model's muscles, as the static optimization uses them.

The same interface as ``biarticular.muscles.MuscleSet`` where
``StaticOptimization`` reads it (``names``, the Hill parameters, ``arm.joint_names``,
``lengths_and_moment_arms(q)``), built from an ``OsimModel``:

* Hill parameters from the file, in file order, (n,) each: ``f_max`` N
  (max_isometric_force), ``optimal_fiber_length`` m, ``tendon_slack_length`` m,
  ``pennation_angle`` rad (pennation_angle_at_optimal) and
  ``max_contraction_velocity`` in m/s, the interface's unit: OpenSim's value is
  in optimal fibre lengths per second, so v_max = max_contraction_velocity (file)
  * l_opt (``max_contraction_velocity_norm`` keeps the file's value);
* ``curves``: the curve family per muscle, "thelen2003" (Thelen2003Muscle) or
  "degroote2016" (DeGrooteFregly2016Muscle), read by
  ``static_optimization.hill_terms``; ``thelen_parameters`` the
  ``ThelenCurveParameters`` of each Thelen muscle from its properties
  (``thelen.OPENSIM_PROPERTIES``; a property the file omits takes OpenSim 4.6's
  default), None for the others; ``passive_form`` "opensim" (the
  DeGrooteFregly2016Muscle passive curve as OpenSim writes it);
* ``min_control``, ``max_control`` (n,): the activation bounds OpenSim's
  StaticOptimization uses (the actuator's properties; defaults 0.01 for a
  Thelen2003Muscle, whose min_control may not be below its minimum_activation,
  0 for the others, and 1), which ``StaticOptimization`` applies;
* ``tendon_strain_at_f_max`` (n,): the tendon strain at which each muscle's
  tendon force reaches F_max, which the rigid tendon neglects
  (``tendon_strain``); ``check()`` reports it with the roles (``set_check``);
* ``roles`` / ``crosses`` (n, nq): each muscle's role on each coordinate (+1
  flexor, -1 extensor, 0 sign changes or not crossed) and whether it crosses
  it, from the moment arms over the joint range (``muscle_roles``, its default
  grid), computed on first use and kept (``range_roles``): every path at every
  posture of the grid (arm26: 0.08 s for the 64 postures), which the static
  optimization, the set's main use, never needs;
* the geometry: muscle i's path is an object with
  ``lengths_and_moment_arms(q) -> (L (...,) m, r (..., nq) m)`` (r = -dL/dq,
  OpenSim's sign); by default ``wrapped_path.muscle_path`` (a ``StraightPath``,
  or a ``WrappedPath`` for a muscle with wraps), and any other path object
  with that method can be passed in ``paths``.

The pennation model is the one ``biarticular.hill`` implements and OpenSim's
``MuscleFixedWidthPennationModel`` with an inextensible tendon uses
(``Thelen2003Muscle::calcInextensibleTendonActiveFiberForce``, the force
OpenSim's StaticOptimization scales): constant fibre height h = l_opt sin(alpha0),
l_M = sqrt((L - l_s)^2 + h^2), cos(alpha) = (L - l_s) / l_M, v_M = L' cos(alpha).

No ``kernel_tables``: the set has no compiled geometry, so ``StaticOptimization``
takes its checked path (``hill_terms`` through the curve modules) for it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import pinocchio as pin

from .. import thelen
from .._validation import as_array, as_number
from ..errors import ModelError
from .muscle_roles import CROSS_TOL, MuscleRoles, muscle_roles
from .pinocchio_model import osim_pinocchio_model
from .records import OsimModel, OsimMuscle
from .set_check import STRAIN_THRESHOLD, OsimMuscleCheck
from .tendon_strain import tendon_strain_at_f_max
from .wrapped_path import muscle_path

__all__ = ["CURVE_OF_TYPE", "OsimArm", "OsimMuscleSet"]

#: The curve family of each muscle type read (``static_optimization.hill_terms``).
CURVE_OF_TYPE = {"Thelen2003Muscle": "thelen2003", "DeGrooteFregly2016Muscle": "degroote2016"}

#: DeGrooteFregly2016Muscle curve properties ``biarticular.hill`` implements only
#: at OpenSim's default value (its published constants), with that default.
_DEGROOTE_DEFAULTS = {"active_force_width_scale": 1.0,
                      "passive_fiber_strain_at_one_norm_force": 0.6}


@dataclass(frozen=True)
class OsimArm:
    """The joints of an imported model, as ``StaticOptimization`` reads ``muscles.arm``:
    ``model`` the ``pinocchio.Model``, ``joint_names`` its coordinates in model order,
    ``osim`` the ``OsimModel`` it came from (None when not given); ``q_min``,
    ``q_max`` (nq,) rad the coordinate ranges (the model's position limits).

    Not the general ``biarticular.Arm`` (a planar two-link arm): an imported
    model as an ``Arm`` is a later step."""

    model: pin.Model
    joint_names: tuple[str, ...]
    osim: OsimModel | None = None

    @property
    def q_min(self) -> np.ndarray:
        """Lower coordinate limits (nq,) rad."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def q_max(self) -> np.ndarray:
        """Upper coordinate limits (nq,) rad."""
        return np.array(self.model.upperPositionLimit, dtype=float)


class OsimMuscleSet:
    """The muscles of ``osim`` with their Hill parameters, curve families and paths.

    Args:
        osim: an ``OsimModel`` (``read_osim``).
        model: its ``pinocchio.Model`` (``osim_pinocchio_model(osim)`` if None).
        paths: one path object per muscle, in file order, each with
            ``lengths_and_moment_arms(q)`` as ``StraightPath``'s; None for each
            muscle's own (``muscle_path``: straight, or with its PathWraps).

    Raises:
        ModelError: naming the file, muscle, field and value: a Hill parameter
            out of range (f_max < 0, l_opt <= 0, l_s < 0, v_max <= 0, alpha0
            outside [0, pi/2)), a Thelen curve property out of range, a
            DeGrooteFregly2016Muscle curve property other than its default, a
            muscle type without curves here, a wrapped muscle with no path given.
        ValueError: ``paths`` of the wrong length or without the method.
        TypeError: ``osim`` not an ``OsimModel``.
    """

    def __init__(self, osim: OsimModel, model: pin.Model | None = None,
                 paths: Sequence | None = None) -> None:
        if not isinstance(osim, OsimModel):
            raise TypeError(f"osim must be an OsimModel, got {type(osim).__name__}")
        if not osim.muscles:
            raise ModelError(f"{osim.path}: the model has no muscles")
        self.osim = osim
        self.model = osim_pinocchio_model(osim) if model is None else model
        self.arm = OsimArm(self.model, tuple(c.name for c in osim.coordinates), osim)
        muscles = osim.muscles
        self.names = tuple(m.name for m in muscles)
        self.types = tuple(m.type for m in muscles)
        for m in muscles:
            _check_hill(osim, m)
        self.f_max = _column(muscles, "max_isometric_force")
        self.optimal_fiber_length = _column(muscles, "optimal_fiber_length")
        self.tendon_slack_length = _column(muscles, "tendon_slack_length")
        self.pennation_angle = _column(muscles, "pennation_angle_at_optimal")
        self.max_contraction_velocity_norm = _column(muscles, "max_contraction_velocity")
        # the interface's m/s; OpenSim normalises by the same product l_opt v_max
        self.max_contraction_velocity = (self.optimal_fiber_length
                                         * self.max_contraction_velocity_norm)
        self.curves = tuple(_curve(osim, m) for m in muscles)
        self.thelen_parameters = tuple(
            _thelen_parameters(osim, m) if c == "thelen2003" else None
            for m, c in zip(muscles, self.curves, strict=True))  # fmt: skip
        self.passive_form = "opensim"
        self.tendon_strain_at_f_max = np.array(
            [tendon_strain_at_f_max(osim, m, p)
             for m, p in zip(muscles, self.thelen_parameters, strict=True)])
        self.tendon_strain_at_f_max.setflags(write=False)
        # OpenSim's StaticOptimization bounds each activation by the actuator's
        # min_control / max_control; a Thelen2003Muscle's min_control defaults to
        # its minimum_activation default, 0.01 (and may not be below minimum_activation)
        self.min_control = np.array([_control(osim, m, "min_control") for m in muscles])
        self.max_control = np.array([_control(osim, m, "max_control") for m in muscles])
        self.paths = tuple(self._checked_paths(paths))

    # ------------------------------------------------------------ paths

    def _checked_paths(self, paths):
        osim = self.osim
        if paths is None:  # each muscle's own path: straight, or with its wraps
            return [muscle_path(self.model, osim, m) for m in osim.muscles]
        paths = list(paths)
        if len(paths) != len(self.names):
            raise ValueError(f"paths must hold one path per muscle ({len(self.names)}: "
                             f"{', '.join(self.names)}), got {len(paths)}")
        for name, p in zip(self.names, paths, strict=True):
            if not callable(getattr(p, "lengths_and_moment_arms", None)):
                raise ValueError(f"path of muscle {name!r} has no lengths_and_moment_arms(q) "
                                 f"method, got {type(p).__name__}")
        return paths

    @property
    def n(self) -> int:
        """Number of muscles."""
        return len(self.names)

    def lengths_and_moment_arms(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(L (..., n) m, R (..., n, nq) m) at q (nq,) or (..., nq) rad; R = -dL/dq.

        Row i is muscle i (file order), column j coordinate j (``arm.joint_names``).
        """
        nq = self.model.nq
        q = as_array("q", q, (nq,))
        out = [p.lengths_and_moment_arms(q) for p in self.paths]
        L = np.stack([np.asarray(o[0], dtype=float) for o in out], axis=-1)
        R = np.stack([np.asarray(o[1], dtype=float) for o in out], axis=-2)
        return L, R

    # ------------------------------------------------------------ roles and check

    @functools.cached_property
    def range_roles(self) -> MuscleRoles:
        """The ``MuscleRoles`` of the set over the arm's joint range on the default grid
        (``muscle_roles.role_grid``: 64 postures), computed on first use and kept."""
        return muscle_roles(self)

    @property
    def roles(self) -> np.ndarray:
        """(n, nq) int: +1 flexor (r = -dL/dq > 0 over the whole range: a positive
        torque on the coordinate), -1 extensor (r < 0 throughout), 0 where the sign
        changes or the muscle does not cross the coordinate (``range_roles``)."""
        return self.range_roles.roles

    @property
    def crosses(self) -> np.ndarray:
        """(n, nq) bool: |r| > ``muscle_roles.CROSS_TOL`` m somewhere in the range."""
        return self.range_roles.crosses

    def check(self, points=None, *, threshold: float = STRAIN_THRESHOLD,
              cross_tol: float = CROSS_TOL, role_tol: float = 0.0) -> OsimMuscleCheck:
        """The set's check: roles over the joint range and the rigid tendon's neglected strain.

        Args:
            points: grid points per coordinate of the roles (``muscle_roles.role_grid``;
                None: the default grid, the cached ``range_roles``).
            threshold: the flag's bound on l_s e_max / l_opt (>= 0; default 0.1).
            cross_tol, role_tol: m, as ``muscle_roles.muscle_roles``.

        Returns:
            an ``OsimMuscleCheck`` (``print`` it for the table).

        Raises:
            ValueError: a bad ``points``, tolerance or threshold, naming it.
        """
        threshold = as_number("threshold", threshold, low=0.0, low_inclusive=True,
                              what="a fraction of l_opt")
        if points is None and cross_tol == CROSS_TOL and role_tol == 0.0:
            roles = self.range_roles
        else:
            roles = muscle_roles(self, points=points, cross_tol=cross_tol, role_tol=role_tol)
        e = self.tendon_strain_at_f_max
        error = self.tendon_slack_length * e
        return OsimMuscleCheck(
            names=self.names, curves=self.curves, roles=roles, tendon_strain=e,
            tendon_slack_length=self.tendon_slack_length,
            optimal_fiber_length=self.optimal_fiber_length, length_error=error,
            relative_error=error / self.optimal_fiber_length, threshold=threshold,
            source=str(self.osim.path))

    def lengths(self, q) -> np.ndarray:
        """L(q) (..., n) m at q (..., nq) rad."""
        return self.lengths_and_moment_arms(q)[0]

    def moment_arms(self, q) -> np.ndarray:
        """R(q) = -dL/dq (..., n, nq) m at q (..., nq) rad."""
        return self.lengths_and_moment_arms(q)[1]


# --------------------------------------------------------------------------- reading


def _column(muscles, field: str) -> np.ndarray:
    out = np.array([getattr(m, field) for m in muscles], dtype=float)
    out.setflags(write=False)
    return out


def _check_hill(osim: OsimModel, m: OsimMuscle) -> None:
    checks = (
        ("max_isometric_force", m.max_isometric_force >= 0, ">= 0 N"),
        ("optimal_fiber_length", m.optimal_fiber_length > 0, "> 0 m"),
        ("tendon_slack_length", m.tendon_slack_length >= 0, ">= 0 m"),
        ("pennation_angle_at_optimal", 0 <= m.pennation_angle_at_optimal < math.pi / 2,
         "in [0, pi/2) rad"),
        ("max_contraction_velocity", m.max_contraction_velocity > 0,
         "> 0 optimal fibre lengths per s"),
    )
    for field, ok, want in checks:
        if not ok:
            raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: <{field}> is "
                             f"{getattr(m, field)!r}; it must be {want}")


def _curve(osim: OsimModel, m: OsimMuscle) -> str:
    if m.type not in CURVE_OF_TYPE:
        raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: no curves for this "
                         f"muscle type (read: {', '.join(CURVE_OF_TYPE)})")
    if m.type == "DeGrooteFregly2016Muscle":
        for prop, default in _DEGROOTE_DEFAULTS.items():
            value = m.properties.get(prop, default)
            if value != default:
                raise ModelError(
                    f"{osim.path}: <{m.type} name={m.name!r}>: <{prop}> is {value!r}; "
                    f"biarticular.hill's curves are OpenSim's at its default {default!r}")
    return CURVE_OF_TYPE[m.type]


def _thelen_parameters(osim: OsimModel, m: OsimMuscle) -> thelen.ThelenCurveParameters:
    """The ``ThelenCurveParameters`` of a Thelen2003Muscle from its properties."""
    values = {}
    for f in fields(thelen.ThelenCurveParameters):
        prop = thelen.OPENSIM_PROPERTIES[f.name]
        if f.name == "max_contraction_velocity":
            values[f.name] = m.max_contraction_velocity
        elif prop in m.properties:
            values[f.name] = m.properties[prop]
    try:
        return thelen.ThelenCurveParameters(**values)
    except (TypeError, ValueError) as exc:
        # name the file's property: the first field refused on its own (else the pair
        # fv_linear_extrap_threshold / Flen, which is checked together)
        prop = "fv_linear_extrap_threshold"
        for name, value in values.items():
            try:
                thelen.ThelenCurveParameters(**{name: value})
            except (TypeError, ValueError):
                prop = thelen.OPENSIM_PROPERTIES[name]
                break
        raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: <{prop}>: {exc}") from None


def _control(osim: OsimModel, m: OsimMuscle, prop: str) -> float:
    """A muscle's min_control or max_control, OpenSim's default when the file omits it."""
    if prop == "max_control":
        default = 1.0
    else:
        default = 0.01 if m.type == "Thelen2003Muscle" else 0.0
    value = m.properties.get(prop, default)
    floor = m.properties.get("minimum_activation", 0.01) if m.type == "Thelen2003Muscle" else 0.0
    if not 0.0 <= value <= 1.0 or (prop == "min_control" and value < floor):
        raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: <{prop}> is {value!r}; "
                         f"an activation bound must be in [{floor!r}, 1]")
    return float(value)
