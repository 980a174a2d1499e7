"""``OsimMuscleCheck``: the report of ``OsimMuscleSet.check``, one row per muscle.

Per muscle: its name and curve family; its crossings and roles on every
coordinate from the moment arms over the joint range (``muscle_roles``); the
tendon strain e_max at which its tendon force reaches F_max
(``tendon_strain``), which the rigid tendon neglects; the resulting fibre
length error l_s e_max (m) and that error as a fraction of l_opt,
``l_s e_max / l_opt``, flagged above ``threshold`` (default
``STRAIN_THRESHOLD`` = 0.1: the rigid tendon then misplaces the fibre on its
force-length curve by more than a tenth of its optimal length at full force,
and a compliant tendon would be the better model for that muscle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .muscle_roles import MuscleRoles

__all__ = ["STRAIN_THRESHOLD", "OsimMuscleCheck"]

#: l_s e_max / l_opt above which a muscle is flagged (dimensionless).
STRAIN_THRESHOLD = 0.1


@dataclass(frozen=True)
class OsimMuscleCheck:
    """The check of an imported muscle set (module docstring); n muscles, nq coordinates.

    Attributes:
        names: (n,) muscle names. curves: (n,) "thelen2003" / "degroote2016".
        roles: the ``MuscleRoles`` over the joint range (``crosses``, ``roles``
            (n, nq), ``changes``).
        tendon_strain: (n,) e_max, tendon strain at F_max (dimensionless).
        tendon_slack_length, optimal_fiber_length: (n,) m.
        length_error: (n,) l_s e_max, m.
        relative_error: (n,) l_s e_max / l_opt.
        threshold: the flag's bound on ``relative_error``.
        source: the model file.
    """

    names: tuple[str, ...]
    curves: tuple[str, ...]
    roles: MuscleRoles
    tendon_strain: np.ndarray
    tendon_slack_length: np.ndarray
    optimal_fiber_length: np.ndarray
    length_error: np.ndarray
    relative_error: np.ndarray
    threshold: float
    source: str = ""

    @property
    def flagged(self) -> np.ndarray:
        """(n,) bool: ``relative_error`` above ``threshold``."""
        return self.relative_error > self.threshold

    @property
    def ok(self) -> bool:
        """No muscle flagged."""
        return not bool(self.flagged.any())

    def __str__(self) -> str:
        sign = {1: "+", -1: "-", 0: "0"}
        coords = self.roles.coordinates
        width = max(8, *(len(n) for n in self.names)) + 2
        lines = [
            f"muscle check of {self.source or 'imported model'}: rigid tendon; roles on "
            f"{', '.join(coords)} (+ flexor, - extensor, 0 sign changes, . not crossed) "
            f"over a {' x '.join(str(a.size) for a in self.roles.axes)} grid",
            f"{'muscle':<{width}}{'curve':<14}{'roles':<{max(6, 2 * len(coords) + 1)}}"
            f"{'e_max':>8}{'l_s e_max (m)':>15}{'/ l_opt':>9}  flag",
        ]
        for i, name in enumerate(self.names):
            roles = " ".join(sign[int(self.roles.roles[i, j])] if self.roles.crosses[i, j]
                             else "." for j in range(len(coords)))
            flag = f"> {self.threshold:g}" if self.flagged[i] else "-"
            lines.append(f"{name:<{width}}{self.curves[i]:<14}"
                         f"{roles:<{max(6, 2 * len(coords) + 1)}}{self.tendon_strain[i]:>8.4f}"
                         f"{self.length_error[i]:>15.3e}{self.relative_error[i]:>9.4f}  {flag}")
        lines += [f"  sign change: {c}" for c in self.roles.changes]
        n_bad = int(self.flagged.sum())
        lines.append(f"rigid tendon: {n_bad} of {len(self.names)} muscles with l_s e_max / l_opt "
                     f"> {self.threshold:g}")
        return "\n".join(lines)
