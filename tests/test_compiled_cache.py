"""The solver cache's compiled libraries: the same functions and plans as the symbolic
solver, and damaged, foreign or mismatched libraries rebuilt or ignored."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import casadi
import numpy as np
import pytest

from slipplan.planner import build_nlp, plan
from slipplan.planner import compiled as comp
from slipplan.planner.cache import SolverCache, SolverCacheWarning
from slipplan.problem import load_problem

FLAT = Path(__file__).resolve().parents[1] / "problems" / "flat_wood.toml"

pytestmark = pytest.mark.skipif(comp.compiler() is None, reason="no C compiler")


def small(count: int):  # type: ignore[no-untyped-def]
    """flat_wood with ``count`` steps (a quick NLP, compiled in seconds)."""
    problem = load_problem(FLAT)
    return dataclasses.replace(problem, steps=dataclasses.replace(problem.steps, count=count))


def numbers(result) -> dict:  # type: ignore[no-untyped-def]
    """plan.json's content without timings and where the solver came from."""
    data = json.loads(json.dumps(result.to_dict()))
    data.pop("timings")
    for key in ("cache", "compiled"):
        data["solver"].pop(key)
    return data


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """A folder whose cache holds the 1-step problem's solver and compiled library, and the
    plan built without any disk layer (the reference)."""
    folder = tmp_path_factory.mktemp("compiled")
    cold = numbers(plan(small(1), cache=SolverCache(disk=False)))
    first = plan(small(1), cache=SolverCache(directory=folder, disk=True, compile=True))
    assert first.solver["cache"] == "miss" and first.timings["cache_compile_s"] > 0
    assert numbers(first) == cold
    return folder, cold


def _paths(folder: Path) -> tuple[Path, Path]:
    cache = SolverCache(directory=folder, disk=True, compile=True)
    key = build_nlp(small(1), cache=SolverCache(disk=False)).structure.key
    paths = cache.library_paths(key)
    assert paths is not None and all(p.exists() for p in paths)
    return paths


def _copy(folder: Path, target: Path) -> Path:
    target.mkdir()
    for entry in folder.iterdir():
        (target / entry.name).write_bytes(entry.read_bytes())
    return target


def test_a_plan_from_the_library_is_the_fresh_plan(library: tuple[Path, dict]) -> None:
    folder, cold = library
    cache = SolverCache(directory=folder, disk=True, compile=True)
    result = plan(small(1), cache=cache)
    assert result.solver["cache"] == "disk" and result.solver["compiled"] is True
    assert result.timings["solver_create_s"] == 0.0
    assert numbers(result) == cold
    # the control loop's warm re-plan: its solver made from the same library
    gx, gy = small(1).goal.position_m
    moved = dataclasses.replace(
        small(1), goal=dataclasses.replace(small(1).goal, position_m=(gx + 0.01, gy))
    )
    built = SolverCache(disk=False)
    reference = plan(moved, warm_start=plan(small(1), cache=built), cache=built)
    warm = plan(moved, warm_start=result, cache=cache)
    assert warm.solver["compiled"] is True and warm.solver["warm_start"] is True
    assert numbers(warm) == numbers(reference)


def test_compiled_functions_equal_the_symbolic_ones(library: tuple[Path, dict]) -> None:
    folder, _ = library
    built = SolverCache(disk=False)
    nlp = build_nlp(small(1), cache=built)
    solver = casadi.nlpsol("s", "ipopt", nlp.structure.nlp, {"expand": True})
    symbolic = comp.solver_functions(nlp.structure.nlp, solver)
    functions = comp.load_library(_paths(folder)[0])
    rng = np.random.default_rng(3)
    for name in comp.FUNCTIONS:
        sym, lib = symbolic[name], functions[name]
        assert lib.name_in() == sym.name_in() and lib.n_out() == sym.n_out()
        for _ in range(3):
            args = [rng.uniform(-1.0, 1.0, sym.size1_in(i)) for i in range(sym.n_in())]
            for a, b in zip(sym.call(args), lib.call(args), strict=True):
                assert a.sparsity() == b.sparsity()
                va, vb = np.asarray(a.nonzeros()), np.asarray(b.nonzeros())
                assert np.all(np.isfinite(va)) and va.size > 0
                np.testing.assert_array_equal(va, vb)


@pytest.mark.parametrize("damage", ["library", "checksum", "values"])
def test_a_damaged_library_is_removed_and_the_serialized_solver_used(
    library: tuple[Path, dict], tmp_path: Path, damage: str
) -> None:
    folder = _copy(library[0], tmp_path / "c")
    lib, manifest = _paths(folder)
    data = json.loads(manifest.read_text())
    if damage == "library":  # another build's library under this name: its checksum differs
        raw = lib.read_bytes()
        lib.write_bytes(raw[:-64] + bytes(64))
    elif damage == "checksum":
        data["sha256"] = "0" * 64
    else:  # a library whose values are not the symbolic functions'
        data["check"][0] += 1e-3
    manifest.write_text(json.dumps(data))
    with pytest.warns(SolverCacheWarning, match="unusable"):
        result = plan(small(1), cache=SolverCache(directory=folder, disk=True, compile=True))
    assert result.solver["cache"] == "disk" and result.solver["compiled"] is False
    assert numbers(result) == library[1]
    assert not lib.exists() and not manifest.exists()


def test_a_foreign_manifest_is_a_miss(library: tuple[Path, dict], tmp_path: Path) -> None:
    folder = _copy(library[0], tmp_path / "c")
    _, manifest = _paths(folder)
    data = json.loads(manifest.read_text())
    data["identity"]["casadi"] = "0.0.0"
    manifest.write_text(json.dumps(data))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = plan(small(1), cache=SolverCache(directory=folder, disk=True, compile=True))
    assert result.solver["compiled"] is False and numbers(result) == library[1]


def test_without_a_compiler_nothing_is_compiled(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", "no-such-compiler-slipplan")
    assert comp.compiler() is None
    result = plan(small(1), cache=SolverCache(directory=tmp_path, disk=True, compile=True))
    assert result.solver["cache"] == "miss" and result.timings["cache_compile_s"] == 0.0
    assert not list(tmp_path.glob("*.so"))
    again = plan(small(1), cache=SolverCache(directory=tmp_path, disk=True, compile=True))
    assert again.solver["cache"] == "disk" and again.solver["compiled"] is False
