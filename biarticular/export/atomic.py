"""Writing an exported file: atomically, with a header naming what it came from.

``write_atomically`` writes to a temporary file in the target's directory
and renames it over the target with ``os.replace`` (atomic on POSIX and
Windows within one file system), so a reader never sees half a file and a
failed export leaves nothing behind: not the target, not the temporary file.
``header_lines`` is the provenance both formats put in an XML comment.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import ModelError
from .geometry import ExportModel


def package_version() -> str:
    """The installed biarticular version (the package's ``__version__``)."""
    from importlib import metadata

    try:
        return metadata.version("biarticular")
    except metadata.PackageNotFoundError:  # pragma: no cover - a bare source tree
        return "unknown"


def header_lines(model: ExportModel, engine: str) -> list[str]:
    """The provenance lines of an exported file (no comment markers)."""
    urdf, muscle_file = model.sources
    return [
        f"{engine} model exported by biarticular {package_version()} (biarticular export).",
        f"Arm: {urdf.name} ({urdf}); muscles: preset {model.preset!r}, "
        f"file {muscle_file.name} ({muscle_file}).",
        "Mapping and what does not carry over: docs/export.md of the biarticular repository.",
    ]


def xml_comment(lines: list[str]) -> str:
    """An XML comment holding ``lines`` ('--' is not allowed inside one: it becomes '- -')."""
    body = "\n".join("  " + line.replace("--", "- -") for line in lines)
    return f"<!--\n{body}\n-->\n"


def write_atomically(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and ``os.replace``.

    Returns:
        the path written.

    Raises:
        ModelError: the directory does not exist or cannot be written, naming
            the path and the reason; nothing is left behind.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise ModelError(f"{target}: cannot write: directory {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise ModelError(f"{target}: cannot write: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as exc:
        _remove_quietly(tmp)
        raise ModelError(f"{target}: cannot write: {exc.strerror or exc}") from exc
    except BaseException:
        _remove_quietly(tmp)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _remove_quietly(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
