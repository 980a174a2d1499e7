"""Shared fixtures: the real arm loaded through the real Pinocchio."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from hypothesis import settings

import biarticular

# CI runs the same hypothesis examples every time (reproducible failures);
# locally hypothesis explores new ones.
settings.register_profile("ci", derandomize=True, deadline=None)
if os.environ.get("CI", "").lower() == "true":
    settings.load_profile("ci")

# A shell without job control starts background commands (``pytest ... &``) with
# SIGINT ignored, and Python then installs no KeyboardInterrupt handler: the
# tests that press Ctrl-C with a real signal would see nothing happen. They test
# our handling of Ctrl-C, not the launcher's, so the default is restored here
# (and inherited by the subprocesses those tests start).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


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
