"""The solver cache: memory LRU, the on-disk layer verified on load, reproducible plans."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from slipplan.errors import ParameterError
from slipplan.planner import build_nlp, cache_file, plan
from slipplan.planner.cache import SUFFIX, SolverCache, SolverCacheWarning
from slipplan.planner.structure import solver_key
from slipplan.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
FLAT = ROOT / "problems" / "flat_wood.toml"
#: What differs between two plans of the same problem: how long things took, and from where
#: the solver came.
VOLATILE = ("timings",)


def small(count: int = 2):  # type: ignore[no-untyped-def]
    """flat_wood with ``count`` steps (a quick NLP)."""
    problem = load_problem(FLAT)
    return dataclasses.replace(problem, steps=dataclasses.replace(problem.steps, count=count))


def numbers(result) -> dict:  # type: ignore[no-untyped-def]
    """plan.json's content without its timings and the solver's cache level."""
    data = json.loads(json.dumps(result.to_dict()))
    for key in VOLATILE:
        data.pop(key)
    data["solver"].pop("cache")
    data["solver"].pop("compiled")
    return data


def files(folder: Path) -> list[Path]:
    return sorted(folder.glob("*" + SUFFIX))


@pytest.fixture(scope="module")
def cold() -> dict:
    """The 2-step plan built without any disk layer (today's path)."""
    result = plan(small(), cache=SolverCache(disk=False))
    assert result.solver["cache"] == "disabled"
    return numbers(result)


def test_disk_hit_gives_the_identical_plan(tmp_path: Path, cold: dict) -> None:
    first = plan(small(), cache=SolverCache(directory=tmp_path, disk=True))
    assert first.solver["cache"] == "miss" and first.timings["solver_create_s"] > 0
    assert len(files(tmp_path)) == 1
    fresh = SolverCache(directory=tmp_path, disk=True)  # a new process's cache: empty memory
    again = plan(small(), cache=fresh)
    assert again.solver["cache"] == "disk"
    assert again.timings["solver_create_s"] == 0.0 and again.timings["cache_load_s"] > 0
    assert numbers(first) == cold and numbers(again) == cold
    third = plan(small(), cache=fresh)
    assert third.solver["cache"] == "memory"


def test_plan_json_records_solver_and_options(cold: dict) -> None:
    record = cold["solver"]
    assert record["name"] == "ipopt" and record["warm_start"] is False
    assert record["options"]["ipopt"]["tol"] == small().solver.tol
    assert record["options"]["ipopt"]["linear_solver"] == "mumps"
    import casadi

    assert record["casadi_version"] == casadi.__version__


@pytest.mark.parametrize(
    "damage", ["flip", "truncate", "garbage", "check", "solver_flip", "solver_cut", "solver_gone"]
)
def test_damaged_file_is_rebuilt_with_a_warning_and_the_same_plan(
    tmp_path: Path, cold: dict, damage: str
) -> None:
    plan(small(), cache=SolverCache(directory=tmp_path, disk=True))
    (path,) = files(tmp_path)
    raw = path.read_bytes()
    solver_file = cache_file.solver_path(path)
    solver_raw = solver_file.read_bytes()
    if damage == "solver_flip":  # one byte inside the solver's own file
        i = len(solver_raw) // 2
        solver_file.write_bytes(
            solver_raw[:i] + bytes([solver_raw[i] ^ 0x01]) + solver_raw[i + 1 :]
        )
    elif damage == "solver_cut":
        solver_file.write_bytes(solver_raw[:-100])
    elif damage == "solver_gone":
        solver_file.unlink()
    elif damage == "flip":  # one byte inside the NLP's section
        i = len(raw) - 1000
        path.write_bytes(raw[:i] + bytes([raw[i] ^ 0x01]) + raw[i + 1 :])
    elif damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(os.urandom(5000))
    else:  # a header whose self-check numbers do not match the functions
        magic, header, body = raw.split(b"\n", 2)
        data = json.loads(header)
        data["check"][0] = data["check"][0] * (1 + 1e-6) + 1e-3
        path.write_bytes(magic + b"\n" + json.dumps(data).encode() + b"\n" + body)
    with pytest.warns(SolverCacheWarning, match="unusable"):
        result = plan(small(), cache=SolverCache(directory=tmp_path, disk=True))
    assert result.solver["cache"] == "miss"
    assert numbers(result) == cold
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rewritten file reads back cleanly
        again = plan(small(), cache=SolverCache(directory=tmp_path, disk=True))
    assert again.solver["cache"] == "disk"


def test_foreign_file_is_a_miss(tmp_path: Path) -> None:
    """Another structure's file under this structure's name is not used (and replaced)."""
    other = small(3)
    plan(other, cache=SolverCache(directory=tmp_path, disk=True))
    (foreign,) = files(tmp_path)
    cache = SolverCache(directory=tmp_path, disk=True)
    key = build_nlp(small(), cache=SolverCache(disk=False)).structure.key
    target = cache.path(key, solver_key(small().solver, False))
    assert target is not None and target != foreign
    target.write_bytes(foreign.read_bytes())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = plan(small(), cache=cache)
    assert result.solver["cache"] == "miss"
    assert len(result.footholds) == 2 + 2


def test_disabled_cache_writes_nothing(tmp_path: Path) -> None:
    result = plan(small(), cache=SolverCache(directory=tmp_path, disk=False))
    assert result.solver["cache"] == "disabled"
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_no_cache_option_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from slipplan.cli import main
    from slipplan.planner.cache import set_default_cache

    cache_dir = tmp_path / "cache"
    problem = tmp_path / "two.toml"
    problem.write_text(FLAT.read_text().replace("count = 8", "count = 2"))
    monkeypatch.setenv("SLIPPLAN_CACHE_DIR", str(cache_dir))
    monkeypatch.setenv("SLIPPLAN_CACHE", "on")
    set_default_cache(None)
    try:
        assert main(["plan", str(problem), "-o", str(tmp_path / "out"), "--no-cache"]) == 0
        assert os.environ["SLIPPLAN_CACHE"] == "off"
    finally:
        set_default_cache(None)
    assert not cache_dir.exists()
    record = json.loads((tmp_path / "out" / "plan.json").read_text())["solver"]
    assert record["cache"] == "disabled"


def test_memory_layer_is_bounded_least_recently_used() -> None:
    cache = SolverCache(1, disk=False)
    a = build_nlp(small(1), cache=cache)
    b = build_nlp(small(2), cache=cache)
    assert list(cache.memory) == [b.structure.key]
    assert build_nlp(small(1), cache=cache).cache == "built"
    assert a.structure.key in cache.memory


def test_disk_layer_keeps_its_size_bound(tmp_path: Path) -> None:
    cache = SolverCache(directory=tmp_path, disk=True, max_disk_mb=1e-3)  # smaller than one file
    plan(small(1), cache=cache)
    plan(small(2), cache=cache)
    (kept,) = files(tmp_path)  # the newest only, with its solver file
    key = cache.memory[next(reversed(cache.memory))].key
    assert kept == cache.path(key, solver_key(small(2).solver, False))
    assert sorted(tmp_path.iterdir()) == [kept, cache_file.solver_path(kept)]


@pytest.mark.parametrize("value", [0, -1, 1.5, True])
def test_bad_memory_bound_is_refused(value: object) -> None:
    with pytest.raises(ParameterError, match="max_entries"):
        SolverCache(value)  # type: ignore[arg-type]


_WRITER = """
import sys
from slipplan.planner import plan
from slipplan.planner.cache import SolverCache
from slipplan.problem import load_problem
import dataclasses
problem = load_problem(sys.argv[1])
problem = dataclasses.replace(problem, steps=dataclasses.replace(problem.steps, count=2))
result = plan(problem, cache=SolverCache(directory=sys.argv[2], disk=True))
print(result.solver["cache"])
"""


def test_two_processes_writing_one_key_leave_a_valid_file(tmp_path: Path, cold: dict) -> None:
    env = {**os.environ, "SLIPPLAN_CACHE": "on"}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WRITER, str(FLAT), str(tmp_path)],
            stdout=subprocess.PIPE,
            env=env,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=600)[0].strip() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert set(outs) <= {"miss", "disk"}
    assert len(files(tmp_path)) == 1
    assert not list(tmp_path.glob("*.tmp"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = plan(small(), cache=SolverCache(directory=tmp_path, disk=True))
    assert result.solver["cache"] == "disk" and numbers(result) == cold


_NO_FIGURES = """
import json, sys
from slipplan.cli import main
code = main(["plan", sys.argv[1], "-o", sys.argv[2], "--no-figures"])
heavy = ("matplotlib", "placo", "pinocchio", "mujoco")
print(json.dumps([code, [m for m in heavy if m in sys.modules]]))
"""


def test_cold_and_cached_processes_write_identical_plan_json(tmp_path: Path) -> None:
    """The CLI in two fresh processes, the first with figures, the second from the first's
    disk cache and without (then it imports neither matplotlib nor the robot model's
    libraries)."""
    problem = tmp_path / "two.toml"
    problem.write_text(FLAT.read_text().replace("count = 8", "count = 2"))
    env = {**os.environ, "SLIPPLAN_CACHE": "on", "SLIPPLAN_CACHE_DIR": str(tmp_path / "c")}
    cmd = [sys.executable, "-m", "slipplan", "plan", str(problem), "-o", str(tmp_path / "a")]
    subprocess.run([*cmd, "--figures"], env=env, check=True, capture_output=True, timeout=600)
    cmd = [sys.executable, "-c", _NO_FIGURES, str(problem), str(tmp_path / "b")]
    done = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, timeout=600)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [0, []]
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [
        "plan.json", "side.png", "top.png", "utilisation.png"
    ]  # fmt: skip
    assert [p.name for p in (tmp_path / "b").iterdir()] == ["plan.json"]
    plans = [json.loads((tmp_path / name / "plan.json").read_text()) for name in "ab"]
    assert [p["solver"].pop("cache") for p in plans] == ["miss", "disk"]
    assert [p["solver"].pop("compiled") for p in plans] == [False, False]  # compiling is off
    for p in plans:
        p.pop("timings")
    assert plans[0] == plans[1]


def test_solver_with_other_options_on_a_disk_structure_matches_a_fresh_build(
    tmp_path: Path,
) -> None:
    """A warm re-plan on a structure read from disk (only the cold solver saved) creates its
    warm solver from the saved NLP function: the same numbers as in a process that built it."""
    problem = small()
    gx, gy = problem.goal.position_m
    moved = dataclasses.replace(
        problem, goal=dataclasses.replace(problem.goal, position_m=(gx + 0.01, gy))
    )
    built = SolverCache(disk=False)
    again_built = plan(moved, warm_start=plan(problem, cache=built), cache=built)
    plan(problem, cache=SolverCache(directory=tmp_path, disk=True))  # the cold solver only
    read = SolverCache(directory=tmp_path, disk=True)
    first = plan(problem, cache=read)
    again_read = plan(moved, warm_start=first, cache=read)
    assert first.solver["cache"] == "disk" and again_read.solver["cache"] == "miss"
    assert again_read.solver["warm_start"] is True
    assert numbers(again_read) == numbers(again_built)


def test_cli_prints_a_damaged_cache_warning_on_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from slipplan.cli import main
    from slipplan.planner.cache import set_default_cache

    problem = tmp_path / "two.toml"
    problem.write_text(FLAT.read_text().replace("count = 8", "count = 2"))
    monkeypatch.setenv("SLIPPLAN_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setenv("SLIPPLAN_CACHE", "on")
    set_default_cache(None)
    try:
        args = ["plan", str(problem), "-o", str(tmp_path / "out"), "--no-figures", "--force"]
        assert main(args) == 0
        (path,) = files(tmp_path / "c")
        path.write_bytes(path.read_bytes()[:5000])  # truncated
        set_default_cache(None)  # a new process's cache
        capsys.readouterr()
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            assert main(args) == 0
    finally:
        set_default_cache(None)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("slipplan plan: warning: solver cache file")
    assert "unusable" in lines[0] and "rebuilding" in lines[0]


@pytest.mark.parametrize(
    ("value", "compiles"), [(None, False), ("on", True), ("off", False), ("1", True)]
)
def test_compiling_is_opt_in(monkeypatch, tmp_path, value, compiles):
    """The compile takes minutes once per structure, so a default cache never starts it;
    ``SLIPPLAN_CACHE_COMPILE=on`` asks for it."""
    if value is None:
        monkeypatch.delenv("SLIPPLAN_CACHE_COMPILE", raising=False)
    else:
        monkeypatch.setenv("SLIPPLAN_CACHE_COMPILE", value)
    assert SolverCache(directory=tmp_path, disk=True).compile is compiles


def fastip(problem):  # type: ignore[no-untyped-def]
    return dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, name="fastip"))


