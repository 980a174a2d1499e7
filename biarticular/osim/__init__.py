"""OpenSim models read into Pinocchio (package).

``read_osim`` reads an .osim file into an ``OsimModel`` (``reader``, with the
records of ``records``, the XML helpers of ``_xml``, the muscles of
``muscle_reader``);
``osim_pinocchio_model`` builds its Pinocchio model (``pinocchio_model``);
``StraightPath`` / ``path_lengths`` / ``path_moment_arms`` give a muscle's
length and moment arms along straight segments between its path points
(``path3d``); ``WrappedPath`` the same with the muscle's PathWraps applied
as OpenSim 4.6 applies them, ``muscle_path`` whichever of the two a muscle
needs (``wrapped_path``). OpenSim itself is not needed (tests use it as the reference).
docs/osim.md says what is read, what is refused and how closely the results
agree with OpenSim 4.6.
"""

from .path3d import StraightPath, path_lengths, path_moment_arms
from .pinocchio_model import osim_pinocchio_model
from .reader import read_osim
from .records import OsimModel
from .wrapped_path import WrappedPath, WrappedPathResult, muscle_path

__all__ = ["OsimModel", "StraightPath", "WrappedPath", "WrappedPathResult", "muscle_path",
           "osim_pinocchio_model", "path_lengths", "path_moment_arms", "read_osim"]
