"""Check the closed-form dynamics against Pinocchio on random states.

``verify(arm)`` evaluates every closed form of ``biarticular.dynamics`` and the
matching Pinocchio algorithm on ``n`` random states within the joint limits and
reports the largest absolute difference, plus the structural identities the
controller relies on (H symmetric positive definite, H' - 2C skew-symmetric).
The paper's C is reported too: its H' - 2C is *not* skew-symmetric, and the
report says by how much (a row that is expected to fail).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import pinocchio as pin

from . import dynamics as dyn
from .model import Arm, ArmParams

#: Absolute tolerance of the "closed form equals Pinocchio" rows (N m, kg m^2).
TOLERANCE = 1e-10
#: Peak memory per random state of one chunk (bytes, measured: about 800).
BYTES_PER_STATE = 1024
#: States drawn and checked at a time: ``verify`` streams its states in chunks of
#: this many, so that its memory (about BYTES_PER_STATE * CHUNK_STATES, 67 MB)
#: does not grow with ``n``.
CHUNK_STATES = 65_536
#: Random joint velocities and accelerations are drawn from +-V_MAX, +-A_MAX.
V_MAX = 10.0
A_MAX = 50.0


@dataclass(frozen=True)
class Check:
    """One row of the report.

    Attributes:
        name: what is compared.
        error: the measured number (max abs difference, or the identity's defect).
        tolerance: the bound it must stay below.
        must_hold: False for rows that document an expected failure (the
            paper's C is not skew-symmetric); those never fail the report.
        reference: the independent source (a Pinocchio algorithm, an identity).
    """

    name: str
    error: float
    tolerance: float
    must_hold: bool = True
    reference: str = ""

    @property
    def holds(self) -> bool:
        return bool(self.error <= self.tolerance)

    @property
    def status(self) -> str:
        if self.must_hold:
            return "PASS" if self.holds else "FAIL"
        return "holds (unexpected)" if self.holds else "fails (expected)"


@dataclass
class VerificationReport:
    """Result of ``verify``: one ``Check`` per quantity and identity."""

    urdf: str
    n: int
    seed: int
    gravity: float
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every row that must hold holds."""
        return all(c.holds for c in self.checks if c.must_hold)

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check named {name!r}; have {[c.name for c in self.checks]}")

    def failures(self) -> list[Check]:
        return [c for c in self.checks if c.must_hold and not c.holds]

    def table(self) -> str:
        """The report as a fixed-width text table with PASS/FAIL per row."""
        w = max(len(c.name) for c in self.checks)
        r = max(len(c.reference) for c in self.checks)
        lines = [
            f"biarticular verify: {self.urdf}",
            f"{self.n} random states within the joint limits (seed {self.seed}), "
            f"g = {self.gravity:g} m/s^2",
            "",
            f"{'quantity':<{w}}  {'reference':<{r}}  {'max abs error':>13}  "
            f"{'tolerance':>9}  status",
            f"{'-' * w}  {'-' * r}  {'-' * 13}  {'-' * 9}  ------",
        ]
        for c in self.checks:
            lines.append(
                f"{c.name:<{w}}  {c.reference:<{r}}  {c.error:13.3e}  "
                f"{c.tolerance:9.1e}  {c.status}"
            )
        lines.append("")
        lines.append("result: " + ("PASS" if self.ok else f"FAIL ({len(self.failures())} rows)"))
        return "\n".join(lines)

    def as_dict(self) -> dict:
        d = asdict(self)
        for row, c in zip(d["checks"], self.checks, strict=True):
            row["status"] = c.status
            row["holds"] = c.holds
        d["ok"] = self.ok
        return d

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), indent=2)