def test_fastip_functions_are_read_from_disk_with_the_identical_plan(tmp_path: Path) -> None:
    """fastip's Functions go through the disk layer: written once, read by a new process's
    cache (which then never deserializes the NLP), and the plan is identical to a build's."""
    pytest.importorskip("qdldl")
    built = plan(fastip(small()), cache=SolverCache(disk=False))
    assert built.solver["cache"] == "disabled" and built.timings["solver_create_s"] > 0
    first = plan(fastip(small()), cache=SolverCache(directory=tmp_path, disk=True))
    assert first.solver["cache"] == "miss" and len(files(tmp_path)) == 1
    fresh = SolverCache(directory=tmp_path, disk=True)
    again = plan(fastip(small()), cache=fresh)
    assert again.solver["cache"] == "disk" and again.timings["solver_create_s"] == 0.0
    assert "fallback_ipopt_s" not in again.timings  # fastip itself solved it
    (structure,) = fresh.memory.values()
    assert not isinstance(structure._nlp, type(structure.outputs))  # the NLP was never read
    assert numbers(first) == numbers(built) and numbers(again) == numbers(built)
    # an IPOPT plan of the same structure is another file (its own solver), the same optimum
    ipopt = plan(small(), cache=fresh)
    assert ipopt.solver["cache"] == "miss" and len(files(tmp_path)) == 2
    for a, b in zip(ipopt.footholds, again.footholds, strict=True):
        assert a.position_m == pytest.approx(b.position_m, abs=1e-5)


