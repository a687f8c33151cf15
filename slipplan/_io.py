"""Reading and writing user files: validated up front, written atomically (internal).

Every module that writes a user's file or folder goes through here, so the promises hold in
one place:

* Targets are checked before any work (:func:`check_output_file`, :func:`check_output_folder`):
  a name, an existing parent folder, no folder where a file goes (or the reverse), a known
  image suffix, and no existing output without ``force``.
* Files are written to a temporary file beside the target and moved into place when complete
  (:func:`write_file`); without ``force`` the move never replaces a file that appeared meanwhile.
* Folders are written into a temporary folder beside the target and moved into place when the
  command has finished (:func:`output_folder`); ``force`` replaces the old folder whole (its
  files never mix with the new ones), a run that fails leaves nothing behind, and a folder
  holding files slipplan did not write is never replaced.
* Every :class:`OSError` becomes :class:`~slipplan.errors.OutputError` (writing) or
  :class:`~slipplan.errors.DataFileError` (reading), one line naming the path and the reason.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
from collections.abc import Callable, Collection, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from slipplan.errors import DataFileError, OutputError, OutputExists, ParameterError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Image suffixes matplotlib writes without extra packages (``savefig`` formats).
IMAGE_SUFFIXES = (".eps", ".jpeg", ".jpg", ".pdf", ".png", ".ps", ".svg", ".svgz", ".tif", ".tiff")


def reason(exc: OSError) -> str:
    """The operating system's one-line reason for ``exc`` (e.g. ``Permission denied``)."""
    return exc.strerror or str(exc) or type(exc).__name__


def relative_name(path: str | Path, folder: str | Path) -> str:
    """``path`` named from ``folder`` (resolved), ``/``-separated on every system, for a file
    that names another one (plan.json's problem, a problem file's grid); ``str(path)`` where no
    relative name exists (another drive on Windows)."""
    try:
        return Path(os.path.relpath(path, Path(folder).resolve())).as_posix()
    except ValueError:
        return str(path)


def read_bytes(path: str | Path) -> bytes:
    """The bytes of a user's file; any :class:`OSError` becomes a DataFileError."""
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise DataFileError(str(path), f"cannot read the file: {reason(exc)}") from exc


def read_text(path: str | Path) -> str:
    """The UTF-8 text of a user's file (DataFileError when unreadable or not UTF-8)."""
    raw = read_bytes(path)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFileError(str(path), f"not a UTF-8 text file ({exc.reason})") from exc


def check_output_file(
    flag: str,
    path: str | Path,
    *,
    force: bool = False,
    suffixes: Collection[str] | None = None,
) -> Path:
    """Check, before any work, that ``path`` can take a new file; returns it as a Path.

    Args:
        flag: The parameter's name as the user spelled it (``--out``, ``out_path``).
        path: The file.
        force: Whether an existing file may be replaced.
        suffixes: Allowed suffixes (lower case, with the dot); ``None`` allows any.

    Raises:
        ParameterError: An empty name, a folder, a missing parent folder or a bad suffix.
        OutputExists: The file exists and ``force`` is not set.
    """
    out = _named(flag, path, "a file name")
    if suffixes is not None and out.suffix.lower() not in suffixes:
        raise ParameterError(flag, str(out), f"a file name ending in {' / '.join(suffixes)}")
    parent = out.parent
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise ParameterError(flag, str(out), f"a file in an existing folder ({parent} {what})")
    if out.is_dir():
        raise ParameterError(flag, str(out), "a file name (it is a folder)")
    if out.exists() and not force:
        raise OutputExists(str(out))
    _probe(out, directory=False)
    return out


def _probe(out: Path, *, directory: bool) -> None:
    """Create and remove a temporary file (or folder) beside ``out``: the folder must take new
    entries (not read-only, not /proc, permissions), found out before any work starts."""
    tmp = temporary_path(out, "tmp")
    try:
        if directory:
            tmp.mkdir()
            tmp.rmdir()
        else:
            tmp.touch(exist_ok=False)
            tmp.unlink()
    except OSError as exc:
        raise OutputError(str(out), f"cannot write here: {reason(exc)}") from exc


def temporary_path(out: Path, kind: str = "tmp") -> Path:
    """A fresh hidden name beside ``out``: ``.<name>.<pid>.<8 hex>.<kind>`` (``tmp`` or
    ``old``); :func:`remove_stale_temporaries` recognises it when its process has died."""
    return out.with_name(f".{out.name}.{os.getpid()}.{secrets.token_hex(4)}.{kind}")