def sample_states(arm: Arm, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Random states: q uniform within the joint limits, v, a, v_r, a_r uniform.

    Returns a dict of (n, 2) arrays ``q, v, a, v_r, a_r`` (rad, rad/s, rad/s^2).
    """
    return _draw_states(arm, n, np.random.default_rng(seed))


def _draw_states(arm: Arm, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """``sample_states`` of ``n`` states from the generator ``rng``."""
    q = rng.uniform(arm.q_min, arm.q_max, size=(n, 2))
    return {
        "q": q,
        "v": rng.uniform(-V_MAX, V_MAX, size=(n, 2)),
        "a": rng.uniform(-A_MAX, A_MAX, size=(n, 2)),
        "v_r": rng.uniform(-V_MAX, V_MAX, size=(n, 2)),
        "a_r": rng.uniform(-A_MAX, A_MAX, size=(n, 2)),
    }


def pinocchio_mass_matrix(arm: Arm, q: np.ndarray) -> np.ndarray:
    """H from Pinocchio's CRBA, symmetrised (CRBA fills the upper triangle)."""
    return crba_matrix(arm.model, arm.data, q)


def crba_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """H (nv, nv) kg m^2 of any Pinocchio model at q (nq,) rad: its CRBA, whose upper
    triangle is filled, mirrored."""
    M = np.array(pin.crba(model, data, q))
    return np.triu(M) + np.triu(M, 1).T


def theta_from_dynamic_parameters(arm: Arm, pi: np.ndarray) -> np.ndarray:
    """Map Pinocchio's standard parameters (20,) onto the base parameters theta (5,).

    ``pi`` stacks, per moving body, ``Inertia.toDynamicParameters()``:
    [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz] in the joint
    frame, inertia about the frame origin. The map is linear in ``pi``:

        J_i = a_i^T I_o,i a_i        (axial inertia about the joint)
        m_i c_i = (m c)_i . e1_i     (first moment along the link line)
        theta = [J1 + J2 + m2 d1^2, d1 m2 c2, J2, g (m1 c1 + m2 d1), g m2 c2]
    """
    p = arm.params
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    J, mc, m = [], [], []
    for k, jid in enumerate((1, 2)):
        x = pi[10 * k : 10 * k + 10]
        Io = np.array([[x[4], x[5], x[7]], [x[5], x[6], x[8]], [x[7], x[8], x[9]]])
        R = data.oMi[jid].rotation
        axis = R.T @ (arm.normal * (1.0 if jid == 1 else p.elbow_sign))
        e1 = R.T @ arm.e1
        J.append(float(axis @ Io @ axis))
        mc.append(float(x[1:4] @ e1))
        m.append(float(x[0]))
    return np.array(
        [
            J[0] + J[1] + m[1] * p.d1**2,
            p.d1 * mc[1],
            J[1],
            p.g * (mc[0] + m[1] * p.d1),
            p.g * mc[1],
        ]
    )


def verify(arm: Arm, n: int = 1000, seed: int = 0) -> VerificationReport:
    """Compare every closed form with Pinocchio on ``n`` random states.

    Args:
        arm: a loaded ``Arm``.
        n: number of random states (q within the joint limits).
        seed: random seed.

    Returns:
        a ``VerificationReport``; ``report.ok`` is False if a row that must
        hold fails.

    The states are drawn and checked ``CHUNK_STATES`` at a time, each row's
    error the largest over all chunks, so memory stays near 70 MB whatever
    ``n`` (time grows with it: Pinocchio runs once per state). The first chunk
    is ``sample_states(arm, min(n, CHUNK_STATES), seed)``; chunk k > 0 is drawn
    from the k-th child of ``numpy.random.SeedSequence(seed)``.

    Raises:
        TypeError: ``arm`` is not an ``Arm``.
        ValueError: ``n`` not a whole number >= 1; ``seed`` not a whole
            number >= 0 (or None: a fresh random seed).
    """
    if not isinstance(arm, Arm):
        raise TypeError(f"verify needs an Arm (biarticular.load_arm()), got {type(arm).__name__}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive whole number of states, got {n!r}")
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
    ):
        raise ValueError(f"seed must be a whole number >= 0 (or None), got {seed!r}")
    p = arm.params
    seeds = np.random.SeedSequence(seed)
    checks: list[Check] = []
    for start in range(0, n, CHUNK_STATES):
        rng = np.random.default_rng(seeds if start == 0 else seeds.spawn(1)[0])
        rows = _chunk_rows(arm, _draw_states(arm, min(CHUNK_STATES, n - start), rng))
        # every row's error is a maximum over states: the chunks' maximum is the run's
        checks = rows if not checks else [
            replace(c, error=max(c.error, r.error)) for c, r in zip(checks, rows, strict=True)
        ]
    return VerificationReport(urdf=str(arm.urdf_path), n=n, seed=seed, gravity=p.g, checks=checks)


def _chunk_rows(arm: Arm, s: dict[str, np.ndarray]) -> list[Check]:
    """The report's rows on one chunk of states (``sample_states`` layout)."""
    p = arm.params
    ref = _pinocchio_reference(arm, s)
    q, v = s["q"], s["v"]
    H = dyn.mass_matrix(p, q)
    C_ch = dyn.coriolis_matrix(p, q, v, form="christoffel")
    C_pa = dyn.coriolis_matrix(p, q, v, form="paper")
    return (
        _matrix_rows(p, s, ref, H, C_ch, C_pa)
        + _regressor_rows(arm, s, ref)
        + _identity_rows(p, s, ref, H, C_ch, C_pa)
    )


#: einsum of a batch of matrices (..., i, j) with a batch of vectors (..., j).
_MATVEC = "...ij,...j->...i"