def test_fastip_file_failing_its_jacobian_hessian_check_is_rebuilt(tmp_path: Path) -> None:
    """The self-check of fastip's Functions covers the Jacobian and the Hessian: a header whose
    last check value (the Hessian's) is off makes the file unusable, and it is rebuilt."""
    pytest.importorskip("qdldl")
    first = plan(fastip(small()), cache=SolverCache(directory=tmp_path, disk=True))
    (path,) = files(tmp_path)
    magic, header, body = path.read_bytes().split(b"\n", 2)
    data = json.loads(header)
    assert data["kind"] == "functions"
    data["check"][-1] = data["check"][-1] * (1 + 1e-6) + 1e-3
    path.write_bytes(magic + b"\n" + json.dumps(data).encode() + b"\n" + body)
    with pytest.warns(SolverCacheWarning, match="self-check"):
        result = plan(fastip(small()), cache=SolverCache(directory=tmp_path, disk=True))
    assert result.solver["cache"] == "miss"
    assert numbers(result) == numbers(first)


def test_fastip_functions_compiled_give_the_identical_plan(tmp_path: Path) -> None:
    """With compiling on, fastip's Functions are compiled into their own library: a new
    process's cache makes them from it (``compiled`` true), without the file's serialized
    Functions, and the plan is the symbolic one bit for bit; a damaged library is removed
    with a warning and the serialized Functions are used."""
    pytest.importorskip("qdldl")
    from slipplan.planner import compiled as comp

    if comp.compiler() is None:
        pytest.skip("no C compiler")
    problem = fastip(small(1))
    built = plan(problem, cache=SolverCache(disk=False))
    first = plan(problem, cache=SolverCache(directory=tmp_path, disk=True, compile=True))
    assert first.solver["cache"] == "miss" and first.timings["cache_compile_s"] > 0
    fresh = SolverCache(directory=tmp_path, disk=True, compile=True)
    again = plan(problem, cache=fresh)
    assert again.solver["cache"] == "disk" and again.solver["compiled"] is True
    (structure,) = fresh.memory.values()
    fg, jh = structure.solvers[("fastip", "functions")]
    assert fg.is_a("External") and jh.is_a("External")
    assert numbers(first) == numbers(built) and numbers(again) == numbers(built)
    copy = tmp_path / "copy"  # damaged in a copy: this process has the library loaded
    copy.mkdir()
    for entry in tmp_path.glob("*.slipplan-*"):
        (copy / entry.name).write_bytes(entry.read_bytes())
    (library,) = copy.glob("*.slipplan-lib.so")
    library.write_bytes(library.read_bytes()[:-64] + bytes(64))
    with pytest.warns(SolverCacheWarning, match="unusable"):
        damaged = plan(problem, cache=SolverCache(directory=copy, disk=True))
    assert damaged.solver["cache"] == "disk" and damaged.solver["compiled"] is False
    assert numbers(damaged) == numbers(built) and not library.exists()


