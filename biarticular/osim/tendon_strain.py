"""The tendon strain at F_max that a rigid tendon neglects, per imported muscle.

Every Hill model here takes the tendon rigid (l_T = l_s, ``biarticular.hill``):
the fibre length is L - l_s along the tendon. An OpenSim muscle's tendon
stretches with its force; at F_max it is l_s (1 + e_max) long, so at full
force the rigid model puts the fibre ``l_s e_max`` metres too long (a relative
error ``l_s e_max / l_opt`` on the normalised fibre length).

e_max is the strain at which the muscle's own tendon force-strain curve
reaches 1 (force over F_max), in OpenSim 4.6's curves:

* Thelen2003Muscle (``thelen.tendon_force_length``, exponential toe then
  linear): the inverse ``thelen.tendon_strain_at(1)`` with the muscle's
  ``FmaxTendonStrain`` e0T (OpenSim 4.6's default 0.04 when the file omits
  it), which the curve is built to reach at 1: e_max = e0T;
* DeGrooteFregly2016Muscle: f_T(l~_T) = c1 exp(kT (l~_T - c2)) - c3, with
  c1 = 0.2, c2 = 1, c3 = 0.2 and kT = ln((1 + c3) / c1) / (1 + e0 - c2),
  e0 = ``tendon_strain_at_one_norm_force`` (default 0.049); its inverse at 1
  (``hill.degroote_tendon_strain_at``, the De Groote module's) is e_max = e0.
"""

from __future__ import annotations

import math

from .. import thelen
from ..errors import ModelError
from ..hill import (
    DEGROOTE_TENDON,
    DEGROOTE_TENDON_STRAIN,
    degroote_tendon_force_length,
    degroote_tendon_strain_at,
)
from .records import OsimModel, OsimMuscle

__all__ = ["DEGROOTE_TENDON", "DEGROOTE_TENDON_STRAIN", "degroote_tendon_force_length",
           "degroote_tendon_strain_at", "tendon_strain_at_f_max"]

def tendon_strain_at_f_max(osim: OsimModel, m: OsimMuscle,
                           params: thelen.ThelenCurveParameters | None = None) -> float:
    """The tendon strain (dimensionless) at which muscle ``m``'s tendon force reaches F_max.

    Args:
        osim: the model (for the messages). m: a Thelen2003Muscle or
            DeGrooteFregly2016Muscle of it.
        params: the Thelen muscle's ``ThelenCurveParameters`` (None: read from
            ``m.properties``, OpenSim's defaults for those it omits).

    Raises:
        ModelError: naming the file, muscle, property and value: a
            ``tendon_strain_at_one_norm_force`` that is not > 0, another muscle type.
    """
    if m.type == "Thelen2003Muscle":
        if params is None:
            e0 = m.properties.get("FmaxTendonStrain", thelen.ThelenCurveParameters().
                                  fmax_tendon_strain)
            try:
                params = thelen.ThelenCurveParameters(fmax_tendon_strain=e0)
            except (TypeError, ValueError) as exc:
                raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: "
                                 f"<FmaxTendonStrain>: {exc}") from None
        return float(thelen.tendon_strain_at(1.0, params))
    if m.type == "DeGrooteFregly2016Muscle":
        e0 = m.properties.get("tendon_strain_at_one_norm_force", DEGROOTE_TENDON_STRAIN)
        if not (math.isfinite(e0) and e0 > 0.0):
            raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: "
                             f"<tendon_strain_at_one_norm_force> is {e0!r}; it must be > 0")
        return float(degroote_tendon_strain_at(1.0, e0))
    raise ModelError(f"{osim.path}: <{m.type} name={m.name!r}>: no tendon curve for this "
                     "muscle type (Thelen2003Muscle, DeGrooteFregly2016Muscle)")