@dataclass(frozen=True)
class _PinocchioReference:
    """Pinocchio's values on the sampled states, the independent side of the report.

    Attributes:
        M: (n, 2, 2) H from CRBA, symmetrised (kg m^2).
        C: (n, 2, 2) Coriolis matrix from ``computeCoriolisMatrix`` (N m s).
        G: (n, 2) gravity torque from ``computeGeneralizedGravity`` (N m).
        nle: (n, 2) ``nonLinearEffects``, C(q, v) v + G(q) (N m).
        tau: (n, 2) ``rnea(q, v, a)`` (N m).
        tau_r: (n, 2) M a_r + C v_r + G, the Slotine-Li reference torque (N m).
        pi: (20,) standard dynamic parameters of bodies 1 and 2
            (``Inertia.toDynamicParameters``).
        Y_pi: (n, 2) ``computeJointTorqueRegressor(q, v, a) @ pi`` (N m).
        M_dot: (n, 2, 2) dH/dt along v by central differences of CRBA,
            step 1e-6 s (kg m^2/s).
    """

    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    nle: np.ndarray
    tau: np.ndarray
    tau_r: np.ndarray
    pi: np.ndarray
    Y_pi: np.ndarray
    M_dot: np.ndarray


def _pinocchio_reference(arm: Arm, states: dict[str, np.ndarray]) -> _PinocchioReference:
    """Run Pinocchio's algorithms on each sampled state (``sample_states`` layout).

    Uses ``arm.data`` as the workspace, one state at a time. Pinocchio has no
    batched call, so the loop over states holds the Pinocchio calls and nothing
    else (each result copied into a preallocated (n, ...) array); the
    arithmetic on the results (symmetrising CRBA's upper triangle, M a_r +
    C v_r + G, the regressor times pi, the central differences) is done once per
    chunk on the whole arrays, with the formulas of ``pinocchio_mass_matrix`` and
    of the former per-state code (the report's numbers are unchanged).
    """
    model, data = arm.model, arm.data
    q, v, a, vr, ar = (states[k] for k in ("q", "v", "a", "v_r", "a_r"))
    n = len(q)
    eps = 1e-6
    # the states of the central difference of CRBA along v, formed before the loop
    q_plus, q_minus = q + eps * v, q - eps * v
    M_raw = np.empty((n, 2, 2))
    M_plus = np.empty((n, 2, 2))
    M_minus = np.empty((n, 2, 2))
    C_pin = np.empty((n, 2, 2))
    G_pin = np.empty((n, 2))
    nle_pin = np.empty((n, 2))
    tau_pin = np.empty((n, 2))
    Y_pin = np.empty((n, 2, 20))
    crba, coriolis = pin.crba, pin.computeCoriolisMatrix
    gravity, nle, rnea = pin.computeGeneralizedGravity, pin.nonLinearEffects, pin.rnea
    regressor = pin.computeJointTorqueRegressor
    for i, (qi, vi, ai, qp, qm) in enumerate(zip(q, v, a, q_plus, q_minus, strict=True)):
        M_raw[i] = crba(model, data, qi)
        M_plus[i] = crba(model, data, qp)
        M_minus[i] = crba(model, data, qm)
        C_pin[i] = coriolis(model, data, qi, vi)
        G_pin[i] = gravity(model, data, qi)
        nle_pin[i] = nle(model, data, qi, vi)
        tau_pin[i] = rnea(model, data, qi, vi, ai)
        Y_pin[i] = regressor(model, data, qi, vi, ai)
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in (1, 2)])
    M_pin = _symmetrised(M_raw)
    tau_r = np.einsum(_MATVEC, M_pin, ar) + np.einsum(_MATVEC, C_pin, vr) + G_pin
    M_dot = (_symmetrised(M_plus) - _symmetrised(M_minus)) / (2 * eps)
    return _PinocchioReference(
        M=M_pin,
        C=C_pin,
        G=G_pin,
        nle=nle_pin,
        tau=tau_pin,
        tau_r=tau_r,
        pi=pi,
        Y_pi=Y_pin @ pi,
        M_dot=M_dot,
    )


def _symmetrised(M: np.ndarray) -> np.ndarray:
    """CRBA's upper triangle mirrored in place, M (n, 2, 2): ``pinocchio_mass_matrix`` per row."""
    M[:, 1, 0] = M[:, 0, 1]
    return M


def _max_abs_error(x, y) -> float:
    """max |x - y| over all entries of two arrays of the same shape."""
    return float(np.max(np.abs(np.asarray(x) - np.asarray(y))))


