"""OpenSim models read into Pinocchio (package).

``read_osim`` reads an .osim file into an ``OsimModel`` (``reader``, with the
records of ``records`` and the XML helpers of ``_xml``);
``osim_pinocchio_model`` builds its Pinocchio model (``pinocchio_model``);
``path_lengths`` / ``path_moment_arms`` give a muscle's length and moment arms
along straight segments between its path points (``path3d``). OpenSim itself
is not needed (tests use it as the reference). docs/osim.md says what is read,
what is refused and how closely the results agree with OpenSim 4.6.
"""

from .records import OsimModel
from .reader import read_osim

__all__ = ["OsimModel", "read_osim"]
