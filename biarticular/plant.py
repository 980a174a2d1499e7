"""The simulated arm: Pinocchio's forward dynamics, a payload at the hand, RK4.

The plant is always Pinocchio (``pinocchio.aba``), never the closed forms it
verifies. Between two control instants the joint torque is held constant (a
zero-order hold, see docs/control.md "The loop") and the state is
integrated with the classical fourth-order Runge-Kutta method:

    k1 = f(x),  k2 = f(x + h/2 k1),  k3 = f(x + h/2 k2),  k4 = f(x + h k3),
    x+ = x + h/6 (k1 + 2 k2 + 2 k3 + k4),   x = (q, q'), f = (q', ABA(q, q', tau)).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from ._jit import kernel
from ._validation import as_array, as_number
from .errors import ModelError
from .model import ArmParams


def _payload_mass(mass) -> float:
    """A payload mass (kg) as a float: a finite number >= 0 (TypeError / ValueError naming it)."""
    return as_number("mass", mass, low=0.0, low_inclusive=True, what="a number of kg")


def point_mass_inertia(mass: float, position) -> pin.Inertia:
    """Pinocchio inertia of a point mass (kg) at ``position`` (3,) in a joint frame (m).

    Raises:
        TypeError / ValueError: ``mass`` not a finite number >= 0, ``position``
            not a finite (3,) vector (naming them).
    """
    position = as_array("position", position, (3,))
    if position.shape != (3,):
        raise ValueError(f"position must have shape (3,), got shape {position.shape}")
    return pin.Inertia(_payload_mass(mass), position, np.zeros((3, 3)))


def plant_with_payload(arm, mass: float) -> pin.Model:
    """A copy of ``arm.model`` with a point mass ``mass`` (kg) at the hand.

    The mass is added to the forearm's inertia (joint 2) at the hand frame's
    placement; the original model is untouched.

    Raises:
        TypeError / ValueError: ``mass`` not a finite number >= 0.
        ModelError: a payload on an arm without a hand frame on the forearm.
    """
    mass = _payload_mass(mass)
    model = pin.Model(arm.model)
    if mass <= 0.0:
        return model
    if arm.hand_frame is None:
        raise ModelError(f"{arm.urdf_path}: a payload needs a hand frame on the forearm")
    frame = model.frames[model.getFrameId(arm.hand_frame)]
    if frame.parentJoint != 2:
        raise ModelError(f"{arm.urdf_path}: frame {arm.hand_frame!r} is not on the forearm")
    model.inertias[2] = model.inertias[2] + point_mass_inertia(mass, frame.placement.translation)
    return model


def params_with_payload(p: ArmParams, mass: float, d2: float) -> ArmParams:
    """The ``ArmParams`` of the arm carrying a point mass at the hand (closed form).

    m2' = m2 + m, c2' = (m2 c2 + m d2) / m2', I2' = I2 + m2 (c2' - c2)^2
    + m (d2 - c2')^2 (parallel-axis theorem about the new centre of mass).

    Raises:
        TypeError / ValueError: ``mass`` not a finite number >= 0.
    """
    mass = _payload_mass(mass)
    if mass <= 0.0:
        return p
    m2 = p.m2 + mass
    c2 = (p.m2 * p.c2 + mass * d2) / m2
    I2 = p.I2 + p.m2 * (c2 - p.c2) ** 2 + mass * (d2 - c2) ** 2
    return replace(p, m2=m2, c2=c2, I2=I2)


@kernel
def rk4_stage_state(b, k: float, rate):
    """b + k rate (n,): a stage's activations from the step's start b and the last
    stage's rates (compiled: three of these and one ``rk4_combined`` a step cost
    less than the numpy expressions' eight calls)."""
    out = np.empty(b.shape[0])
    for i in range(b.shape[0]):
        out[i] = b[i] + k * rate[i]
    return out


@kernel
def rk4_combined(b, h6: float, r0, r1, r2, r3):
    """b + h6 (r0 + 2 r1 + 2 r2 + r3) (n,): the RK4 step of the activations."""
    out = np.empty(b.shape[0])
    for i in range(b.shape[0]):
        out[i] = b[i] + h6 * (r0[i] + 2.0 * r1[i] + 2.0 * r2[i] + r3[i])
    return out


def rk4_step(
    model: pin.Model, data: pin.Data, q, v, h: float, torque, steps: int = 1, *,
    activations=None,
) -> tuple[np.ndarray, ...]:
    """``steps`` classical RK4 steps of q'' = ABA(q, q', tau) over h (s) each.

    With ``activations`` the state is x = (q, q', a): the muscles' activations
    a (n,) are integrated in the same stages, f = (q', ABA(q, q', tau), a')
    with (tau, a') = torque(q, q', a) (muscle mode, ``biarticular.muscle_plant``).

    Args:
        model, data: the plant (Pinocchio).
        q, v: (2,) state (rad, rad/s).
        h: step (s).
        torque: the joint torque (N m): a (2,) array held constant over the
            steps (the control loop's zero-order hold), or a callable
            q (2,) -> (2,) evaluated at each stage; with ``activations``, a
            callable (q (2,), q' (2,), a (n,)) -> (tau (2,) N m, da/dt (n,) 1/s),
            returning fresh arrays.
        steps: number of steps (>= 1).
        activations: (n,) activations at the start, or None (no muscle states).

    Returns:
        (q, v) after the steps, new (2,) arrays; (q, v, a) with ``activations``.
    """
    # The state lives in plain floats between the ABA calls: numpy's per-call
    # cost on (2,) arrays would be most of a step's time (this runs 4 x substeps
    # times per control period).
    aba = pin.aba
    held = not callable(torque)
    tau = np.asarray(torque, dtype=float) if held else None
    q1, q2 = np.asarray(q, dtype=float).tolist()
    v1, v2 = np.asarray(v, dtype=float).tolist()
    hh, h6 = 0.5 * h, h / 6.0

    carried = activations is not None
    b = np.array(activations, dtype=float) if carried else None
    rate = [None] * 4  # the activations' rates at the four stages (muscle mode)

    def accel(x1: float, x2: float, w1: float, w2: float, stage: int, c=None) -> list[float]:
        x = np.array((x1, x2))
        if carried:
            w = np.array((w1, w2))
            t, rate[stage] = torque(x, w, c)
            return aba(model, data, x, w, t).tolist()
        return aba(model, data, x, np.array((w1, w2)), tau if held else torque(x)).tolist()

    for _ in range(steps):
        a11, a12 = accel(q1, q2, v1, v2, 0, b)
        x1, x2, w1, w2 = q1 + hh * v1, q2 + hh * v2, v1 + hh * a11, v2 + hh * a12
        a21, a22 = accel(x1, x2, w1, w2, 1, rk4_stage_state(b, hh, rate[0]) if carried else None)
        y1, y2, u1, u2 = q1 + hh * w1, q2 + hh * w2, v1 + hh * a21, v2 + hh * a22
        a31, a32 = accel(y1, y2, u1, u2, 2, rk4_stage_state(b, hh, rate[1]) if carried else None)
        z1, z2, r1, r2 = q1 + h * u1, q2 + h * u2, v1 + h * a31, v2 + h * a32
        a41, a42 = accel(z1, z2, r1, r2, 3, rk4_stage_state(b, h, rate[2]) if carried else None)
        q1, q2, v1, v2 = (
            q1 + h6 * (v1 + 2.0 * w1 + 2.0 * u1 + r1),
            q2 + h6 * (v2 + 2.0 * w2 + 2.0 * u2 + r2),
            v1 + h6 * (a11 + 2.0 * a21 + 2.0 * a31 + a41),
            v2 + h6 * (a12 + 2.0 * a22 + 2.0 * a32 + a42),
        )
        if carried:
            b = rk4_combined(b, h6, rate[0], rate[1], rate[2], rate[3])
    if carried:
        return np.array((q1, q2)), np.array((v1, v2)), b
    return np.array((q1, q2)), np.array((v1, v2))


class Plant:
    """The simulated arm: a Pinocchio model (with its payload) and its state integrator.

    Attributes:
        arm: the ``Arm`` it was built from (its model is never modified).
        model, data: the current Pinocchio model (payload included) and its data.
        mass: the payload at the hand (kg).
        params: the closed-form ``ArmParams`` of the loaded arm (what the
            adaptation laws' estimates should converge to).
    """

    def __init__(self, arm, mass: float = 0.0) -> None:
        self.arm = arm
        self.set_payload(mass)

    def set_payload(self, mass: float) -> None:
        """Carry a point mass ``mass`` (kg) at the hand from now on (0: none).

        Raises:
            TypeError / ValueError: ``mass`` not a finite number >= 0.
        """
        self.mass = _payload_mass(mass)
        self.model = plant_with_payload(self.arm, self.mass)
        self.data = self.model.createData()
        self.params = params_with_payload(self.arm.params, self.mass, self.arm.params.d2)

    def acceleration(self, q, v, tau) -> np.ndarray:
        """q'' = ABA(q, q', tau) (rad/s^2), (2,), for (2,) q (rad), q' (rad/s), tau (N m)."""
        return pin.aba(self.model, self.data, q, v, tau)

    def step(self, q, v, tau, h: float, steps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """``steps`` RK4 steps of h (s) with the joint torque ``tau`` (2,) held (N m)."""
        return rk4_step(self.model, self.data, q, v, h, tau, steps)


__all__ = ["Plant", "params_with_payload", "plant_with_payload", "point_mass_inertia", "rk4_step"]
