"""Compiled NLP functions of the solver cache (internal): the functions IPOPT evaluates, as C
code built once by the system C compiler into a shared library, and the solver made from it.

Loading a serialized IPOPT solver means casadi rebuilding about 400k SX instructions (1-2 s
for the 8-step flat problem); a solver over the compiled functions is created in about 10 ms.
:func:`compile_library` writes the C code of ``nlp(x, p) -> (f, g)`` and of the solver's own
derivative functions (``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``, taken from a solver
created the usual way, so the compiled graph is exactly the one IPOPT evaluates otherwise) and
compiles it with ``-O0 -ffp-contract=off``: no reordering and no fused multiply-adds, so the
compiled functions round exactly as casadi's virtual machine does (same solution, bit for
bit). :func:`library_solver` hands them to :func:`casadi.nlpsol` (its ``grad_f``, ``jac_g``
and ``hess_lag`` options). :func:`check_values` is the numeric self-check a library must pass
against the symbolic functions before it is used. Without a C compiler (``$CC``, else ``cc``
or ``gcc`` on ``PATH``) nothing is compiled and the serialized solver is used. fastip's two
Functions (:data:`FASTIP_FUNCTIONS`) are compiled the same way into a library of their own.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi
import numpy as np

#: The functions an IPOPT library holds: the NLP, and the solver's derivatives of it.
FUNCTIONS = ("nlp", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
#: The functions a fastip library holds (:func:`slipplan.planner.kkt.functions`).
FASTIP_FUNCTIONS = ("fastip_fg", "fastip_jh")
#: Compiler flags: unoptimised (a 400k-instruction function takes minutes and GBs at -O1),
#: without contraction into fused multiply-adds (the virtual machine's rounding).
CFLAGS = ("-O0", "-fPIC", "-shared", "-ffp-contract=off")
#: Longest compile allowed by default (s); beyond it the serialized solver is used.
COMPILE_TIMEOUT_S = 900.0


class CompileError(Exception):
    """The library could not be generated or compiled (the serialized solver is used)."""


def compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc`` or ``gcc`` on ``PATH`` (``None``: none)."""
    env = os.environ.get("CC", "").strip()
    if env:
        return shutil.which(env)
    return shutil.which("cc") or shutil.which("gcc")


def solver_functions(nlp: casadi.Function, solver: casadi.Function) -> dict[str, Any]:
    """The functions of :data:`FUNCTIONS`: ``nlp`` itself and ``solver``'s derivatives."""
    functions = {"nlp": nlp}
    for name in FUNCTIONS[1:]:
        functions[name] = solver.get_function(name)
    return functions


