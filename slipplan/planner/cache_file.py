"""The on-disk format of :class:`~slipplan.planner.cache.SolverCache` (internal): one file per
(NLP structure, solver options), read back only when every check passes.

A file is a first line naming the format, a JSON header line and three sections: the
structure's skeleton (variable and parameter layouts, constraint blocks, labels and bounds,
as JSON), the ``plan_outputs`` function and the NLP function ``nlp(x, p) -> (f, g)``
(casadi-serialized; the last is only deserialized when a solver with other options is created
on the structure, so that it is created from exactly the graph a fresh build gives). The
solver, an nlpsol Function (IPOPT, fatrop) or fastip's Functions ``(fastip_fg, fastip_jh)``
(:func:`slipplan.planner.kkt.functions`, packed together; header ``kind``), is written beside
it in a file of its own (:func:`solver_path`) by casadi's file serializer: a fresh process
reads it from a file with 10-27 % less CPU than the same text from a Python string (0.61 s
against 0.83 s for the 8-step flat problem's 34 MB IPOPT solver; RESULTS.md). The header
holds the identity the file was written for (the structure key, the solver key, the casadi
and slipplan versions and a fingerprint of the code that builds the NLP), each section's and
the solver file's length and CRC-32, and a numeric self-check: the objective, a weighted sum
of the constraints and of the outputs at a fixed test point. :func:`read` returns ``None``
for a file written for another identity (a miss) and raises :class:`CacheFileError` for a
file that is truncated, corrupt or fails its self-check, or whose solver file is missing,
truncated or corrupt; casadi only ever sees sections and solver files whose CRC matched.
:func:`write` writes each file to a temporary file beside its target and renames it over the
target (the solver file first), so a reader sees whole files or none, whichever of several
writers wins.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi
import numpy as np

from slipplan._version import __version__
from slipplan.planner.layout import Constraints, Layout, Limit, Ref

MAGIC = b"slipplan-solver-cache 3\n"
#: Longest header line read (bytes): a foreign file cannot make the reader swallow it whole.
MAX_HEADER_BYTES = 1 << 20
#: Relative tolerance of the self-check (the same casadi evaluates the same graph).
CHECK_RTOL = 1e-9
SECTIONS = ("skeleton", "outputs", "nlp")
#: The solver file beside a cache file: its name is the cache file's with this ending added.
SOLVER_FILE_SUFFIX = "-fn"
#: What the solver section holds: one nlpsol Function, or fastip's packed Functions.
KINDS = ("nlpsol", "functions")

#: A solver as the cache keeps it: an nlpsol Function, or fastip's ``(fg, jh)`` Functions.
Solver = casadi.Function | tuple[casadi.Function, ...]


#: Sub-packages whose code builds the NLP: any change of theirs changes the disk keys.
_CODE_PACKAGES = ("planner", "terrain", "problem", "model")

_fingerprint: str | None = None


def cache_directory() -> Path:
    """The disk layer's folder: ``$SLIPPLAN_CACHE_DIR``, ``$XDG_CACHE_HOME/slipplan`` or
    ``~/.cache/slipplan``."""
    if os.environ.get("SLIPPLAN_CACHE_DIR"):
        return Path(os.environ["SLIPPLAN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "slipplan"


def code_fingerprint() -> str:
    """A hash of the source of the modules that build the NLP (a changed build is a miss)."""
    global _fingerprint
    if _fingerprint is None:
        root = Path(__file__).resolve().parents[1]
        digest = hashlib.sha256()
        for package in _CODE_PACKAGES:
            for path in sorted((root / package).rglob("*.py")):
                digest.update(path.relative_to(root).as_posix().encode())
                digest.update(path.read_bytes())
        _fingerprint = digest.hexdigest()[:16]
    return _fingerprint


def casadi_version() -> str:
    """The casadi version (its module attribute, which the stubs do not declare)."""
    return str(getattr(casadi, "__version__", "unknown"))


def disk_identity(key: tuple, skey: tuple) -> dict[str, str] | None:
    """What a disk file must have been written for; ``None`` when ``key`` is not value-like
    (a terrain keyed by identity)."""
    if not all(isinstance(k, str | int | float | bool | type(None)) for k in key):
        return None
    return {
        "structure": repr(key),
        "solver": repr(skey),
        "casadi": casadi_version(),
        "slipplan": __version__,
        "code": code_fingerprint(),
    }


def library_identity(key: tuple, kind: str = "ipopt") -> dict[str, str] | None:
    """What a compiled library of ``kind`` (``"ipopt"``: IPOPT's functions; ``"fastip"``:
    fastip's) must have been built for: all of the disk identity but the solver options (one
    library serves the cold and the warm solver, every fastip option set)."""
    identity = disk_identity(key, ())
    if identity is not None:
        identity.pop("solver")
        if kind != "ipopt":
            identity["functions"] = kind
    return identity


class CacheFileError(Exception):
    """A cache file that cannot be trusted (truncated, corrupt, failed self-check)."""


@dataclass
class Loaded:
    """What a cache file holds: the layouts, the constraint metadata, the functions."""

    x: Layout
    p: Layout
    g: Constraints
    outputs: casadi.Function
    solver: Solver | None
    nlp_text: str
    check: list[float]


def _layout_dict(layout: Layout) -> dict[str, Any]:
    return {
        "prefix": layout.prefix,
        "shapes": {k: list(v) for k, v in layout.shapes.items()},
        "where": {k: v.tolist() for k, v in layout.where.items()},
        "order": [list(o) for o in layout.order] if layout.order is not None else None,
        "size": layout.size,
    }


def _layout(data: dict[str, Any]) -> Layout:
    shapes = {k: (int(v[0]), int(v[1])) for k, v in data["shapes"].items()}
    where = {k: np.asarray(v, dtype=int).reshape(shapes[k]) for k, v in data["where"].items()}
    order = [(str(n), int(c)) for n, c in data["order"]] if data["order"] is not None else None
    return Layout(str(data["prefix"]), shapes, {}, where, order, int(data["size"]))


def _bound(value: Any) -> Any:
    return float(value) if isinstance(value, float) else [str(value.limit), int(value.entry)]


def _unbound(value: Any) -> Any:
    return float(value) if not isinstance(value, list) else Ref(Limit(value[0]), int(value[1]))


def _skeleton(x: Layout, p: Layout, g: Constraints) -> bytes:
    data = {
        "x": _layout_dict(x),
        "p": _layout_dict(p),
        "g": {
            "blocks": g.blocks,
            "labels": g.labels,
            "lower": [_bound(b) for b in g.lower],
            "upper": [_bound(b) for b in g.upper],
            "size": g.size,
        },
    }
    return json.dumps(data).encode("utf-8")


def _unskeleton(raw: bytes) -> tuple[Layout, Layout, Constraints]:
    data = json.loads(raw.decode("utf-8"))
    gd = data["g"]
    g = Constraints(
        rows=[],
        blocks={str(k): [int(i) for i in v] for k, v in gd["blocks"].items()},
        labels=[str(s) for s in gd["labels"]],
        lower=[_unbound(b) for b in gd["lower"]],
        upper=[_unbound(b) for b in gd["upper"]],
        size=int(gd["size"]),
    )
    if not (len(g.labels) == len(g.lower) == len(g.upper) == g.size):
        raise CacheFileError("the constraint metadata do not match in size")
    return _layout(data["x"]), _layout(data["p"]), g


def sizes(solver: Solver) -> tuple[int, int, int]:
    """The variable, parameter and constraint counts of a solver of either kind."""
    if isinstance(solver, tuple):  # fastip_fg(x, p) -> (f, grad f, g)
        return solver[0].size1_in(0), solver[0].size1_in(1), solver[0].size1_out(2)
    return solver.size1_in("x0"), solver.size1_in("p"), solver.size1_out("g")


def constraint_function(solver: Solver) -> casadi.Function:
    """``constraints(x, p) -> g`` of a solver of either kind."""
    if not isinstance(solver, tuple):
        return solver.get_function("nlp_g")
    nx, np_, _ = sizes(solver)
    x, p = casadi.MX.sym("x", nx), casadi.MX.sym("p", np_)
    return casadi.Function("constraints", [x, p], [solver[0](x, p)[2]], ["x", "p"], ["g"])


def _objective_constraints(solver: Solver, x: np.ndarray, p: np.ndarray) -> tuple[Any, Any]:
    if isinstance(solver, tuple):
        f, _, g = solver[0](x, p)
        return f, g
    return solver.get_function("nlp_f")(x, p), solver.get_function("nlp_g")(x, p)


def self_check(solver: Solver, outputs: casadi.Function) -> list[float]:
    """The objective, a weighted sum of the constraints and one of every output at a fixed
    test point (dimensionless numbers that any change of the graph changes); for fastip's
    Functions also a weighted sum of the Jacobian's and the Hessian's nonzeros there."""
    nx, np_, _ = sizes(solver)
    x = 0.5 + 0.1 * np.sin(np.arange(nx))
    p = 0.5 + 0.1 * np.cos(np.arange(np_))
    f_value, g_value = _objective_constraints(solver, x, p)
    f = float(f_value)
    g = np.asarray(g_value).ravel()
    w = np.cos(0.7 * np.arange(g.size))
    values = [f, float(g @ w)]
    arrays = [np.asarray(out).ravel() for out in outputs.call([x, p])]
    if isinstance(solver, tuple):  # the Jacobian's and the Hessian's nonzeros
        arrays += [np.asarray(out.nonzeros()) for out in solver[1].call([x, p, w])]
    for arr in arrays:
        values.append(float(arr @ np.cos(0.3 * np.arange(arr.size))))
    return values


def solver_path(path: Path) -> Path:
    """The solver file of the cache file ``path``."""
    return path.with_name(path.name + SOLVER_FILE_SUFFIX)


def _write_solver(target: Path, solver: Solver) -> tuple[int, int]:
    """Write ``solver`` to ``target`` atomically with casadi's file serializer; returns the
    file's length and CRC-32."""
    fd, tmp = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        packer = casadi.FileSerializer(tmp)
        packer.pack(list(solver) if isinstance(solver, tuple) else solver)
        del packer  # closes the file
        raw = Path(tmp).read_bytes()
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return len(raw), zlib.crc32(raw)


