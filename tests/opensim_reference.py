"""OpenSim itself as the reference of the import tests: one model of a file, posed at q
(imported by tests as ``opensim_reference``; needs ``opensim``, so a test file imports it
after its ``pytest.importorskip("opensim")``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import opensim as osim


class OpenSimArm:
    """OpenSim's model of a file, muscles not applying force, posed by ``set``."""

    def __init__(self, path: Path):
        self.model = osim.Model(str(path))
        muscles = self.model.getMuscles()
        for i in range(muscles.getSize()):
            muscles.get(i).set_appliesForce(False)
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self.coords = [cs.get(i) for i in range(cs.getSize())]
        self.muscles = [muscles.get(i) for i in range(muscles.getSize())]

    def set(self, q) -> None:
        """Pose the model at q (n,) rad (positions realized)."""
        for c, v in zip(self.coords, q, strict=True):
            c.setValue(self.state, float(v), False)
        self.model.realizePosition(self.state)

    def mass_matrix(self) -> np.ndarray:
        """M (n, n) kg m^2 (``calcM``) at the pose."""
        m = osim.Matrix()
        self.model.getMatterSubsystem().calcM(self.state, m)
        n = len(self.coords)
        return np.array([[m.get(i, j) for j in range(n)] for i in range(n)])

    def gravity_torque(self) -> np.ndarray:
        """g (n,) N m at the pose: inverse dynamics at rest, muscles off."""
        # speeds are zero (never set), accelerations zero: tau = g(q)
        self.model.realizeDynamics(self.state)
        tau = osim.InverseDynamicsSolver(self.model).solve(
            self.state, osim.Vector(len(self.coords), 0.0))
        return np.array([tau.get(i) for i in range(len(self.coords))])

    def lengths(self) -> np.ndarray:
        """Every muscle's ``getLength`` (muscles,) m at the pose."""
        return np.array([mu.getLength(self.state) for mu in self.muscles])

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) m, rotation (3, 3)) of body ``name`` in ground at the pose."""
        x = self.model.getBodySet().get(name).getTransformInGround(self.state)
        p, r = x.p(), x.R()
        return (np.array([p.get(i) for i in range(3)]),
                np.array([[r.get(i, j) for j in range(3)] for i in range(3)]))

    def muscle(self, name: str) -> tuple[float, np.ndarray]:
        """(length m, ``computeMomentArm`` per coordinate (n,) m) of muscle ``name``."""
        m = self.model.getMuscles().get(name)
        return m.getLength(self.state), np.array(
            [m.computeMomentArm(self.state, c) for c in self.coords])