#: How far IPOPT's lean steps (``solve.LEAN_STEPS``) may move a plan where they change its path
#: (footholds and COM in m, forces in N): measured 0.021 mm and 0.024 N on flat_carpet.
LEAN_TOLERANCE_M, LEAN_TOLERANCE_N = 1e-4, 0.1


def test_lean_ipopt_steps_keep_the_plan_within_the_stated_tolerance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """flat_carpet (the shipped problem where IPOPT without its residual check and forced
    refinement step takes another path: 49 iterations instead of 55, measured) ends at the
    plan of IPOPT's full steps within the tolerance the README states."""
    import importlib

    solve_module = importlib.import_module("slipplan.planner.solve")
    assert solve_module.LEAN_STEPS  # the default uses them
    problem = load_problem(ROOT / "problems" / "flat_carpet.toml")
    lean_cache = SolverCache(disk=False)
    lean = plan(problem, cache=lean_cache)
    assert lean.solver["options"]["ipopt"]["fast_step_computation"] == "yes"
    full_cache = SolverCache(disk=False)  # the same structure, no solver yet
    for key, structure in lean_cache.memory.items():
        full_cache.memory[key] = dataclasses.replace(structure, solvers={})
    monkeypatch.setattr(solve_module, "LEAN_STEPS", {})
    full = plan(problem, cache=full_cache)
    assert "fast_step_computation" not in full.solver["options"]["ipopt"]
    assert lean.status == full.status == "Solve_Succeeded"
    pairs = zip(lean.footholds, full.footholds, strict=True)
    feet = [(a.position_m, b.position_m) for a, b in pairs]
    assert max(float(np.max(np.abs(np.subtract(a, b)))) for a, b in feet) < LEAN_TOLERANCE_M
    assert float(np.max(np.abs(lean.com_m - full.com_m))) < LEAN_TOLERANCE_M
    for side in lean.forces_n:
        gap = np.max(np.abs(np.asarray(lean.forces_n[side]) - np.asarray(full.forces_n[side])))
        assert float(gap) < LEAN_TOLERANCE_N
    assert abs(lean.required_mu - full.required_mu) < 1e-4


