"""File-writing helpers shared by every module that writes user files (internal)."""

from __future__ import annotations

from pathlib import Path

from slipplan.errors import OutputExists


def write_new_text(path: str | Path, text: str, *, force: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path``; without ``force`` an existing file is never touched.

    The existence check and the creation are one operation (exclusive open), so a file that
    appears meanwhile is not overwritten either.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false.
    """
    out = Path(path)
    try:
        with out.open("w" if force else "x", encoding="utf-8") as handle:
            handle.write(text)
    except FileExistsError:
        raise OutputExists(str(out)) from None
    return out
