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
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

from . import dynamics as dyn
from .model import Arm

#: Absolute tolerance of the "closed form equals Pinocchio" rows (N m, kg m^2).
TOLERANCE = 1e-10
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
    rng = np.random.default_rng(seed)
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
    M = np.array(pin.crba(arm.model, arm.data, q))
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
    """
    if not isinstance(arm, Arm):
        raise TypeError(f"verify needs an Arm (biarticular.load_arm()), got {type(arm).__name__}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive whole number of states, got {n!r}")
    p, model, data = arm.params, arm.model, arm.data
    s = sample_states(arm, n, seed)
    q, v, a, vr, ar = s["q"], s["v"], s["a"], s["v_r"], s["a_r"]

    M_pin = np.empty((n, 2, 2))
    C_pin = np.empty((n, 2, 2))
    G_pin = np.empty((n, 2))
    nle_pin = np.empty((n, 2))
    tau_pin = np.empty((n, 2))
    tau_r_pin = np.empty((n, 2))
    Ypin_pi = np.empty((n, 2))
    Mdot_fd = np.empty((n, 2, 2))
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in (1, 2)])
    eps = 1e-6
    for i in range(n):
        M_pin[i] = pinocchio_mass_matrix(arm, q[i])
        C_pin[i] = pin.computeCoriolisMatrix(model, data, q[i], v[i])
        G_pin[i] = pin.computeGeneralizedGravity(model, data, q[i])
        nle_pin[i] = pin.nonLinearEffects(model, data, q[i], v[i])
        tau_pin[i] = pin.rnea(model, data, q[i], v[i], a[i])
        tau_r_pin[i] = M_pin[i] @ ar[i] + C_pin[i] @ vr[i] + G_pin[i]
        Ypin_pi[i] = pin.computeJointTorqueRegressor(model, data, q[i], v[i], a[i]) @ pi
        Mdot_fd[i] = (
            pinocchio_mass_matrix(arm, q[i] + eps * v[i])
            - pinocchio_mass_matrix(arm, q[i] - eps * v[i])
        ) / (2 * eps)

    def err(x, y) -> float:
        return float(np.max(np.abs(np.asarray(x) - np.asarray(y))))

    H = dyn.mass_matrix(p, q)
    C_ch = dyn.coriolis_matrix(p, q, v, form="christoffel")
    C_pa = dyn.coriolis_matrix(p, q, v, form="paper")
    G = dyn.gravity_torque(p, q)
    theta = dyn.base_parameters(p)
    theta_pin = theta_from_dynamic_parameters(arm, pi)
    P = dyn.matrix_entries(p, q, v, form="paper")
    S = dyn.paper_regressor(v, a)
    Y = dyn.base_regressor(p, q, v, a)
    Yr = dyn.slotine_li_regressor(p, q, v, vr, ar)
    Hdot = dyn.mass_matrix_derivative(p, q, v)
    mv = "...ij,...j->...i"

    eig_min = float(np.min(np.linalg.eigvalsh(H)))
    N_ch = Hdot - 2.0 * C_ch
    N_pa = Hdot - 2.0 * C_pa
    skew_ch = float(np.max(np.abs(N_ch + np.swapaxes(N_ch, -1, -2))))
    skew_pa = float(np.max(np.abs(N_pa + np.swapaxes(N_pa, -1, -2))))
    tol = TOLERANCE
    checks = [
        Check("H (eq. 2)", err(H, M_pin), tol, reference="pinocchio.crba"),
        Check("C christoffel", err(C_ch, C_pin), tol, reference="computeCoriolisMatrix"),
        Check(
            "C q' paper form",
            err(np.einsum(mv, C_pa, v), nle_pin - G_pin),
            tol,
            reference="nonLinearEffects - G",
        ),
        Check("G (eq. 2)", err(G, G_pin), tol, reference="computeGeneralizedGravity"),
        Check(
            "inverse dynamics",
            err(dyn.inverse_dynamics(p, q, v, a), tau_pin),
            tol,
            reference="pinocchio.rnea",
        ),
        Check(
            "S P (eq. 13, 10)", err(np.einsum(mv, S, P), tau_pin), tol, reference="pinocchio.rnea"
        ),
        Check(
            "Y theta (base)", err(np.einsum(mv, Y, theta), tau_pin), tol, reference="pinocchio.rnea"
        ),
        Check(
            "Slotine-Li Y_r theta",
            err(np.einsum(mv, Yr, theta), tau_r_pin),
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
            err(np.einsum(mv, Y, theta_pin), Ypin_pi),
            tol,
            reference="computeJointTorqueRegressor",
        ),
        Check("H symmetric", err(H, np.swapaxes(H, -1, -2)), 0.0, reference="identity"),
        Check("H positive definite (-min eig)", -eig_min, 0.0, reference="identity"),
        Check("H' (closed form)", err(Hdot, Mdot_fd), 1e-7, reference="central diff. of crba"),
        Check("H' - 2C skew (christoffel)", skew_ch, tol, reference="identity"),
        Check("H' - 2C skew (paper C)", skew_pa, tol, must_hold=False, reference="identity"),
    ]
    return VerificationReport(urdf=str(arm.urdf_path), n=n, seed=seed, gravity=p.g, checks=checks)
