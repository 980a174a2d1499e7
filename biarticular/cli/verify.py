"""``biarticular verify``: the dynamics against Pinocchio, as a table or JSON.

The planar two-link arm's closed forms (``verification.verify``), or, with
``--osim``, the numerical regressors of an imported model
(``model_verification.verify_model``).
"""

from __future__ import annotations

import pinocchio as pin

from ..model import load_arm
from ..model_verification import verify_model
from ..verification import verify


def cli_verify(args) -> int:
    """``biarticular verify [--urdf PATH | --osim PATH] [--n N] [--seed S] [--no-gravity]
    [--json]``.

    Prints the report; returns 0 if every row that must hold passes, else 1
    (2 for ``--urdf`` and ``--osim`` together).
    """
    if getattr(args, "osim", None) is not None:
        if args.urdf is not None:
            print("biarticular verify: give --urdf (a planar two-link arm) or --osim "
                  "(an imported model), not both")
            return 2
        from ..osim import import_osim

        arm, _ = import_osim(args.osim)
        model = arm.model.copy()
        if args.no_gravity:
            model.gravity = pin.Motion.Zero()
        report = verify_model(model, n=args.n, seed=args.seed, source=str(args.osim))
    else:
        arm = load_arm(args.urdf, gravity=not args.no_gravity)
        report = verify(arm, n=args.n, seed=args.seed)
    print(report.to_json() if args.json else report.table())
    return 0 if report.ok else 1