def _read_solver(target: Path, size: int, crc: int, kind: str) -> Solver:
    """The solver in ``target`` once its length and CRC-32 match the header's."""
    try:
        raw = target.read_bytes()
    except OSError as exc:
        raise CacheFileError(f"its solver file cannot be read ({exc})") from exc
    if len(raw) != size or zlib.crc32(raw) != crc:
        raise CacheFileError("its solver file is truncated or corrupt")
    made = casadi.FileDeserializer(str(target)).unpack()
    if kind == "nlpsol" and isinstance(made, casadi.Function):
        return made
    if kind == "functions" and isinstance(made, list) and len(made) == 2:
        return tuple(made)
    raise CacheFileError(f"the solver file does not hold the {kind} the header names")


def write(path: Path, identity: dict[str, str], x: Layout, p: Layout, g: Constraints,
          outputs: casadi.Function, solver: Solver,
          nlp: casadi.Function) -> None:  # fmt: skip
    """Write a cache file atomically (temporary file in the same folder, then rename).

    Raises:
        OSError: The folder cannot be written.
    """
    sections = {
        "skeleton": _skeleton(x, p, g),
        "outputs": outputs.serialize().encode("latin-1"),
        "nlp": nlp.serialize().encode("latin-1"),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {
        "identity": identity,
        "kind": KINDS[isinstance(solver, tuple)],
        "sections": [[name, len(sections[name]), zlib.crc32(sections[name])] for name in SECTIONS],
        "solver_file": list(_write_solver(solver_path(path), solver)),
        "check": self_check(solver, outputs),
    }
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(MAGIC)
            fh.write(json.dumps(header).encode("utf-8") + b"\n")
            for name in SECTIONS:
                fh.write(sections[name])
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read(path: Path, identity: dict[str, str], *, solver: bool = True) -> Loaded | None:
    """Read a cache file written for ``identity``; ``None`` when it is missing or was written
    for another identity (a foreign file). Without ``solver`` the solver file is not read
    (the caller makes the solver from a compiled library and self-checks it against
    :attr:`Loaded.check`).

    Raises:
        CacheFileError: The file or its solver file is missing, truncated or corrupt, or its
            functions fail the self-check.
    """
    try:
        fh = path.open("rb")
    except FileNotFoundError:
        return None
    with fh:
        if fh.readline(len(MAGIC)) != MAGIC:
            raise CacheFileError("not a slipplan solver-cache file")
        line = fh.readline(MAX_HEADER_BYTES)
        try:
            header = json.loads(line.decode("utf-8"))
            stored_identity = header["identity"]
            spec = [(str(n), int(size), int(crc)) for n, size, crc in header["sections"]]
            check = [float(v) for v in header["check"]]
            kind = str(header["kind"])
            solver_size, solver_crc = (int(v) for v in header["solver_file"])
        except (ValueError, KeyError, TypeError) as exc:
            raise CacheFileError(f"unreadable header ({exc})") from exc
        if stored_identity != identity:
            return None
        if [n for n, _, _ in spec] != list(SECTIONS) or kind not in KINDS:
            raise CacheFileError("unexpected sections or solver kind")
        raw: dict[str, bytes] = {}
        for name, size, crc in spec:
            raw[name] = fh.read(size)
            if len(raw[name]) != size:
                raise CacheFileError(f"truncated in section {name!r}")
            if zlib.crc32(raw[name]) != crc:
                raise CacheFileError(f"checksum mismatch in section {name!r}")
        if fh.read(1) or fh.tell() != path.stat().st_size:
            raise CacheFileError("trailing bytes or a truncated file")
    try:
        x, p, g = _unskeleton(raw["skeleton"])
        outputs = casadi.Function.deserialize(raw["outputs"].decode("latin-1"))
        made = _read_solver(solver_path(path), solver_size, solver_crc, kind) if solver else None
    except (RuntimeError, ValueError, KeyError, TypeError) as exc:
        raise CacheFileError(f"cannot rebuild the functions ({exc})") from exc
    if made is not None:
        verify(made, outputs, x, p, g, check)
    return Loaded(x, p, g, outputs, made, raw["nlp"].decode("latin-1"), check)


def verify(solver: Solver, outputs: casadi.Function, x: Layout, p: Layout,
           g: Constraints, check: list[float]) -> None:  # fmt: skip
    """Check a solver (read from the file or made from a compiled library) against the
    layouts and the file's numeric self-check.

    Raises:
        CacheFileError: Sizes or values differ.
    """
    nx, np_, ng = sizes(solver)
    if nx != x.size or np_ != p.size:
        raise CacheFileError("the solver's sizes do not match the layouts")
    if ng != g.size:
        raise CacheFileError("the solver's constraint count does not match the metadata")
    if not np.allclose(self_check(solver, outputs), check, rtol=CHECK_RTOL, atol=0.0,
                       equal_nan=True):  # fmt: skip
        raise CacheFileError("the numeric self-check failed")


def evict(directory: Path, limit_bytes: float, keep: Path) -> None:
    """Remove the least recently used cache files (solvers, libraries, manifests) of
    ``directory`` while they take more than ``limit_bytes`` (never ``keep``); a cache file
    and its solver file go together, by the cache file's time."""
    files = []
    for entry in directory.glob("*.slipplan-*"):
        if entry.name.endswith(".tmp"):
            continue
        name = entry.name
        if (
            name.endswith(SOLVER_FILE_SUFFIX)
            and entry.with_name(name[: -len(SOLVER_FILE_SUFFIX)]).exists()
        ):
            continue  # counted with its cache file
        try:
            stat = entry.stat()
            side = solver_path(entry)
            size = stat.st_size + (side.stat().st_size if side.exists() else 0)
        except OSError:
            continue
        files.append((stat.st_mtime, size, entry))
    total = sum(size for _, size, _ in files)
    for _, size, entry in sorted(files, key=lambda f: f[0]):
        if total <= limit_bytes:
            break
        if entry == keep:
            continue
        entry.unlink(missing_ok=True)
        solver_path(entry).unlink(missing_ok=True)
        total -= size
