"""Writing files safely: atomically, never over a file the caller did not mean to
replace, with errors that name the path.

Every file biarticular writes goes through ``staged``: the content goes to a
temporary file in the target's own directory (``.NAME.XXXXXX.tmp``), is
flushed to disk, and is then moved over the target with ``os.replace``, which
is atomic on POSIX and Windows. A reader, a crash or a Ctrl-C therefore sees
the old file or the new one, never half of one. Several files staged together
(a result and its JSON summary) are moved one after the other with Ctrl-C
held back until the last rename (``deferred_interrupt``), so that an
interrupt never leaves one new and one old; a temporary file whose writing
failed or was interrupted is removed.

``check_output`` is the up-front check of a path to be written: called
before any work starts, it raises the ``OSError`` the write would raise
later, with a message that names the path.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path


def check_output(path: Path, *, overwrite: bool, hint: str = "pass overwrite=True") -> Path:
    """Check that ``path`` can be written as a new file (or replaced, if ``overwrite``).

    Nothing is created: the directory that would hold the file (or the nearest
    existing ancestor, which the write would create the directories in) is
    probed with a temporary file that is removed at once.

    Args:
        path: the file to write.
        overwrite: an existing file may be replaced.
        hint: how the caller asks for ``overwrite`` (for the message).

    Returns:
        ``path`` as given.

    Raises:
        IsADirectoryError: ``path`` is a directory.
        FileExistsError: ``path`` exists and ``overwrite`` is False.
        NotADirectoryError: a parent of ``path`` is a file.
        PermissionError / OSError: the directory cannot be written to.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory, cannot write a file there")
    if (path.exists() or path.is_symlink()) and not overwrite:
        raise FileExistsError(f"{path}: already exists ({hint} to replace it)")
    check_directory(path.parent)
    return path


def check_directory(directory: Path) -> Path:
    """Check that files can be created in ``directory`` (existing or to be made).

    Raises:
        NotADirectoryError: ``directory`` or one of its parents is a file.
        PermissionError / OSError: the nearest existing directory cannot be
            written to (the message names it).
    """
    directory = Path(directory)
    existing = directory
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise NotADirectoryError(
            f"{existing}: is a file, not a directory (cannot write into {directory})"
        )
    try:
        fd, probe = tempfile.mkstemp(prefix=".biarticular-probe-", dir=existing)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        if existing == directory:
            message = f"{directory}: cannot write files here ({reason})"
        else:
            message = f"{directory}: cannot create this directory in {existing} ({reason})"
        error = type(exc)(message)
        error.errno = exc.errno
        raise error from exc
    os.close(fd)
    os.unlink(probe)
    return directory


def make_directory(directory: Path) -> Path:
    """``directory.mkdir(parents=True, exist_ok=True)``, the error naming the path."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except FileExistsError as exc:
        raise NotADirectoryError(f"{directory}: exists and is not a directory") from exc
    return directory


@contextlib.contextmanager
def staged(*targets: Path, overwrite: bool = True) -> Iterator[tuple[Path, ...]]:
    """Temporary files for ``targets``, moved over them together on success.

    Usage::

        with staged(npz, json_file, overwrite=False) as (tmp_npz, tmp_json):
            ...write tmp_npz and tmp_json...

    The temporary files are created in each target's directory (created if
    missing), with the permissions a new file would get. On leaving the block
    normally each is flushed to disk and renamed over its target, in order,
    with Ctrl-C deferred until all are in place. On any exception
    (``KeyboardInterrupt`` included) the temporary files are removed and the
    targets are untouched.

    Args:
        targets: the final paths.
        overwrite: replace existing targets. When False an existing target
            raises ``FileExistsError`` before anything is written, and the
            commit links each file into place (``os.link``), which fails
            rather than replace a file that appeared meanwhile.

    Raises:
        OSError: naming the path (``check_output``'s exceptions, then those
            of the writes).
    """
    targets = tuple(Path(t) for t in targets)
    for t in targets:
        check_output(t, overwrite=overwrite)
    temps: list[Path] = []
    try:
        for t in targets:
            make_directory(t.parent)
            temps.append(_temporary(t))
        yield tuple(temps)
        for tmp in temps:
            _flush(tmp)
        with deferred_interrupt():
            _commit(temps, targets, overwrite)
        for directory in {t.parent for t in targets}:
            _flush_directory(directory)
    finally:
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def write_text(path: Path, text: str, *, overwrite: bool = True) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (``staged``); returns the path."""
    path = Path(path)
    with staged(path, overwrite=overwrite) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    return path


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of the file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Hold back SIGINT (Ctrl-C) inside the block; deliver it on leaving.

    Only in the main thread (the only one Python delivers signals to); a
    no-op elsewhere. The handler in place before is restored, then called
    with the deferred signal (so ``KeyboardInterrupt`` is raised after the
    block, not inside it).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            if previous is signal.SIG_DFL:
                os.kill(os.getpid(), signal.SIGINT)
            elif callable(previous):
                previous(signal.SIGINT, None)


def _temporary(target: Path) -> Path:
    """A new empty file ``.NAME.XXXXXX.tmp`` beside ``target``, mode as for a new file."""
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    # mkstemp makes the file private (0600); a written file gets 0666 minus the umask
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(name, 0o666 & ~umask)
    return Path(name)


def _flush(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def _flush_directory(directory: Path) -> None:
    """fsync the directory, so that the renames survive a power cut (POSIX only)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _commit(temps: list[Path], targets: tuple[Path, ...], overwrite: bool) -> None:
    """Move each temporary file over its target, in order."""
    if overwrite:
        for tmp, target in zip(temps, targets, strict=True):
            os.replace(tmp, target)
        return
    placed: list[Path] = []
    try:
        for tmp, target in zip(temps, targets, strict=True):
            try:
                os.link(tmp, target)  # fails if target exists: never replaces
            except FileExistsError as exc:
                raise FileExistsError(
                    f"{target}: already exists (created while this one was written)"
                ) from exc
            except OSError:
                # a file system without hard links: check, then rename
                if target.exists():
                    raise FileExistsError(f"{target}: already exists") from None
                os.replace(tmp, target)
            placed.append(target)
    except BaseException:
        for target in placed:  # a unit is written whole or not at all
            with contextlib.suppress(OSError):
                target.unlink()
        raise
