"""Shared fixtures: the real arm loaded through the real Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

import biarticular


@pytest.fixture(scope="session")
def arm():
    """The project's anthropometric arm, gravity in the plane of motion."""
    return biarticular.load_arm()


@pytest.fixture(scope="session")
def arm_horizontal():
    """The same arm in the horizontal-plane mode (g = 0)."""
    return biarticular.load_arm(gravity=False)


@pytest.fixture()
def rng():
    return np.random.default_rng(12345)
