"""OpenSim models read into Pinocchio (package).

``read_osim`` reads an .osim file into an ``OsimModel`` (``reader``, with the
records of ``records``, the XML helpers of ``_xml``, the muscles of
``muscle_reader``);
``osim_pinocchio_model`` builds its Pinocchio model (``pinocchio_model``);
``StraightPath`` / ``path_lengths`` / ``path_moment_arms`` give a muscle's
length and moment arms along straight segments between its path points
(``path3d``); ``WrappedPath`` the same with the muscle's PathWraps applied
as OpenSim 4.6 applies them, ``muscle_path`` whichever of the two a muscle
needs (``wrapped_path``); ``OsimMuscleSet`` is the set of its muscles with their Hill
parameters, curve families and paths, as ``StaticOptimization`` takes it
(``muscle_set``), with its roles from the moment arms over the joint range
(``muscle_roles``: ``muscle_roles``, ``MuscleRoles``), the tendon strain at F_max
its rigid tendon neglects (``tendon_strain``) and ``OsimMuscleSet.check()``'s
report of both (``set_check``: ``OsimMuscleCheck``); ``osim_urdf_text``
(``urdf_writer``) and ``write_muscles_toml`` /
``read_muscles_toml`` (``muscle_toml``) write it in our own formats, and
``write_imported`` / ``read_imported`` / ``import_osim`` (``imported``) write
both files and load them back; ``write_osim`` / ``osim_model_text``
(``osim_writer``) write an ``OsimModel`` back as an .osim file. OpenSim
itself is not needed (tests use it as the reference).
docs/osim.md says what is read, what is refused and how closely the results
agree with OpenSim 4.6.
"""

from .imported import import_osim, read_imported, write_imported
from .muscle_roles import MuscleRoles, muscle_roles
from .muscle_set import OsimArm, OsimMuscleSet
from .muscle_toml import read_muscles_toml, write_muscles_toml
from .osim_writer import osim_model_text, write_osim
from .path3d import StraightPath, path_lengths, path_moment_arms
from .pinocchio_model import osim_pinocchio_model
from .reader import read_osim
from .records import OsimModel
from .set_check import OsimMuscleCheck
from .urdf_writer import osim_urdf_text
from .wrapped_path import WrappedPath, WrappedPathResult, muscle_path

__all__ = ["MuscleRoles", "OsimArm", "OsimModel", "OsimMuscleCheck", "OsimMuscleSet",
           "StraightPath", "WrappedPath", "WrappedPathResult", "import_osim", "muscle_path",
           "muscle_roles", "osim_model_text", "osim_pinocchio_model",
           "osim_urdf_text", "path_lengths", "path_moment_arms", "read_imported",
           "read_muscles_toml", "read_osim", "write_imported", "write_muscles_toml",
           "write_osim"]
