"""Problem generators shared by several test files (imported as ``helpers``:
pytest puts tests/ on sys.path)."""

from __future__ import annotations

import re

import numpy as np


def moment_arms(rng) -> np.ndarray:
    """A random (6, 2) R with the sign pattern of the paper's muscles (m):
    one-joint flexor/extensor pairs at the shoulder and the elbow, then a
    biarticular flexor (both positive) and extensor (both negative)."""
    R = np.zeros((6, 2))
    R[0, 0], R[1, 0] = rng.uniform(0.02, 0.05), -rng.uniform(0.02, 0.05)
    R[2, 1], R[3, 1] = rng.uniform(0.02, 0.05), -rng.uniform(0.02, 0.05)
    R[4] = rng.uniform(0.01, 0.05, 2)
    R[5] = -rng.uniform(0.01, 0.05, 2)
    return R


#: Postures per joint of the export round-trip grids (30 x 30 over the joint range).
EXPORT_GRID = 30
#: A wrap closer than this to lifting off (|arc| in rad) is a tangency switch.
SWITCH_ARC = 1e-6


def export_grid(arm) -> np.ndarray:
    """(EXPORT_GRID**2, 2) postures: linspace(q_min, q_max, EXPORT_GRID) per joint, rad."""
    axes = [np.linspace(arm.q_min[j], arm.q_max[j], EXPORT_GRID) for j in range(2)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)


def wrap_switches(arm, muscles, q) -> dict[tuple[int, str], str]:
    """{(posture index, muscle): why} where a wrap of the muscle is within SWITCH_ARC of
    lifting off at posture q[k] (its moment arm is continuous there but an engine may
    round the other way). The wrap's arc comes from ``biarticular.wrapping``."""
    from biarticular.export.geometry import describe
    from biarticular.export.wrap_side import joint_sweep
    from biarticular.wrapping import wrap_geometry

    model = describe(arm, muscles)
    out = {}
    for k, m in enumerate(model.muscles):
        for c in m.cylinders:
            theta, p, qq = joint_sweep(model, k, c, n=EXPORT_GRID)
            arc = wrap_geometry(p, qq, np.zeros_like(p), c.radius, c.sense)["arc"]
            for i in np.flatnonzero(np.abs(arc) < SWITCH_ARC):
                for idx in np.flatnonzero(np.isclose(q[:, c.joint], theta[i], rtol=0, atol=1e-15)):
                    out[(int(idx), m.name)] = (
                        f"{m.name}: wrap about joint {c.joint} lifts off at "
                        f"{np.degrees(theta[i]):.6g} deg (arc {arc[i]:.2e} rad)"
                    )
    return out


def without_wraps(text: str) -> str:
    """An .osim model's XML with every <PathWrap> element deleted (straight paths)."""
    out = re.sub(r"<PathWrap name=.*?</PathWrap>", "", text, flags=re.S)
    assert "<PathWrap " not in out
    return out


def arm26_with_constants(text: str, off_axis_mass_centre: bool = False) -> str:
    """arm26's .osim text with constants on the unused axes of both CustomJoints, the
    elbow's child offset frame rotated and displaced, products of inertia on one body
    and, if asked, an off-axis mass centre (arm26's are all zero): what the URDF's
    fixed child joints, rpy origins and inertia convention must carry."""
    for joint, values in (("r_shoulder", ("0.3", "-0.2", "0.01", "-0.02", "0.03")),
                          ("r_elbow", ("-0.4", "0.25", "0.02", "0.01", "-0.015"))):
        start = text.index(f'<CustomJoint name="{joint}">')
        end = text.index("</CustomJoint>", start)
        block = text[start:end]
        for axis, value in zip(("rotation2", "rotation3", "translation1", "translation2",
                                "translation3"), values, strict=True):
            at = block.index(f'<TransformAxis name="{axis}">')
            v = block.index("<value>0</value>", at)
            block = block[:v] + f"<value>{value}</value>" + block[v + len("<value>0</value>"):]
        text = text[:start] + block + text[end:]
    anchor = text.index('<PhysicalOffsetFrame name="r_ulna_radius_hand_offset">')
    for old, new in (("<translation>0 0 0</translation>",
                      "<translation>0.01 0.02 -0.03</translation>"),
                     ("<orientation>0 0 0</orientation>",
                      "<orientation>0.2 -0.3 0.5</orientation>")):
        at = text.index(old, anchor)
        text = text[:at] + new + text[at + len(old):]
    edits = [("<inertia>0.01481 0.0045510000000000004 0.013193 0 0 0</inertia>",
              "<inertia>0.01481 0.004551 0.013193 0.001 -0.0008 0.0005</inertia>")]
    if off_axis_mass_centre:
        edits.append(("<mass_center>0 -0.18049599999999999 0</mass_center>",
                      "<mass_center>0.01 -0.18 0.02</mass_center>"))
    for old, new in edits:
        assert text.count(old) == 1
        text = text.replace(old, new)
    return text