#: The names :func:`temporary_path` makes: ``.<name>.<pid>.<8 hex>.tmp`` or ``.old``.
TEMPORARY_NAME = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[0-9a-f]{8}\.(?P<kind>tmp|old)$")


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (signal 0 probes without signalling)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    except OSError:  # e.g. a pid beyond the system's range
        return False
    return True


def remove_stale_temporaries(folder: Path, name: str | None = None) -> list[Path]:
    """Remove the temporary files and folders that dead processes left in ``folder``.

    A process killed by SIGKILL (or a crash, or a power cut) cannot remove the hidden
    temporary it was writing (``.<name>.<pid>.<8 hex>.tmp``, see :func:`output_folder` and
    :func:`write_file`). Only entries with exactly that name pattern whose process id is no
    longer alive are removed: the temporaries of live processes (another run writing beside
    this one) and every other file, a user's included, are left alone. A ``.old`` entry (an
    earlier output folder moved aside while its replacement moves in) is removed only when its
    target exists again, so an interrupted replace never loses both.

    Args:
        folder: The folder to clean (a missing or unreadable one is skipped).
        name: Only the temporaries of this target name; None: of any target.

    Returns:
        The entries removed.
    """
    removed: list[Path] = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for entry in entries:
        found = TEMPORARY_NAME.match(entry.name)
        if found is None or (name is not None and found["name"] != name):
            continue
        pid = int(found["pid"])
        if pid == os.getpid() or process_alive(pid):
            continue
        if found["kind"] == "old" and not (folder / found["name"]).exists():
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
            removed.append(entry)
    return removed


def check_image_file(flag: str, path: str | Path, *, force: bool = False) -> Path:
    """:func:`check_output_file` for a figure: the suffix names a format matplotlib writes."""
    return check_output_file(flag, path, force=force, suffixes=IMAGE_SUFFIXES)


def write_file(path: str | Path, write: Callable[[Path], object], *, force: bool = False) -> Path:
    """Write a file atomically: ``write(tmp)`` fills a temporary file beside ``path``, which is
    then moved into place. Without ``force`` an existing ``path`` is never replaced, even one
    that appeared while writing.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false.
        OutputError: The operating system refused (permissions, read-only, disk full...).
    """
    return write_files([(path, write)], force=force)[0]


def write_files(
    items: Sequence[tuple[str | Path, Callable[[Path], object]]], *, force: bool = False
) -> list[Path]:
    """:func:`write_file` for several files at once: every file is written to its temporary
    first, and only when all are complete are they moved into place (a failure writes none).

    Raises:
        OutputExists, OutputError: As :func:`write_file`.
    """
    outs = [Path(path) for path, _ in items]
    for out in outs:
        if out.exists() and not force:
            raise OutputExists(str(out))
    for out in outs:
        remove_stale_temporaries(out.parent, out.name)
    temps = [temporary_path(out, "tmp") for out in outs]
    current = outs[0] if outs else Path()
    try:
        try:
            for out, tmp, (_, write) in zip(outs, temps, items, strict=True):
                current = out
                write(tmp)
            for out, tmp in zip(outs, temps, strict=True):
                current = out
                if force:
                    os.replace(tmp, out)
                else:
                    _link_new(tmp, out)
        finally:
            for tmp in temps:
                with contextlib.suppress(OSError):
                    tmp.unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(str(current), f"cannot write the file: {reason(exc)}") from exc
    return outs


def write_text(path: str | Path, text: str, *, force: bool = False) -> Path:
    """:func:`write_file` for UTF-8 text."""
    return write_file(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), force=force)


def save_figure(figure: Figure, path: str | Path, *, force: bool = False, dpi: int = 120) -> Path:
    """Save a matplotlib figure atomically in the format its suffix names.

    Raises:
        ParameterError: The suffix is not an image format (see :data:`IMAGE_SUFFIXES`).
        OutputExists, OutputError: As :func:`write_file`.
    """
    out = Path(path)
    fmt = out.suffix.lower().lstrip(".")
    if f".{fmt}" not in IMAGE_SUFFIXES:
        valid = f"an image file ending in {' / '.join(IMAGE_SUFFIXES)}"
        raise ParameterError("path", str(out), valid)
    return write_file(out, lambda tmp: figure.savefig(tmp, format=fmt, dpi=dpi), force=force)


def _link_new(tmp: Path, out: Path) -> None:
    """Move ``tmp`` to ``out`` unless ``out`` exists (a hard link is created exclusively)."""
    try:
        os.link(tmp, out)
    except FileExistsError:
        raise OutputExists(str(out)) from None
    except OSError:  # a file system without hard links: check, then move
        if out.exists():
            raise OutputExists(str(out)) from None
        os.replace(tmp, out)


