"""One explicit cache of built NLPs and their solvers: :class:`SolverCache`.

Building the NLP of a structure (:func:`slipplan.planner.build.structure_key`) and creating
its solver take most of a first plan; problems of one structure share both. A
:class:`SolverCache` keeps them in memory (the ``max_entries`` used last) and optionally on
disk: one file per (structure, solver options) with the layouts, the constraint metadata,
``plan_outputs`` and the serialized solver (or fastip's Functions) in a file of its own beside
it (:mod:`slipplan.planner.cache_file`), keyed by the structure, the solver options, the casadi
and slipplan versions and a fingerprint of the code that builds the NLP; and, with a C
compiler, one compiled library of the IPOPT functions (and one of fastip's) per structure
(:mod:`slipplan.planner.compiled`), from which a solver is made in milliseconds.
Everything is verified when read (identity, lengths, checksums, numeric self-checks): a
corrupt file is rebuilt with a :class:`SolverCacheWarning`, a foreign one is a miss. Files are
written atomically; the folder is kept under ``max_disk_mb`` (least recently used go first).

The folder is ``$SLIPPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/slipplan``, else
``~/.cache/slipplan``. The process default (:func:`default_cache`, used by :func:`plan` and
by batch and atlas workers, which inherit the environment) keeps a disk layer unless
``SLIPPLAN_CACHE=off`` (what ``--no-cache`` sets) and compiles only when
``SLIPPLAN_CACHE_COMPILE=on`` (the compile takes minutes, once per structure);
``SLIPPLAN_CACHE_MAX_MB`` bounds it. Terrains without a value-like ``repr``: memory only.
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

from slipplan.errors import ParameterError
from slipplan.planner import cache_file, compiled
from slipplan.planner.cache_file import cache_directory
from slipplan.planner.structure import FASTIP_FUNCTIONS_KEY, Structure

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
#: The compiled library of a structure and its manifest (identity, SHA-256, check values).
LIBRARY_SUFFIX, MANIFEST_SUFFIX = ".slipplan-lib.so", ".slipplan-lib.json"


class SolverCacheWarning(UserWarning):
    """A cache file could not be used or written; the solver is built instead."""


class SolverCache:
    """Built NLP structures and their solvers, in memory (LRU) and optionally on disk.

    Args:
        max_entries: Structures kept in memory (least recently used evicted), >= 1.
        disk: Whether to read and write the disk layer (default: yes, unless the environment
            says ``SLIPPLAN_CACHE=off``).
        directory: The disk layer's folder (default :func:`cache_directory`).
        max_disk_mb: Size bound of the folder (MB): beyond it the least recently used files
            are removed after a write.
        compile: Whether a created IPOPT solver's functions are also compiled into a shared
            library on disk (:mod:`slipplan.planner.compiled`; default: no, unless the
            environment says ``SLIPPLAN_CACHE_COMPILE=on`` and a C compiler is found).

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
        compile: bool | None = None,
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
        self.compile = _compile_enabled() if compile is None else bool(compile)
        self.compile_timeout_s = compiled.COMPILE_TIMEOUT_S
        self._libraries: dict[tuple, dict[str, Any]] = {}  # compiled functions by structure
        self._compiled: set[tuple[tuple, tuple]] = set()  # solvers made from a library

    def __repr__(self) -> str:
        where = f"disk={str(self.directory)!r}" if self.disk else "disk=False"
        return f"SolverCache({len(self.memory)}/{self.max_entries} in memory, {where})"

    def clear(self) -> None:
        """Forget the structures in memory (the disk layer stays)."""
        for held in (self.memory, self._from_disk, self._libraries, self._compiled):
            held.clear()

    def path(self, key: tuple, skey: tuple) -> Path | None:
        """The disk file of structure ``key`` with solver ``skey`` (``None``: not disk-able)."""
        identity = cache_file.disk_identity(key, skey)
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
        (``"memory"``, ``"disk"``, ``"built"``) and the disk load time (s). With a compiled
        library of the structure (:mod:`slipplan.planner.compiled`) the file's serialized
        solver is skipped: :meth:`solver` makes it from the library."""
        if key in self.memory:
            self.memory.move_to_end(key)
            return self.memory[key], "memory", 0.0
        start = time.perf_counter()
        kind = "fastip" if skeys[0] == FASTIP_FUNCTIONS_KEY else "ipopt"
        library = self._library(key, kind)
        loaded, skey = None, skeys[0]
        for skey in skeys:
            loaded = self._load(key, skey, solver=library is None)
            if loaded is not None:
                break
        if loaded is not None:
            text = loaded.nlp_text
            solvers: dict[tuple, Any] = {}
            if library is not None and kind == "fastip":  # fastip's Functions, compiled
                made = tuple(library[name] for name in compiled.FASTIP_FUNCTIONS)
                g_function = cache_file.constraint_function(made)
                solvers = {skey: made}
                self._from_disk.add((key, skey))
                self._compiled.add((key, skey))
            elif library is not None:
                x = casadi.MX.sym("x", library["nlp"].size1_in(0))
                p = casadi.MX.sym("p", library["nlp"].size1_in(1))
                g_function = casadi.Function(
                    "constraints", [x, p], [library["nlp"](x, p)[1]], ["x", "p"], ["g"]
                )
                self._libraries[key] = library
            else:
                assert loaded.solver is not None  # read with its solver
                g_function = cache_file.constraint_function(loaded.solver)
                solvers = {skey: loaded.solver}
                self._from_disk.add((key, skey))
            structure = Structure(
                key,
                schedule,
                loaded.x,
                loaded.p,
                loaded.g,
                lambda: casadi.Function.deserialize(text),  # the NLP exactly as built
                loaded.outputs,
                g_function,
                0.0,
                solvers,
                "disk",
            )
            source, load_s = "disk", time.perf_counter() - start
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
            self._libraries.pop(old, None)

    # ------------------------------------------------------------------ solvers
    def solver(
        self,
        structure: Structure,
        skey: tuple,
        create: Callable[[], cache_file.Solver],
        options: dict[str, Any] | None = None,
    ) -> tuple[cache_file.Solver, dict[str, Any]]:
        """The solver ``skey`` of ``structure`` (an nlpsol Function, or fastip's Functions):
        in memory, else from the structure's compiled library (IPOPT with the nlpsol
        ``options``), else from disk, else ``create()`` (then written to disk and, for IPOPT
        with ``options``, compiled). Returns it and what
        happened: ``cache`` (``"memory"``, ``"disk"``, ``"miss"`` or ``"disabled"``),
        ``compiled`` (whether it evaluates the compiled library), ``solver_create_s``,
        ``cache_load_s``, ``cache_save_s`` and ``cache_compile_s`` (s)."""
        timers = ("solver_create_s", "cache_load_s", "cache_save_s", "cache_compile_s")
        info: dict[str, Any] = dict.fromkeys(timers, 0.0)
        ipopt = options is not None and skey[0] == "ipopt"
        compiles = self.compile and (ipopt or skey == FASTIP_FUNCTIONS_KEY)
        if skey in structure.solvers:
            read = (structure.key, skey) in self._from_disk
            self._from_disk.discard((structure.key, skey))
            info["cache"] = "disk" if read else "memory"
            info["compiled"] = (structure.key, skey) in self._compiled
            return structure.solvers[skey], info
        start = time.perf_counter()
        library = self._libraries.get(structure.key) if ipopt else None
        if library is not None and options is not None:
            solver = compiled.library_solver("slipplan_ipopt", library, options)
            structure.solvers[skey] = solver
            self._compiled.add((structure.key, skey))
            info.update(cache="disk", compiled=True, cache_load_s=time.perf_counter() - start)
            return solver, info
        loaded = self._load(structure.key, skey)
        if loaded is not None and loaded.solver is not None:
            structure.solvers[skey] = loaded.solver
            info.update(cache="disk", compiled=False, cache_load_s=time.perf_counter() - start)
            return loaded.solver, info
        start = time.perf_counter()
        solver = create()
        structure.solvers[skey] = solver
        info["solver_create_s"] = time.perf_counter() - start
        path = self.path(structure.key, skey) if self.disk else None
        info["cache"] = "miss" if path is not None else "disabled"
        info["compiled"] = False
        if path is not None:
            start = time.perf_counter()
            self._save(path, structure, skey, solver)
            info["cache_save_s"] = time.perf_counter() - start
            if compiles and structure.key not in self._libraries:
                info["cache_compile_s"] = self._compile(structure, solver)
        return solver, info

    # ------------------------------------------------------------------ compiled libraries
    def library_paths(self, key: tuple, kind: str = "ipopt") -> tuple[Path, Path] | None:
        """The compiled library of structure ``key`` (``kind`` ``"ipopt"``: IPOPT's functions,
        ``"fastip"``: fastip's) and its manifest (``None``: not disk-able)."""
        identity = cache_file.library_identity(key, kind)
        if identity is None:
            return None
        name = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:32]
        return self.directory / (name + LIBRARY_SUFFIX), self.directory / (name + MANIFEST_SUFFIX)

    def _library(self, key: tuple, kind: str = "ipopt") -> dict[str, Any] | None:
        """The verified compiled functions of structure ``key``, or ``None`` (none, or one
        that fails its checks: then removed with a :class:`SolverCacheWarning`)."""
        paths = self.library_paths(key, kind) if self.disk else None
        if paths is None:
            return None
        names = compiled.FASTIP_FUNCTIONS if kind == "fastip" else compiled.FUNCTIONS
        try:
            return compiled.read_library(*paths, cache_file.library_identity(key, kind), names)
        except compiled.CompileError as exc:
            _warn(f"compiled solver library {paths[0]} is unusable ({exc}); removed")
            return None

    def _compile(self, structure: Structure, solver: cache_file.Solver) -> float:
        """Compile ``structure``'s functions next to its cache file (IPOPT's, or fastip's
        ``solver`` Functions); returns the time (s)."""
        kind = "fastip" if isinstance(solver, tuple) else "ipopt"
        paths = self.library_paths(structure.key, kind)
        if paths is None or compiled.compiler() is None:
            return 0.0
        start = time.perf_counter()
        if isinstance(solver, tuple):
            functions = dict(zip(compiled.FASTIP_FUNCTIONS, solver, strict=True))
        else:
            functions = compiled.solver_functions(structure.nlp, solver)
        identity = cache_file.library_identity(structure.key, kind)
        try:
            built = compiled.write_library(functions, *paths, identity, self.compile_timeout_s)
        except compiled.CompileError as exc:
            _warn(f"cannot compile the solver library {paths[0]} ({exc}); using the "
                  "serialized solver")  # fmt: skip
        else:
            if kind == "ipopt":
                self._libraries[structure.key] = built
        return time.perf_counter() - start

    # ------------------------------------------------------------------ disk
    def _load(self, key: tuple, skey: tuple, solver: bool = True) -> cache_file.Loaded | None:
        path = self.path(key, skey) if self.disk else None
        if path is None:
            return None
        identity = cache_file.disk_identity(key, skey)
        assert identity is not None  # path is not None
        try:
            loaded = cache_file.read(path, identity, solver=solver)
        except (cache_file.CacheFileError, OSError) as exc:
            _warn(f"solver cache file {path} is unusable ({exc}); rebuilding it")
            with contextlib.suppress(OSError):
                path.unlink()  # read once: the rebuild writes it anew
            with contextlib.suppress(OSError):
                cache_file.solver_path(path).unlink()
            return None
        if loaded is not None:
            with contextlib.suppress(OSError):
                os.utime(path)  # most recently used
        return loaded

    def _save(self, path: Path, structure: Structure, skey: tuple, solver: Any) -> None:
        identity = cache_file.disk_identity(structure.key, skey)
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
            cache_file.evict(self.directory, self.max_disk_mb * 1e6, keep=path)
        except (OSError, RuntimeError) as exc:
            _warn(f"cannot write the solver cache file {path} ({exc})")


def _warn(message: str) -> None:
    """One :class:`SolverCacheWarning` (shown by the CLI as one line)."""
    warnings.warn(message, SolverCacheWarning, stacklevel=5)


def _compile_enabled() -> bool:
    """Whether the environment opts in to compiling (``SLIPPLAN_CACHE_COMPILE=on``)."""
    value = os.environ.get("SLIPPLAN_CACHE_COMPILE", "").strip().lower()
    return value in ("on", "1", "yes", "true")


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
