"""Problem generators shared by several test files (imported as ``helpers``:
pytest puts tests/ on sys.path)."""

from __future__ import annotations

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