def check_output_folder(
    flag: str, path: str | Path, *, force: bool = False, replaceable: Collection[str] = ()
) -> Path:
    """Check, before any work, that ``path`` can become an output folder; returns it.

    The folder must be absent or empty; with ``force`` it may also hold an earlier run's
    outputs, but only files named in ``replaceable`` (anything else is a user's and is never
    replaced). Missing parent folders are created by :func:`output_folder` (and removed again
    when the block fails).

    Raises:
        ParameterError: An empty name (``-o ""``), ``.``, a file on the path, or a file.
        OutputExists: The folder holds files and ``force`` is not set, or holds files that are
            not in ``replaceable``.
    """
    out = _named(flag, path, "a folder name")
    base = _existing_ancestor(out.parent)
    if not base.is_dir():
        raise ParameterError(flag, str(out), f"a folder path ({base} is a file)")
    if out.exists() and not out.is_dir():
        raise ParameterError(flag, str(out), "a folder (it exists as a file)")
    if out.is_dir():
        try:
            entries = sorted(p.name for p in out.iterdir())
        except OSError as exc:
            raise OutputError(str(out), f"cannot list the folder: {reason(exc)}") from exc
        if entries and not force:
            raise OutputExists(str(out))
        foreign = [name for name in entries if name not in replaceable]
        if foreign:
            raise OutputExists(
                str(out),
                detail=f"holds files slipplan did not write ({', '.join(foreign[:3])}"
                f"{', ...' if len(foreign) > 3 else ''}): refusing to replace it even with "
                "--force; move them or choose another folder",
            )
    else:
        _probe(base / out.name if base != out.parent else out, directory=True)
    return out


def _existing_ancestor(folder: Path) -> Path:
    """``folder`` or its nearest ancestor that exists."""
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


@contextlib.contextmanager
def output_folder(
    flag: str, path: str | Path, *, force: bool = False, replaceable: Collection[str] = ()
) -> Iterator[Path]:
    """Write a folder atomically: yields an empty temporary folder beside ``path``; when the
    block ends without an exception it replaces ``path`` whole, else it is removed.

    Checks ``path`` first with :func:`check_output_folder` (same arguments and errors).

    Raises:
        OutputError: The temporary folder cannot be created or moved into place.
    """
    out = check_output_folder(flag, path, force=force, replaceable=replaceable)
    remove_stale_temporaries(out.parent, out.name)
    created = _missing_parents(out)
    tmp = temporary_path(out, "tmp")
    done = False
    try:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp.mkdir()
        except OSError as exc:
            detail = f"cannot create the output folder: {reason(exc)}"
            raise OutputError(str(out), detail) from exc
        yield tmp
        _move_folder(tmp, out, force=force, replaceable=replaceable, flag=flag)
        done = True
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if not done:  # the parent folders this call created go too
            for folder in created:
                with contextlib.suppress(OSError):
                    folder.rmdir()


def _missing_parents(out: Path) -> list[Path]:
    """The parent folders of ``out`` that do not exist yet, deepest first."""
    missing = []
    folder = out.parent
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


def _move_folder(
    tmp: Path, out: Path, *, force: bool, replaceable: Collection[str], flag: str
) -> None:
    """Move the finished ``tmp`` to ``out``, replacing an earlier ``out`` whole."""
    check_output_folder(flag, out, force=force, replaceable=replaceable)  # it may have changed
    old = temporary_path(out, "old")
    try:
        if out.is_dir() and any(out.iterdir()):
            os.rename(out, old)
            try:
                os.rename(tmp, out)
            except OSError:
                os.rename(old, out)  # put the earlier folder back
                raise
        else:
            os.replace(tmp, out)  # onto an absent or empty folder
    except OSError as exc:
        raise OutputError(str(out), f"cannot move the outputs into place: {reason(exc)}") from exc
    shutil.rmtree(old, ignore_errors=True)


def _named(flag: str, path: str | Path, what: str) -> Path:
    """``path`` as a Path; refuses an empty name and names without a last part (``.``)."""
    if not isinstance(path, str | os.PathLike) or str(path) == "":
        raise ParameterError(flag, path, what)
    out = Path(path)
    if out.name in ("", ".", ".."):
        raise ParameterError(flag, str(path), f"{what} (not {str(path)!r})")
    return out


def write_new_text(path: str | Path, text: str, *, force: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path``; without ``force`` an existing file is never touched.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false.
        OutputError: The operating system refused.
    """
    return write_text(path, text, force=force)
