"""Small OpenSim models built with OpenSim's own Python API, written as .osim files
(imported by tests as ``osim_builders``: pytest puts tests/ on sys.path).

* ``three_muscle_arm(path)``: 2 coordinates (shoulder, elbow: PinJoints about z),
  3 muscles: a one-joint shoulder muscle (Thelen2003Muscle), a one-joint elbow
  muscle (DeGrooteFregly2016Muscle) and a biarticular muscle (Thelen2003Muscle).
* ``nine_muscle_arm(path)``: 3 coordinates (shoulder elevation about z, shoulder
  rotation about a tilted axis through an intermediate body, elbow about z),
  9 muscles of both types, one of them over a WrapCylinder at the elbow, one
  with a long compliant tendon (FmaxTendonStrain 0.1) that the rigid-tendon
  check must flag.

Each muscle's tendon slack length is set from its own path: 0.6 of its shortest
length over a 7^nq grid of the coordinate ranges (0.8 for the compliant one),
and its optimal fibre length to its mean length there minus the tendon, so every
fibre is longer than 0 over the whole range.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import opensim as osim


def _vec(x) -> osim.Vec3:
    return osim.Vec3(float(x[0]), float(x[1]), float(x[2]))


def _body(model, name, mass, com, inertia) -> osim.Body:
    body = osim.Body(name, mass, _vec(com), osim.Inertia(*inertia))
    model.addBody(body)
    return body


def _pin(model, name, coordinate, parent, at_parent, child, at_child, q_range,
         orientation=(0.0, 0.0, 0.0)) -> None:
    joint = osim.PinJoint(name, parent, _vec(at_parent), _vec(orientation), child,
                          _vec(at_child), _vec(orientation))
    c = joint.updCoordinate()
    c.setName(coordinate)
    c.setRangeMin(float(q_range[0]))
    c.setRangeMax(float(q_range[1]))
    c.setDefaultValue(float(np.clip(0.0, *q_range)))
    model.addJoint(joint)


def _muscle(model, spec, bodies) -> osim.Muscle:
    name, kind, f_max, points = spec["name"], spec["type"], spec["f_max"], spec["points"]
    if kind == "Thelen2003Muscle":
        m = osim.Thelen2003Muscle(name, f_max, 0.1, 0.1, spec.get("pennation", 0.0))
        if "FmaxTendonStrain" in spec:
            m.set_FmaxTendonStrain(spec["FmaxTendonStrain"])
    else:
        m = osim.DeGrooteFregly2016Muscle()
        m.setName(name)
        m.set_max_isometric_force(f_max)
        m.set_optimal_fiber_length(0.1)
        m.set_tendon_slack_length(0.1)
        m.set_pennation_angle_at_optimal(spec.get("pennation", 0.0))
        if "tendon_strain_at_one_norm_force" in spec:
            m.set_tendon_strain_at_one_norm_force(spec["tendon_strain_at_one_norm_force"])
    for k, (body, x) in enumerate(points):
        frame = model.getGround() if body == "ground" else bodies[body]
        m.addNewPathPoint(f"{name}-P{k + 1}", frame, _vec(x))
    model.addForce(m)
    return m


def _wrap_cylinder(body, name, translation, radius, length, quadrant) -> osim.WrapCylinder:
    w = osim.WrapCylinder()
    w.setName(name)
    w.set_translation(_vec(translation))
    w.set_radius(radius)
    w.set_length(length)
    w.set_quadrant(quadrant)
    body.addWrapObject(w)
    return w


def _fit_tendons(model, specs, path: Path) -> Path:
    """Set each muscle's l_s and l_opt from its lengths over a 7^nq grid of the ranges
    (module docstring), then write the file."""
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    axes = [np.linspace(c.getRangeMin(), c.getRangeMax(), 7) for c in coords]
    lengths = []
    for q in itertools.product(*axes):
        for c, v in zip(coords, q, strict=True):
            c.setValue(state, float(v), False)
        model.realizePosition(state)
        lengths.append([model.getMuscles().get(s["name"]).getLength(state) for s in specs])
    lengths = np.array(lengths)
    for k, s in enumerate(specs):
        m = model.getMuscles().get(s["name"])
        slack = s.get("slack_fraction", 0.6) * lengths[:, k].min()
        m.setTendonSlackLength(float(slack))
        m.setOptimalFiberLength(float(lengths[:, k].mean() - slack))
    model.finalizeConnections()
    model.printToXML(str(path))
    return path


def _arm(name, specs, three_dof: bool, path: Path, wraps=()) -> Path:
    model = osim.Model()
    model.setName(name)
    model.set_credits("built by tests/osim_builders.py with the OpenSim API (biarticular tests)")
    bodies = {}
    if three_dof:
        bodies["shoulder_link"] = _body(model, "shoulder_link", 0.2, (0, 0, 0),
                                        (2e-4, 2e-4, 2e-4, 0, 0, 0))
        bodies["humerus"] = _body(model, "humerus", 2.0, (0.0, -0.15, 0.0),
                                  (0.015, 0.002, 0.015, 1e-4, 0, 0))
        _pin(model, "shoulder_elev", "shoulder_elev", model.getGround(), (0, 0, 0),
             bodies["shoulder_link"], (0, 0, 0), (-0.5, 1.8))
        # rotation about a tilted axis, mostly along the humerus: the frames' z is
        # Rx(-1.27) z = (0, 0.955, 0.296)
        _pin(model, "shoulder_rot", "shoulder_rot", bodies["shoulder_link"], (0, 0, 0),
             bodies["humerus"], (0, 0, 0), (-0.8, 0.8), orientation=(-1.27, 0.0, 0.0))
    else:
        bodies["humerus"] = _body(model, "humerus", 2.0, (0.0, -0.15, 0.0),
                                  (0.015, 0.002, 0.015, 0, 0, 0))
        _pin(model, "shoulder", "shoulder_elev", model.getGround(), (0, 0, 0),
             bodies["humerus"], (0, 0, 0), (-0.5, 1.3))
    bodies["forearm"] = _body(model, "forearm", 1.5, (0.0, -0.12, 0.0),
                              (0.008, 0.001, 0.008, 0, 0, 0))
    _pin(model, "elbow", "elbow_flex", bodies["humerus"], (0, -0.3, 0), bodies["forearm"],
         (0, 0, 0), (0.0, 2.3))
    cylinders = {w["name"]: _wrap_cylinder(bodies[w["body"]], w["name"], w["translation"],
                                           w["radius"], w["length"], w["quadrant"])
                 for w in wraps}
    for s in specs:
        m = _muscle(model, s, bodies)
        for w in s.get("wraps", ()):
            m.updGeometryPath().addPathWrap(cylinders[w])
    return _fit_tendons(model, specs, path)


THREE_MUSCLES = [
    dict(name="delt_ant", type="Thelen2003Muscle", f_max=600.0,
         points=[("ground", (0.06, 0.0, 0.0)), ("humerus", (0.015, -0.12, 0.0))]),
    dict(name="tri_short", type="DeGrooteFregly2016Muscle", f_max=700.0,
         tendon_strain_at_one_norm_force=0.06,
         points=[("humerus", (-0.02, -0.1, 0.0)), ("forearm", (-0.025, 0.02, 0.0))]),
    dict(name="biceps", type="Thelen2003Muscle", f_max=500.0, pennation=0.1,
         points=[("ground", (0.03, 0.02, 0.0)), ("humerus", (0.025, -0.2, 0.0)),
                 ("forearm", (0.02, -0.05, 0.0))]),
]

NINE_MUSCLES = [
    dict(name="delt_ant", type="Thelen2003Muscle", f_max=600.0,
         points=[("ground", (0.06, 0.0, 0.02)), ("humerus", (0.015, -0.12, 0.01))]),
    dict(name="delt_post", type="Thelen2003Muscle", f_max=600.0,
         points=[("ground", (-0.06, 0.0, 0.02)), ("humerus", (-0.015, -0.12, 0.01))]),
    dict(name="infra", type="DeGrooteFregly2016Muscle", f_max=400.0,
         points=[("ground", (-0.03, -0.02, -0.06)), ("humerus", (0.0, -0.03, 0.02))]),
    dict(name="subscap", type="Thelen2003Muscle", f_max=400.0,
         points=[("ground", (0.03, -0.02, -0.06)), ("humerus", (0.02, -0.03, -0.01))]),
    dict(name="bic_long", type="Thelen2003Muscle", f_max=500.0, pennation=0.1,
         points=[("ground", (0.03, 0.02, 0.0)), ("humerus", (0.025, -0.2, 0.0)),
                 ("forearm", (0.02, -0.05, 0.0))]),
    dict(name="tri_long", type="DeGrooteFregly2016Muscle", f_max=700.0,
         points=[("ground", (-0.03, -0.02, 0.0)), ("humerus", (-0.025, -0.2, 0.0)),
                 ("forearm", (-0.025, 0.02, 0.0))]),
    dict(name="brachialis", type="Thelen2003Muscle", f_max=800.0,
         points=[("humerus", (0.02, -0.15, 0.0)), ("forearm", (0.015, -0.04, 0.0))]),
    dict(name="tri_lat", type="DeGrooteFregly2016Muscle", f_max=600.0,
         tendon_strain_at_one_norm_force=0.04, wraps=["elbow_cyl"],
         points=[("humerus", (-0.02, -0.1, 0.0)), ("forearm", (-0.025, 0.02, 0.0))]),
    dict(name="brachiorad", type="Thelen2003Muscle", f_max=300.0, FmaxTendonStrain=0.1,
         slack_fraction=0.8,
         points=[("humerus", (0.01, -0.22, 0.0)), ("forearm", (0.015, -0.22, 0.0))]),
]

ELBOW_CYLINDER = [dict(name="elbow_cyl", body="humerus", translation=(0.0, -0.3, 0.0),
                       radius=0.018, length=0.1, quadrant="-x")]


def three_muscle_arm(path) -> Path:
    """Write the 3-muscle, 2-coordinate arm (module docstring) to ``path``; returns it."""
    return _arm("three_muscle_arm", THREE_MUSCLES, False, Path(path))


def nine_muscle_arm(path) -> Path:
    """Write the 9-muscle, 3-coordinate arm (module docstring) to ``path``; returns it."""
    return _arm("nine_muscle_arm", NINE_MUSCLES, True, Path(path), wraps=ELBOW_CYLINDER)