def compile_library(
    functions: dict[str, Any], target: Path, timeout_s: float = COMPILE_TIMEOUT_S
) -> float:
    """Generate and compile ``functions`` into the shared library ``target`` (written beside
    it under a temporary name, then renamed over it). Returns the compile time (s).

    Raises:
        CompileError: No compiler, code generation failed, the compiler failed or timed out.
    """
    cc = compiler()
    if cc is None:
        raise CompileError("no C compiler ($CC, cc or gcc)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".slipplan-cc-", dir=target.parent) as tmp:
        source = Path(tmp) / "slipplan_nlp.c"
        try:
            generator = casadi.CodeGenerator(source.name, {"with_header": False})
            for name in functions:
                generator.add(functions[name])
            generator.generate(tmp + os.sep)
        except RuntimeError as exc:
            raise CompileError(f"code generation failed ({exc})") from exc
        built = Path(tmp) / "slipplan_nlp.so"
        start = time.perf_counter()
        try:
            run = subprocess.run(
                [cc, *CFLAGS, str(source), "-o", str(built), "-lm"],
                capture_output=True,
                timeout=timeout_s,
                check=False,
            )
        except subprocess.TimeoutExpired as exc:
            raise CompileError(f"the compiler took longer than {timeout_s:g} s") from exc
        except OSError as exc:
            raise CompileError(f"cannot run {cc} ({exc})") from exc
        if run.returncode != 0:
            last = run.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["?"]
            raise CompileError(f"{cc} exited {run.returncode}: {last[0]}")
        os.replace(built, target)
        return time.perf_counter() - start


def load_library(path: Path, names: tuple[str, ...] = FUNCTIONS) -> dict[str, Any]:
    """The functions ``names`` (IPOPT's :data:`FUNCTIONS` by default) from the library at
    ``path``.

    Raises:
        CompileError: The library cannot be loaded or lacks a function.
    """
    try:
        return {name: casadi.external(name, str(path)) for name in names}
    except RuntimeError as exc:
        raise CompileError(f"cannot load {path.name} ({str(exc).splitlines()[-1]})") from exc


def library_solver(name: str, functions: dict[str, Any], options: dict[str, Any]) -> Any:
    """IPOPT over the compiled ``functions`` with the nlpsol ``options`` of the usual solver
    (without ``expand``: compiled functions have no graph to expand)."""
    opts = {k: v for k, v in options.items() if k != "expand"}
    opts.update(
        grad_f=functions["nlp_grad_f"],
        jac_g=functions["nlp_jac_g"],
        hess_lag=functions["nlp_hess_l"],
    )
    return casadi.nlpsol(name, "ipopt", functions["nlp"], opts)


def check_values(functions: dict[str, Any]) -> list[float]:
    """Weighted sums of every output of every function of ``functions`` (IPOPT's
    :data:`FUNCTIONS` or fastip's :data:`FASTIP_FUNCTIONS`) at a fixed test point
    (dimensionless; equal for the symbolic and the compiled functions). Every function takes
    ``(x, p)``, then the constraints' multipliers, after an objective factor of 1 when it
    takes four inputs (``nlp_hess_l``)."""
    first = next(iter(functions.values()))
    x = 0.5 + 0.1 * np.sin(np.arange(first.size1_in(0)))
    p = 0.5 + 0.1 * np.cos(np.arange(first.size1_in(1)))
    values: list[float] = []
    for fn in functions.values():
        n_in = fn.n_in()
        lam = 0.3 + 0.1 * np.sin(0.5 * np.arange(fn.size1_in(n_in - 1)))
        args = [x, p, *([1.0] if n_in == 4 else []), *([lam] if n_in >= 3 else [])]
        for out in fn.call(args):
            arr = np.asarray(casadi.DM(out).nonzeros(), dtype=float)
            values.append(float(arr @ np.cos(0.3 * np.arange(arr.size))))
    return values


#: Relative tolerance of the compiled-vs-symbolic check (the same operations, same rounding).
CHECK_RTOL = 1e-9


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_library(
    functions: dict[str, Any],
    library: Path,
    manifest: Path,
    identity: Any,
    timeout_s: float = COMPILE_TIMEOUT_S,
) -> dict[str, Any]:
    """Compile ``functions`` into ``library``, check the compiled functions against them and
    write the ``manifest`` (identity, SHA-256 of the library, the symbolic check values).
    Returns the compiled functions.

    Raises:
        CompileError: Compiling failed, or the compiled values differ (nothing is kept).
    """
    try:
        compile_library(functions, library, timeout_s)
        check = check_values(functions)
        built = load_library(library, tuple(functions))
        if not np.allclose(check_values(built), check, rtol=CHECK_RTOL, atol=0.0):
            raise CompileError("the compiled values differ from the symbolic ones")
        data = {"identity": identity, "sha256": _sha256(library), "check": check}
        tmp = manifest.with_name(f"{manifest.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data))
        os.replace(tmp, manifest)
    except (OSError, CompileError) as exc:
        library.unlink(missing_ok=True)
        raise CompileError(str(exc)) from exc
    return built


def read_library(
    library: Path, manifest: Path, identity: Any, names: tuple[str, ...] = FUNCTIONS
) -> dict[str, Any] | None:
    """The compiled functions ``names`` in ``library`` when its ``manifest`` was written for
    ``identity``, its SHA-256 matches and its values match the manifest's; ``None`` when there
    is no library or it was built for another identity (a miss).

    Raises:
        CompileError: A library that fails a check (both files are removed).
    """
    if not manifest.exists() or not library.exists():
        return None
    try:
        data = json.loads(manifest.read_text())
        if data.get("identity") != identity:
            return None
        if _sha256(library) != data["sha256"]:
            raise CompileError("its SHA-256 does not match the manifest")
        functions = load_library(library, names)
        if not np.allclose(check_values(functions), data["check"], rtol=CHECK_RTOL, atol=0.0):
            raise CompileError("its values differ from the symbolic functions'")
    except (OSError, ValueError, KeyError, TypeError, CompileError) as exc:
        library.unlink(missing_ok=True)
        manifest.unlink(missing_ok=True)
        raise CompileError(str(exc)) from exc
    for entry in (library, manifest):
        with contextlib.suppress(OSError):
            os.utime(entry)
    return functions