def test_mumps_working_space_leaves_the_plan_bit_identical(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """MUMPS's working space (``solve.MUMPS_MEM_PERCENT``, IPOPT's default 1000 %) changes
    neither pivots nor iterates: the plan, cold and warm-started, equals IPOPT's default's."""
    import importlib

    solve_module = importlib.import_module("slipplan.planner.solve")
    assert solve_module.MUMPS_MEM_PERCENT < 1000  # the default allocates less than IPOPT's
    problem = load_problem(ROOT / "problems" / "flat_wet.toml")
    goal = dataclasses.replace(problem.goal, position_m=(0.29, 0.0))  # 1 cm nearer: a warm re-solve
    small_cache = SolverCache(disk=False)
    small = plan(problem, cache=small_cache)
    small_warm = plan(dataclasses.replace(problem, goal=goal), warm_start=small, cache=small_cache)
    ipopt_cache = SolverCache(disk=False)  # the same structure, no solver yet
    for key, structure in small_cache.memory.items():
        ipopt_cache.memory[key] = dataclasses.replace(structure, solvers={})
    monkeypatch.setattr(solve_module, "MUMPS_MEM_PERCENT", 1000)
    default = plan(problem, cache=ipopt_cache)
    default_warm = plan(
        dataclasses.replace(problem, goal=goal), warm_start=default, cache=ipopt_cache
    )
    assert small.solver["options"]["ipopt"]["mumps_mem_percent"] < 1000
    assert default.solver["options"]["ipopt"]["mumps_mem_percent"] == 1000
    for a, b in ((small, default), (small_warm, default_warm)):
        assert a.status == b.status == "Solve_Succeeded" and a.iterations == b.iterations
        assert a.solver_state is not None and b.solver_state is not None
        assert np.array_equal(a.solver_state.x, b.solver_state.x)
        assert np.array_equal(a.solver_state.lam_g, b.solver_state.lam_g)
