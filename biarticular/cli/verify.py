"""``biarticular verify``: the closed-form dynamics against Pinocchio, as a table or JSON."""

from __future__ import annotations

from ..model import load_arm
from ..verification import verify


def cli_verify(args) -> int:
    """``biarticular verify [--urdf PATH] [--n N] [--seed S] [--no-gravity] [--json]``.

    Prints the ``verify`` report; returns 0 if every row that must hold
    passes, else 1.
    """
    arm = load_arm(args.urdf, gravity=not args.no_gravity)
    report = verify(arm, n=args.n, seed=args.seed)
    print(report.to_json() if args.json else report.table())
    return 0 if report.ok else 1
