"""An imported OpenSim model (any joints, 3-D paths) as a MuJoCo model file (MJCF .xml).

``export/mjcf.py`` writes the planar arm; this writes what ``biarticular.osim``
imports, from its Pinocchio model (the dynamics) and its ``OsimModel`` (the
muscles), so that the model opens in MuJoCo:

* bodies: one MuJoCo ``body`` per Pinocchio joint, nested as Pinocchio's
  tree, placed by the joint's placement in its parent (``pos``, ``quat``),
  with a ``hinge`` about the joint's axis limited to the coordinate's range
  and the ``inertial`` of the joint's body (Pinocchio's mass, centre of mass
  and ``fullinertia`` about it). MuJoCo needs mass on every moving body: a
  joint that carries none (the massless link between two rotations of one
  OpenSim CustomJoint) is refused, naming it.
* gravity: ``option gravity``, the model's.
* muscles: one ``spatial`` tendon per muscle through a ``site`` at each path
  point, in the frame of the Pinocchio joint that moves the point's body; one
  ``muscle`` actuator each, ``force`` = F_max cos(alpha0) (MuJoCo's muscle
  pulls along its tendon and has no pennation: this is the force along the
  tendon at the optimal fibre length), ``lengthrange`` and ``range`` so that
  MuJoCo's L0 is l_opt and its tendon length l_s (as ``export/mjcf.py``, from
  the lengths over a grid of the coordinate ranges), ``vmax`` the file's
  max_contraction_velocity (optimal lengths per second, MuJoCo's unit).
* wraps (``wraps``): "all" exports each PathWrap on a WrapCylinder as a
  cylinder ``geom`` (no contacts) between the two points of the segment it
  wraps, with a ``sidesite`` 2 radii out along the quadrant's axis when the
  quadrant is one-sided; MuJoCo wraps tendons over spheres and cylinders only,
  so an ellipsoid is refused, naming the muscle and the wrap; "cylinders"
  drops the ellipsoids (their muscles keep their other wraps); "none" exports
  straight paths. MuJoCo's cylinder wrapping is its own algorithm (a geodesic
  on the infinite cylinder, the side from the side site), not OpenSim's
  ``WrapCylinder::wrapLine``: the wrapped lengths differ (docs/osim.md gives
  the numbers). A PathWrap over a range of several segments puts its geom
  in each of them (OpenSim wraps the one segment that needs it most, MuJoCo
  each segment that passes through the cylinder); two wraps on one segment
  are refused (a MuJoCo spatial tendon holds one geom between two sites).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._xml_text import num as _num
from .._xml_text import vec as _vec
from ..errors import ModelError
from ..osim.records import OsimModel, OsimMuscle
from ..wrap_pose import WrapPose, parse_quadrant
from .atomic import package_version, write_atomically, xml_comment
from .mjcf import SIDE_SITE_RADII, quaternion_wxyz

#: The choices of ``wraps``.
WRAP_CHOICES = ("all", "cylinders", "none")
#: Grid points per coordinate for the tendon length range (11^nq postures).
LENGTH_RANGE_POINTS = 11


def _axis(model: pin.Model, j: int) -> np.ndarray:
    """The unit rotation axis (3,) of joint j in its own frame: the angular part of its
    motion subspace (its column of the joint Jacobian in the LOCAL frame), which any
    revolute joint (aligned or not) has and a joint that also translates does not."""
    if model.joints[j].nv != 1:
        raise ModelError(f"joint {model.names[j]!r} has {model.joints[j].nv} degrees of "
                         "freedom; a MuJoCo hinge has one")
    data = model.createData()
    J = pin.computeJointJacobian(model, data, pin.neutral(model), j)
    column = J[:, model.joints[j].idx_v]
    if np.abs(column[:3]).max() > 1e-12 or not abs(np.linalg.norm(column[3:]) - 1.0) < 1e-12:
        raise ModelError(f"joint {model.names[j]!r} is not a revolute joint (its motion "
                         f"subspace is {column.tolist()}); a MuJoCo hinge is")
    return column[3:]


def _segment_wraps(osim: OsimModel, m: OsimMuscle, wraps: str) -> dict[int, object]:
    """{segment index k (points k -> k + 1): its WrapCylinder} of muscle m."""
    objects = {w.name: w for w in osim.wrap_objects}
    out: dict[int, object] = {}
    if wraps == "none":
        return out
    n = len(m.path_points)
    for pw in m.path_wraps:
        obj = objects[pw.wrap_object]
        where = f"{osim.path}: muscle {m.name!r}: PathWrap {pw.name!r} on {obj.type} {obj.name!r}"
        if not obj.active:
            continue
        if obj.type != "WrapCylinder":
            if wraps == "cylinders":
                continue
            raise ModelError(f"{where}: MuJoCo wraps tendons over spheres and cylinders only "
                             "(wraps='cylinders', or --wraps cylinders, drops it; 'none' "
                             "exports straight paths)")
        first, last = pw.range
        first, last = (1, n) if (first, last) == (-1, -1) else (first, last)
        # OpenSim tries each segment of the range and wraps the one that needs it most;
        # MuJoCo wraps each segment that holds the geom and passes through the cylinder
        for k in range(first - 1, last - 1):
            if k in out:
                raise ModelError(f"{where}: segment {k + 1}-{k + 2} already wraps "
                                 f"{out[k].name!r}; MuJoCo allows one geom between two sites")
            out[k] = obj
    return out


def _length_ranges(muscles, model: pin.Model) -> np.ndarray:
    """(n, 2) min and max path length over a grid of the coordinate ranges (m)."""
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    axes = [np.linspace(a, b, LENGTH_RANGE_POINTS) for a, b in zip(lo, hi, strict=True)]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, model.nq)
    lengths = muscles.lengths(q)
    return np.stack([lengths.min(axis=0), lengths.max(axis=0)], axis=-1)


def imported_mjcf_text(model: pin.Model, osim: OsimModel, muscles, wraps: str = "all") -> str:
    """The MJCF document of an imported model (module docstring) as a string.

    Args:
        model: the ``pinocchio.Model`` of the import (``import_osim(...)[0].model``).
        osim: its ``OsimModel``.
        muscles: its ``OsimMuscleSet`` (the lengths for the muscles' ranges).
        wraps: "all", "cylinders" or "none" (module docstring).

    Raises:
        ModelError: naming the file, joint, muscle or wrap: a joint that is not
            revolute, a moving body without mass, an ellipsoid wrap with
            ``wraps="all"``, a PathWrap MuJoCo cannot hold.
        ValueError: an unknown ``wraps``.
    """
    if wraps not in WRAP_CHOICES:
        raise ValueError(f"wraps must be one of {WRAP_CHOICES}, got {wraps!r}")
    segment_wraps = {m.name: _segment_wraps(osim, m, wraps) for m in osim.muscles}
    root = ET.Element("mujoco", model=osim.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", gravity=_vec(model.gravity.linear))
    parents = {0: ET.SubElement(root, "worldbody")}
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        name = model.names[j]
        if not inertia.mass > 0.0:
            raise ModelError(f"{osim.path}: joint {name!r} moves no mass (a link between two "
                             "rotations of one joint?); MuJoCo needs mass on every moving body")
        placement = model.jointPlacements[j]
        body = ET.SubElement(parents[model.parents[j]], "body", name=f"{name}_body",
                             pos=_vec(placement.translation),
                             quat=_vec(quaternion_wxyz(placement.rotation)))
        I = inertia.inertia
        ET.SubElement(body, "inertial", pos=_vec(inertia.lever), mass=_num(inertia.mass),
                      fullinertia=_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        iq = model.idx_qs[j]
        ET.SubElement(body, "joint", name=name, type="hinge", pos="0 0 0",
                      axis=_vec(_axis(model, j)), limited="true",
                      range=_vec([model.lowerPositionLimit[iq], model.upperPositionLimit[iq]]))
        parents[j] = body

    def body_frame(body: str) -> tuple[int, pin.SE3]:
        """(the joint moving ``body``, the body frame's placement in that joint's frame)."""
        frame = model.frames[model.getFrameId(body)]
        return frame.parentJoint, frame.placement

    tendons = ET.SubElement(root, "tendon")
    actuators = ET.SubElement(root, "actuator")
    ranges = _length_ranges(muscles, model)
    geoms: set[str] = set()
    for i, m in enumerate(osim.muscles):
        spatial = ET.SubElement(tendons, "spatial", name=m.name, width="0.003")
        for k, p in enumerate(m.path_points):
            joint, placement = body_frame(p.body)
            pos = placement.act(np.asarray(p.location, dtype=float))
            site = f"{m.name}-{p.name}-{k + 1}"
            ET.SubElement(parents[joint], "site", name=site, pos=_vec(pos), size="0.004")
            ET.SubElement(spatial, "site", site=site)
            obj = segment_wraps[m.name].get(k)
            if obj is None or k == len(m.path_points) - 1:
                continue
            joint, placement = body_frame(obj.body)
            centre = placement.act(np.asarray(obj.translation, dtype=float))
            rotation = placement.rotation @ WrapPose.from_opensim(
                obj.translation, obj.xyz_body_rotation).rotation
            if obj.name not in geoms:
                geoms.add(obj.name)
                ET.SubElement(parents[joint], "geom", name=obj.name, type="cylinder",
                              size=_vec([obj.radius, obj.length / 2.0]), pos=_vec(centre),
                              quat=_vec(quaternion_wxyz(rotation)), contype="0", conaffinity="0",
                              group="1", rgba="0.2 0.6 0.9 0.3")
            side = {}
            axis, sign = parse_quadrant(obj.quadrant)
            if sign != 0:  # a one-sided wrap: MuJoCo's side site on that side
                site_name = f"{m.name}-{obj.name}-side"
                ET.SubElement(parents[joint], "site", name=site_name, size="0.002",
                              pos=_vec(centre + SIDE_SITE_RADII * obj.radius * sign
                                       * rotation[:, axis]))
                side = {"sidesite": site_name}
            ET.SubElement(spatial, "geom", geom=obj.name, **side)
        alpha = m.pennation_angle_at_optimal
        l_opt, l_s = m.optimal_fiber_length, m.tendon_slack_length
        lo, hi = ranges[i]
        norm = ((lo - l_s) / l_opt, (hi - l_s) / l_opt)
        ET.SubElement(actuators, "muscle", name=m.name, tendon=m.name,
                      force=_num(m.max_isometric_force * np.cos(alpha)), range=_vec(norm),
                      lengthrange=_vec([l_s + norm[0] * l_opt, l_s + norm[1] * l_opt]),
                      vmax=_num(m.max_contraction_velocity))
    ET.indent(root, space="  ")
    header = [f"MuJoCo model exported by biarticular {package_version()} from {osim.path} "
              f"(wraps: {wraps}).",
              "Mapping and what does not carry over: docs/osim.md of the biarticular repository."]
    return xml_comment(header) + ET.tostring(root, encoding="unicode") + "\n"


def write_imported_mjcf(model: pin.Model, osim: OsimModel, muscles, path: str | Path,
                        wraps: str = "all") -> Path:
    """Build ``imported_mjcf_text`` (every refusal raised before), then write it atomically."""
    return write_atomically(path, imported_mjcf_text(model, osim, muscles, wraps))
