"""One explicit cache of built NLPs and their solvers: :class:`SolverCache`.

Building the NLP of a structure (:func:`slipplan.planner.build.structure_key`: step count,
knots, contact model, terrain, options) and creating its solver take most of a first plan;
everything else of a problem enters through parameters and bounds, so problems of one
structure share both. A :class:`SolverCache` keeps them at two levels:

* in memory, the ``max_entries`` structures used last (least recently used evicted);
* optionally on disk, one file per (structure, solver options): the layouts, the constraint
  metadata, the ``plan_outputs`` function and the solver itself (casadi's serialization),
  keyed by everything that changes the NLP: the structure key, the solver and its options,
  the casadi and slipplan versions and a fingerprint of the code that builds the NLP
  (:mod:`slipplan.planner.cache_file`). A file is verified when read (identity, lengths,
  CRC-32, a numeric self-check); a corrupt or truncated one is rebuilt with a
  :class:`SolverCacheWarning`, a foreign one is a miss. Files are written atomically; the
  folder is kept under ``max_disk_mb`` by removing the least recently used files.

The folder is ``$SLIPPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/slipplan``, else
``~/.cache/slipplan``. The process default (:func:`default_cache`, used by :func:`plan` and
by batch and atlas workers, which inherit the environment) keeps a disk layer unless
``SLIPPLAN_CACHE=off`` (what ``--no-cache`` sets); ``SLIPPLAN_CACHE_MAX_MB`` bounds it.
Terrains without a value-like ``repr`` are cached in memory only.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi

from slipplan._version import __version__
from slipplan.errors import ParameterError
from slipplan.planner import cache_file
from slipplan.planner.structure import Structure

__all__ = [
    "DEFAULT_MAX_DISK_MB",
    "DEFAULT_MAX_ENTRIES",
    "SolverCache",
    "SolverCacheWarning",
    "cache_directory",
    "default_cache",
    "disable_disk_cache",
    "set_default_cache",
]

#: Structures kept in memory by default (each with its solver: about 50 MB for the 8-step flat
#: problem, so at most a few GB; every shipped problem and its step counts fit).
DEFAULT_MAX_ENTRIES = 32
#: Size bound of the disk layer by default (MB; a solver of the 8-step flat problem is ~45 MB).
DEFAULT_MAX_DISK_MB = 1024.0
SUFFIX = ".slipplan-solver"
#: Sub-packages whose code builds the NLP: any change of theirs changes the disk keys.
_CODE_PACKAGES = ("planner", "terrain", "problem", "model")

_fingerprint: str | None = None


class SolverCacheWarning(UserWarning):
    """A cache file could not be used or written; the solver is built instead."""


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


def _disk_identity(key: tuple, skey: tuple) -> dict[str, str] | None:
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


class SolverCache:
    """Built NLP structures and their solvers, in memory (LRU) and optionally on disk.

    Args:
        max_entries: Structures kept in memory (least recently used evicted), >= 1.
        disk: Whether to read and write the disk layer (default: yes, unless the environment
            says ``SLIPPLAN_CACHE=off``).
        directory: The disk layer's folder (default :func:`cache_directory`).
        max_disk_mb: Size bound of the folder (MB): beyond it the least recently used files
            are removed after a write.

    Raises:
        ParameterError: ``max_entries`` < 1 or ``max_disk_mb`` <= 0.
    """

    def __init__(
        self,
        max_entries: int = DEFAULT_MAX_ENTRIES,
        *,
        disk: bool | None = None,
        directory: str | Path | None = None,
        max_disk_mb: float = DEFAULT_MAX_DISK_MB,
    ) -> None:
        if isinstance(max_entries, bool) or not isinstance(max_entries, int) or max_entries < 1:
            raise ParameterError("max_entries", max_entries, "an integer >= 1")
        if not max_disk_mb > 0:
            raise ParameterError("max_disk_mb", max_disk_mb, "> 0 MB")
        self.max_entries = max_entries
        self.disk = _disk_enabled() if disk is None else bool(disk)
        self.directory = Path(directory) if directory is not None else cache_directory()
        self.max_disk_mb = float(max_disk_mb)
        #: The structures in memory, least recently used first.
        self.memory: OrderedDict[tuple, Structure] = OrderedDict()
        self._from_disk: set[tuple[tuple, tuple]] = set()  # solvers read with their structure
        self._nlp_text: dict[tuple, str] = {}  # serialized NLP functions of disk structures

    def __repr__(self) -> str:
        where = f"disk={str(self.directory)!r}" if self.disk else "disk=False"
        return f"SolverCache({len(self.memory)}/{self.max_entries} in memory, {where})"

    def clear(self) -> None:
        """Forget the structures in memory (the disk layer stays)."""
        self.memory.clear()
        self._from_disk.clear()
        self._nlp_text.clear()

    def path(self, key: tuple, skey: tuple) -> Path | None:
        """The disk file of structure ``key`` with solver ``skey`` (``None``: not disk-able)."""
        identity = _disk_identity(key, skey)
        if identity is None:
            return None
        name = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:32]
        return self.directory / (name + SUFFIX)

    # ------------------------------------------------------------------ structures
    def structure(
        self, key: tuple, build: Callable[[], Structure], skeys: tuple[tuple, ...], schedule: Any
    ) -> tuple[Structure, str, float]:
        """The structure of ``key``: from memory, else from the disk file of the first solver
        key of ``skeys`` that has one, else ``build()``. Returns it, where it came from
        (``"memory"``, ``"disk"``, ``"built"``) and the disk load time (s)."""
        if key in self.memory:
            self.memory.move_to_end(key)
            return self.memory[key], "memory", 0.0
        start = time.perf_counter()
        loaded, skey = None, skeys[0]
        for skey in skeys:
            loaded = self._load(key, skey)
            if loaded is not None:
                break
        if loaded is not None:
            structure = Structure(
                key,
                schedule,
                loaded.x,
                loaded.p,
                loaded.g,
                _nlp_function(loaded.solver),
                loaded.outputs,
                loaded.solver.get_function("nlp_g"),
                0.0,
                {skey: loaded.solver},
                "disk",
            )
            source, load_s = "disk", time.perf_counter() - start
            self._from_disk.add((key, skey))
            self._nlp_text[key] = loaded.nlp_text
        else:
            structure, source, load_s = build(), "built", 0.0
        self._remember(structure)
        return structure, source, load_s

    def _remember(self, structure: Structure) -> None:
        self.memory[structure.key] = structure
        self.memory.move_to_end(structure.key)
        while len(self.memory) > self.max_entries:
            old, _ = self.memory.popitem(last=False)
            self._from_disk = {pair for pair in self._from_disk if pair[0] != old}
            self._nlp_text.pop(old, None)

    # ------------------------------------------------------------------ solvers
    def solver(
        self, structure: Structure, skey: tuple, create: Callable[[], casadi.Function]
    ) -> tuple[casadi.Function, dict[str, Any]]:
        """The solver ``skey`` of ``structure``: in memory, else from disk, else ``create()``
        (then written to disk). Returns it and what happened: ``cache`` (``"memory"``,
        ``"disk"``, ``"miss"`` or ``"disabled"``), ``solver_create_s``, ``cache_load_s`` and
        ``cache_save_s`` (s)."""
        info: dict[str, Any] = {"solver_create_s": 0.0, "cache_load_s": 0.0, "cache_save_s": 0.0}
        if skey in structure.solvers:
            read = (structure.key, skey) in self._from_disk
            self._from_disk.discard((structure.key, skey))
            info["cache"] = "disk" if read else "memory"
            return structure.solvers[skey], info
        start = time.perf_counter()
        loaded = self._load(structure.key, skey)
        if loaded is not None and loaded.solver.size1_in("x0") == structure.x.size:
            structure.solvers[skey] = loaded.solver
            info.update(cache="disk", cache_load_s=time.perf_counter() - start)
            return loaded.solver, info
        start = time.perf_counter()
        if structure.key in self._nlp_text:  # the NLP exactly as built (not the wrapper)
            structure.nlp = casadi.Function.deserialize(self._nlp_text.pop(structure.key))
        solver = create()
        structure.solvers[skey] = solver
        info["solver_create_s"] = time.perf_counter() - start
        path = self.path(structure.key, skey) if self.disk else None
        info["cache"] = "miss" if path is not None else "disabled"
        if path is not None:
            start = time.perf_counter()
            self._save(path, structure, skey, solver)
            info["cache_save_s"] = time.perf_counter() - start
        return solver, info

    # ------------------------------------------------------------------ disk
    def _load(self, key: tuple, skey: tuple) -> cache_file.Loaded | None:
        path = self.path(key, skey) if self.disk else None
        if path is None:
            return None
        identity = _disk_identity(key, skey)
        assert identity is not None  # path is not None
        try:
            loaded = cache_file.read(path, identity)
        except (cache_file.CacheFileError, OSError) as exc:
            warnings.warn(
                f"solver cache file {path} is unusable ({exc}); rebuilding it",
                SolverCacheWarning,
                stacklevel=4,
            )
            return None
        if loaded is not None:
            with contextlib.suppress(OSError):
                os.utime(path)  # most recently used
        return loaded

    def _save(self, path: Path, structure: Structure, skey: tuple, solver: Any) -> None:
        identity = _disk_identity(structure.key, skey)
        assert identity is not None  # path is not None
        try:
            cache_file.write(
                path,
                identity,
                structure.x,
                structure.p,
                structure.g,
                structure.outputs,
                solver,
                structure.nlp,
            )
            self._evict(keep=path)
        except (OSError, RuntimeError) as exc:
            warnings.warn(
                f"cannot write the solver cache file {path} ({exc})",
                SolverCacheWarning,
                stacklevel=4,
            )

    def _evict(self, keep: Path) -> None:
        """Remove the least recently used files beyond :attr:`max_disk_mb` (not ``keep``)."""
        files = []
        for entry in self.directory.glob("*" + SUFFIX):
            try:
                stat = entry.stat()
            except OSError:
                continue
            files.append((stat.st_mtime, stat.st_size, entry))
        total = sum(size for _, size, _ in files)
        limit = self.max_disk_mb * 1e6
        for _, size, entry in sorted(files, key=lambda f: f[0]):
            if total <= limit:
                break
            if entry == keep:
                continue
            entry.unlink(missing_ok=True)
            total -= size


def _nlp_function(solver: casadi.Function) -> casadi.Function:
    """``nlp(x, p) -> (f, g)`` from a loaded solver's own functions: a structure read from
    disk holds it until :meth:`SolverCache.solver` replaces it by the NLP function saved with
    it (solvers created from this wrapper may differ from a fresh build's in the last digits)."""
    f, g = solver.get_function("nlp_f"), solver.get_function("nlp_g")
    x = casadi.MX.sym("x", f.size1_in(0))
    p = casadi.MX.sym("p", f.size1_in(1))
    return casadi.Function("nlp", [x, p], [f(x, p), g(x, p)], ["x", "p"], ["f", "g"])


def _disk_enabled() -> bool:
    """Whether the environment leaves the disk layer on (``SLIPPLAN_CACHE`` not ``off``)."""
    return os.environ.get("SLIPPLAN_CACHE", "").strip().lower() not in ("off", "0", "no", "false")


_default: SolverCache | None = None


def default_cache() -> SolverCache:
    """The process's default cache (created on first use from the environment: a disk layer
    unless ``SLIPPLAN_CACHE=off``, bounded by ``SLIPPLAN_CACHE_MAX_MB``)."""
    global _default
    if _default is None:
        max_mb = os.environ.get("SLIPPLAN_CACHE_MAX_MB")
        try:
            limit = float(max_mb) if max_mb else DEFAULT_MAX_DISK_MB
        except ValueError as exc:
            raise ParameterError("SLIPPLAN_CACHE_MAX_MB", max_mb, "a size in MB > 0") from exc
        _default = SolverCache(max_disk_mb=limit)
    return _default


def set_default_cache(cache: SolverCache | None) -> None:
    """Replace the process's default cache (``None``: recreate it from the environment on
    next use)."""
    global _default
    if cache is not None and not isinstance(cache, SolverCache):
        raise ParameterError("cache", cache, "a SolverCache or None")
    _default = cache


def disable_disk_cache() -> None:
    """Turn the disk layer off for this process and the processes it starts (what
    ``--no-cache`` does): sets ``SLIPPLAN_CACHE=off`` and a memory-only default cache."""
    os.environ["SLIPPLAN_CACHE"] = "off"
    set_default_cache(SolverCache(disk=False))