def _matrix_rows(
    p: ArmParams,
    states: dict[str, np.ndarray],
    ref: _PinocchioReference,
    H: np.ndarray,
    C_ch: np.ndarray,
    C_pa: np.ndarray,
) -> list[Check]:
    """Rows H, C, C q', G and inverse dynamics: closed forms of eq. 2 vs Pinocchio.

    ``H``, ``C_ch``, ``C_pa`` are the closed-form (n, 2, 2) H and the Christoffel
    and paper C on the sampled states; the paper C is compared through C q' only.
    """
    q, v, a = states["q"], states["v"], states["a"]
    err, tol = _max_abs_error, TOLERANCE
    return [
        Check("H (eq. 2)", err(H, ref.M), tol, reference="pinocchio.crba"),
        Check("C christoffel", err(C_ch, ref.C), tol, reference="computeCoriolisMatrix"),
        Check(
            "C q' paper form",
            err(np.einsum(_MATVEC, C_pa, v), ref.nle - ref.G),
            tol,
            reference="nonLinearEffects - G",
        ),
        Check(
            "G (eq. 2)",
            err(dyn.gravity_torque(p, q), ref.G),
            tol,
            reference="computeGeneralizedGravity",
        ),
        Check(
            "inverse dynamics",
            err(dyn.inverse_dynamics(p, q, v, a), ref.tau),
            tol,
            reference="pinocchio.rnea",
        ),
    ]


def _regressor_rows(
    arm: Arm, states: dict[str, np.ndarray], ref: _PinocchioReference
) -> list[Check]:
    """Rows of the linear-in-parameters forms (eq. 10, 13, base and Slotine-Li regressors).

    Each regressor times its parameters is compared with Pinocchio's torque, and
    the base parameters theta (5,) with those mapped from Pinocchio's standard
    parameters by ``theta_from_dynamic_parameters``.
    """
    p = arm.params
    q, v, a, vr, ar = (states[k] for k in ("q", "v", "a", "v_r", "a_r"))
    err, tol, mv = _max_abs_error, TOLERANCE, _MATVEC
    theta = dyn.base_parameters(p)
    theta_pin = theta_from_dynamic_parameters(arm, ref.pi)
    P = dyn.matrix_entries(p, q, v, form="paper")
    S = dyn.paper_regressor(v, a)
    Y = dyn.base_regressor(p, q, v, a)
    Yr = dyn.slotine_li_regressor(p, q, v, vr, ar)
    return [
        Check(
            "S P (eq. 13, 10)", err(np.einsum(mv, S, P), ref.tau), tol, reference="pinocchio.rnea"
        ),
        Check(
            "Y theta (base)", err(np.einsum(mv, Y, theta), ref.tau), tol, reference="pinocchio.rnea"
        ),
        Check(
            "Slotine-Li Y_r theta",
            err(np.einsum(mv, Yr, theta), ref.tau_r),
            tol,
            reference="crba a_r + Coriolis v_r + G",
        ),
        Check(
            "theta from standard params",
            err(theta_pin, theta),
            tol,
            reference="Inertia.toDynamicParameters",
        ),
        Check(
            "Y theta(pi) vs Y_pin pi",
            err(np.einsum(mv, Y, theta_pin), ref.Y_pi),
            tol,
            reference="computeJointTorqueRegressor",
        ),
    ]


def _identity_rows(
    p: ArmParams,
    states: dict[str, np.ndarray],
    ref: _PinocchioReference,
    H: np.ndarray,
    C_ch: np.ndarray,
    C_pa: np.ndarray,
) -> list[Check]:
    """Rows of the structural identities of H (n, 2, 2) and C (n, 2, 2).

    H symmetric and positive definite (the row's error is -min eigenvalue,
    kg m^2), the closed-form H' against central differences of CRBA
    (tolerance 1e-7 kg m^2/s), and max |N + N^T| for N = H' - 2C (N m s), which
    is 0 for the Christoffel C and not for the paper's C (a row that may fail).
    """
    Hdot = dyn.mass_matrix_derivative(p, states["q"], states["v"])
    eig_min = float(np.min(np.linalg.eigvalsh(H)))
    N_ch = Hdot - 2.0 * C_ch
    N_pa = Hdot - 2.0 * C_pa
    skew_ch = float(np.max(np.abs(N_ch + np.swapaxes(N_ch, -1, -2))))
    skew_pa = float(np.max(np.abs(N_pa + np.swapaxes(N_pa, -1, -2))))
    err, tol = _max_abs_error, TOLERANCE
    return [
        Check("H symmetric", err(H, np.swapaxes(H, -1, -2)), 0.0, reference="identity"),
        Check("H positive definite (-min eig)", -eig_min, 0.0, reference="identity"),
        Check("H' (closed form)", err(Hdot, ref.M_dot), 1e-7, reference="central diff. of crba"),
        Check("H' - 2C skew (christoffel)", skew_ch, tol, reference="identity"),
        Check("H' - 2C skew (paper C)", skew_pa, tol, must_hold=False, reference="identity"),
    ]
