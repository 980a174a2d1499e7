"""Exceptions raised by biarticular.

Every error names what is wrong (which file, which joint, which muscle, which
value) so that a user never has to read a traceback from inside numpy or
Pinocchio.
"""

from __future__ import annotations

import numpy as np


class ModelError(ValueError):
    """A robot or muscle description that biarticular cannot use.

    The message names the file and the problem (missing file, XML error, a joint
    that is not revolute, non-parallel axes, a centre of mass off the link
    line, ...).
    """


class InfeasibleTorque(ValueError):
    """A joint torque that the muscles cannot produce with 0 <= F <= F_max.

    Attributes:
        forces: (6,) least-violation muscle forces in N (within the bounds).
        shortfall: (2,) tau - R^T forces in N m, per joint (minus the reserve
            torques, for a static optimization with reserves).
        tau: (2,) the requested torque in N m.
        activations: (6,) the activations of those forces, within [0, 1], from
            a static optimization (``biarticular.StaticOptimization``); None
            from a force distribution.
        reserve_torques: (k,) N m, the torques of the reserve actuators in the
            least-violation solution of a static optimization with reserves;
            None otherwise.
    """

    def __init__(self, message: str, *, forces, shortfall, tau, activations=None,
                 reserve_torques=None) -> None:
        super().__init__(message)
        self.forces = np.asarray(forces, dtype=float)
        self.shortfall = np.asarray(shortfall, dtype=float)
        self.tau = np.asarray(tau, dtype=float)
        self.activations = None if activations is None else np.asarray(activations, dtype=float)
        self.reserve_torques = (None if reserve_torques is None
                                else np.asarray(reserve_torques, dtype=float))


class ConstraintViolation(ValueError):
    """A result that fails its own constraints, e.g. ``Distribution.check()``.

    The message names the joint or muscle and the size of the violation.
    """


class SimulationDiverged(RuntimeError):
    """A simulation whose state left the finite numbers or a sane range.

    Attributes:
        time: simulated time in s at which the divergence was detected.
        state: dict of the offending quantities at that time.
        result: the ``Result`` of the samples up to and including that time
            (``status == "diverged"``), set by ``simulate``; None when raised
            elsewhere (``simulation.check_divergence`` alone).
    """

    def __init__(
        self, message: str, *, time: float, state: dict | None = None, result=None
    ) -> None:
        super().__init__(message)
        self.time = float(time)
        self.state = dict(state or {})
        self.result = result


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) during ``simulate``, with what had been computed.

    A ``KeyboardInterrupt``, so that code which stops on Ctrl-C still stops.

    Attributes:
        result: the ``Result`` of the samples completed before the interrupt
            (``status == "interrupted"``), or None when it came before the
            first sample.
    """

    def __init__(self, message: str, *, result=None) -> None:
        super().__init__(message)
        self.result = result
