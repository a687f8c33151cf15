"""The folder lock of a batch or an atlas run: one live writer per output folder.

A run that writes into a folder holds the lock file :data:`LOCK_FILE` in it for its whole
duration; the file holds the run's process id. A second run on the same folder is refused
(:class:`~slipplan.errors.OutputLocked`) while that process lives; a lock left behind by a
process that died (killed, crashed, the machine rebooted) is taken over. :func:`hold_lock` is
the only way ``slipplan batch`` (:mod:`slipplan.batch.engine`) and ``slipplan atlas``
(:mod:`slipplan.atlas.runner`) take it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from slipplan._io import process_alive, reason
from slipplan.errors import OutputError, OutputExists, OutputLocked

__all__ = ["LOCK_FILE", "hold_lock", "lock_holder", "output_folder_lock"]

#: Lock file of a running batch or atlas in its folder, holding the run's process id.
LOCK_FILE = ".batch.lock"


@contextlib.contextmanager
def hold_lock(folder: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold ``folder``'s lock file for the duration of the ``with`` block.

    The lock file is created exclusively (``O_EXCL``), so of two runs starting together
    exactly one gets it; it is removed when the block ends, however it ends.

    Args:
        folder: An existing folder.

    Yields:
        The lock file's path (``folder / LOCK_FILE``).

    Raises:
        OutputLocked: A live process holds the lock (its process id in the message), or a
            dead process's lock could not be taken over (another run took it first).
        OSError: The folder cannot be written; callers turn it into
            :class:`~slipplan.errors.OutputError` naming their folder.
    """
    out = Path(folder)
    lock = out / LOCK_FILE
    for _ in range(2):  # a second try after removing a dead process's lock
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = lock_holder(lock)
            if holder is not None and process_alive(holder):
                raise OutputLocked(str(out), holder) from None
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(f"{os.getpid()}\n")
        break
    else:
        raise OutputLocked(str(out), lock_holder(lock) or -1)
    try:
        yield lock
    finally:
        lock.unlink(missing_ok=True)


@contextlib.contextmanager
def output_folder_lock(
    folder: str | os.PathLike[str], *, manifest: str, force: bool, what: str
) -> Iterator[Path]:
    """Check ``folder``, create it and hold its lock (:func:`hold_lock`) for the ``with`` block.

    The folder must be absent, empty (but for a lock file) or an earlier run's, which holds
    its ``manifest`` file; ``force`` also accepts any other folder (the run's own outputs
    replace their earlier versions; nothing else in it is touched).

    Args:
        folder: The output folder (its missing parents are created).
        manifest: File name that marks the folder as an earlier run's (``batch.json``).
        force: Accept a folder that holds other files.
        what: The run's kind for messages (``batch``, ``atlas``).

    Yields:
        The folder as a Path.

    Raises:
        OutputExists: ``folder`` is a file, or holds other files without ``manifest`` and
            ``force`` is not set.
        OutputLocked: A live process holds the folder's lock.
        OutputError: The folder cannot be written (any :class:`OSError` in the block too).
    """
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise OutputExists(str(out))
    try:
        foreign = [p for p in out.iterdir() if p.name != LOCK_FILE] if out.is_dir() else []
        if foreign and not (out / manifest).is_file() and not force:
            raise OutputExists(str(out))
        out.mkdir(parents=True, exist_ok=True)
        with hold_lock(out):
            yield out
    except OSError as exc:
        raise OutputError(str(out), f"cannot write the {what} folder: {reason(exc)}") from exc


def lock_holder(lock: str | os.PathLike[str]) -> int | None:
    """Process id in a lock file (None: absent or unreadable, e.g. half-written)."""
    try:
        return int(Path(lock).read_text(encoding="utf-8").strip())
    except (OSError, ValueError):
        return None
