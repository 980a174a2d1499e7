"""Check the numerical dynamics of any Pinocchio arm against Pinocchio on random states.

``verification.verify`` checks the closed forms of the planar two-link arm.
An arm without closed forms (an imported OpenSim model: axes in any
direction, any number of joints) runs the controller on the objects of
``numeric_regressor``; ``verify_model(model)`` checks those, and the
identities the controller relies on, on ``n`` random states within the
joint limits:

* the base regressor, Y_b(q, q', q'') theta_b = ``pinocchio.rnea(q, q', q'')``,
  with theta_b = P pi from the model's own inertias: the base-parameter
  reduction loses nothing;
* the Slotine-Li regressor, Y_r(q, q', q_r', q_r'') theta_b =
  H q_r'' + C q_r' + G with H = ``crba``, C = ``computeCoriolisMatrix``,
  G = ``computeGeneralizedGravity``;
* H symmetric positive definite (its smallest eigenvalue);
* H' = C + C^T, with H' by central differences of ``crba`` along q'
  (step ``FD_STEP`` s), the identity that makes H' - 2C skew-symmetric.

The report is a ``verification.VerificationReport`` (the same table, JSON
and ``ok`` as ``verify``); its ``urdf`` field names the model's source.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import numeric_regressor as nr
from .verification import A_MAX, V_MAX, Check, VerificationReport, crba_matrix

#: Absolute tolerance of the regressor rows (N m): round-off of torques of
#: O(10) N m through a (nv, b) regressor is about 1e-13.
REGRESSOR_TOLERANCE = 1e-9
#: Time step of the central differences of H along q' (s), and the tolerance of
#: the H' = C + C^T row (kg m^2/s): truncation O(h^2 |q'|^3 H''') and round-off
#: O(1e-16 H / h); arm26 with |q'| up to V_MAX measures 2.4e-9.
FD_STEP = 1e-5
FD_TOLERANCE = 1e-7


def _limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (nq,) of the random postures: the position limits, -pi..pi where none."""
    lo = np.array(model.lowerPositionLimit, dtype=float)
    hi = np.array(model.upperPositionLimit, dtype=float)
    unlimited = ~(np.isfinite(lo) & np.isfinite(hi)) | (hi <= lo)
    lo[unlimited], hi[unlimited] = -np.pi, np.pi
    return lo, hi


def verify_model(model: pin.Model, n: int = 1000, seed: int = 0, source: str = "",
                 base: nr.BaseParameters | None = None) -> VerificationReport:
    """Compare the numerical regressors of ``model`` with Pinocchio on ``n`` random states.

    Args:
        model: a ``pinocchio.Model`` (revolute joints, q = one angle each;
            gravity ``model.gravity``).
        n: number of random states: q uniform within the position limits
            (rad), q', q_r' within +-``V_MAX`` rad/s, q'', q_r'' within
            +-``A_MAX`` rad/s^2.
        seed: seed of numpy's generator.
        source: what the report names as the model (a file path).
        base: the model's ``BaseParameters`` (``numeric_base_parameters(model)``
            if None).

    Returns:
        a ``VerificationReport`` with the four rows of the module docstring;
        ``report.ok`` is False if one fails.

    Raises:
        TypeError: ``model`` is not a ``pinocchio.Model``.
        ValueError: ``n`` not a whole number >= 1, ``seed`` not one >= 0, a
            model whose velocity and configuration dimensions differ.
    """
    if not isinstance(model, pin.Model):
        raise TypeError(f"verify_model needs a pinocchio.Model, got {type(model).__name__}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive whole number of states, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
    if model.nq != model.nv:
        raise ValueError(f"{source or 'the model'}: nq = {model.nq} but nv = {model.nv}; "
                         "verify_model checks arms of revolute joints (one angle each)")
    base = nr.numeric_base_parameters(model) if base is None else base
    theta = nr.base_parameters_of(model, base)
    data = model.createData()
    rng = np.random.default_rng(seed)
    lo, hi = _limits(model)
    nv = model.nv
    errors = np.zeros(4)
    for _ in range(n):
        q = lo + (hi - lo) * rng.random(nv)
        v, v_r = rng.uniform(-V_MAX, V_MAX, (2, nv))
        a, a_r = rng.uniform(-A_MAX, A_MAX, (2, nv))
        tau = pin.rnea(model, data, q, v, a).copy()
        errors[0] = max(errors[0], np.abs(nr.base_regressor_numeric(model, base, q, v, a) @ theta
                                          - tau).max())
        H = crba_matrix(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        Y_r = nr.reference_regressor(model, base, q, v, v_r, a_r)
        errors[1] = max(errors[1], np.abs(Y_r @ theta - (H @ a_r + C @ v_r + G)).max())
        errors[2] = max(errors[2], -np.linalg.eigvalsh(H)[0])
        H_dot = (crba_matrix(model, data, pin.integrate(model, q, v * FD_STEP))
                 - crba_matrix(model, data, pin.integrate(model, q, -v * FD_STEP))) / (2 * FD_STEP)
        errors[3] = max(errors[3], np.abs(H_dot - C - C.T).max())
    checks = [
        Check("base regressor Y_b(q, q', q'') theta_b", float(errors[0]), REGRESSOR_TOLERANCE,
              reference="pinocchio.rnea"),
        Check("Slotine-Li regressor Y_r(q, q', q_r', q_r'') theta_b", float(errors[1]),
              REGRESSOR_TOLERANCE, reference="crba q_r'' + computeCoriolisMatrix q_r' + G"),
        Check("H positive definite (minus its smallest eigenvalue)", float(errors[2]), 0.0,
              reference="identity (crba)"),
        Check("H' = C + C^T (H' - 2C skew-symmetric)", float(errors[3]), FD_TOLERANCE,
              reference="central differences of crba"),
    ]
    gravity = float(np.linalg.norm(model.gravity.linear))
    return VerificationReport(urdf=source or model.name, n=n, seed=seed, gravity=gravity,
                              checks=checks)
