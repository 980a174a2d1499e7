"""``biarticular.verify`` against bounds stated here, not against its own thresholds.

A report can only say PASS relative to the tolerance it carries, so a loosened
tolerance would pass everything. The bounds below are the ones docs/dynamics.md
("verify") promises, written as literals: 1e-10 absolute for every
"closed form equals Pinocchio" row (N m, kg m^2, N m s), 1e-7 for the
closed-form H' against a central difference of CRBA (the difference quotient's
own error), exact symmetry of H, a positive definite H, and a Christoffel
H' - 2C that is skew-symmetric to 1e-10 while the paper's C misses by far
more (1.6 N m s on the paper's arm).
"""

from __future__ import annotations

import pytest

import biarticular
from biarticular import verification

PINOCCHIO_ROWS = (
    "H (eq. 2)",
    "C christoffel",
    "C q' paper form",
    "G (eq. 2)",
    "inverse dynamics",
    "S P (eq. 13, 10)",
    "Y theta (base)",
    "Slotine-Li Y_r theta",
    "theta from standard params",
    "Y theta(pi) vs Y_pin pi",
)


def test_the_library_tolerance_is_no_looser_than_documented():
    assert verification.TOLERANCE <= 1e-10


@pytest.fixture(scope="module", params=["paper_arm", "pendulum"])
def report(request):
    if request.param == "paper_arm":
        arm = biarticular.load_arm()
    else:
        arm = biarticular.load_arm(biarticular.example_robot_urdf(
            "double_pendulum_description/urdf/double_pendulum_simple.urdf"))  # fmt: skip
    return biarticular.verify(arm, n=400, seed=3)


def test_every_pinocchio_row_is_within_1e_minus_10(report):
    for name in PINOCCHIO_ROWS:
        row = report[name]
        assert row.must_hold, name
        assert row.error <= 1e-10, f"{name}: {row.error:.3e}"
        assert row.tolerance <= 1e-10, f"{name} carries a loosened tolerance {row.tolerance}"


def test_identity_rows_are_within_their_stated_bounds(report):
    assert report["H symmetric"].error == 0.0
    assert report["H symmetric"].tolerance == 0.0
    assert report["H positive definite (-min eig)"].error < 0.0  # min eigenvalue > 0
    assert report["H positive definite (-min eig)"].tolerance == 0.0
    assert report["H' (closed form)"].error <= 1e-7
    assert report["H' (closed form)"].tolerance <= 1e-7
    skew = report["H' - 2C skew (christoffel)"]
    assert skew.must_hold and skew.error <= 1e-10 and skew.tolerance <= 1e-10
    paper = report["H' - 2C skew (paper C)"]
    # N m s: 1.6 for the paper's arm (docs/dynamics.md), 0.12 for the lighter pendulum
    assert not paper.must_hold and paper.error > 0.05


def test_every_row_that_must_hold_is_one_of_the_bounded_rows(report):
    """A new row must get a stated bound here too."""
    bounded = set(PINOCCHIO_ROWS) | {
        "H symmetric",
        "H positive definite (-min eig)",
        "H' (closed form)",
        "H' - 2C skew (christoffel)",
    }
    assert {c.name for c in report.checks if c.must_hold} == bounded
    assert report.ok
