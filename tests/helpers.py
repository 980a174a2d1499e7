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
