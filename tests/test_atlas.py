"""The atlas's parts that need no solve: spec files, values applied to problems, required mu,
the best-gait choice, the lookup and the command line's bad-input paths."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.atlas import (
    AtlasJob,
    JobRow,
    apply_atlas_overrides,
    best_row,
    load_atlas_spec,
    lookup,
    required_mu,
)
from slipplan.batch import Outcome
from slipplan.cli import main
from slipplan.errors import NoSafeStep, ParameterError, ProblemFileError
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def write_spec(folder: Path, text: str, base: str = "flat_wood.toml") -> Path:
    path = folder / "spec.toml"
    path.write_text(f'base = "{(PROBLEMS / base).as_posix()}"\n{text}', encoding="utf-8")
    return path


# ----------------------------------------------------------------- spec files
def test_spec_jobs_are_the_product_of_cells_and_candidates_in_key_order(tmp_path):
    spec = load_atlas_spec(
        write_spec(
            tmp_path,
            "criterion = 'fastest'\nslope_deg = [0.0, -5]\nmu = [0.5, 0.25]\n"
            "step_length_m = [0.04, 0.08]\nsteps = [4]\n",
        )
    )
    assert spec.criterion == "fastest"
    assert spec.cells() == [
        {"mu": 0.5, "slope_deg": 0.0},
        {"mu": 0.5, "slope_deg": -5.0},
        {"mu": 0.25, "slope_deg": 0.0},
        {"mu": 0.25, "slope_deg": -5.0},
    ]
    jobs = spec.jobs()
    assert len(jobs) == 4 * 2
    assert [j.name for j in jobs[:3]] == [
        "mu0.50_slope+0_steps4_len0.040",
        "mu0.50_slope+0_steps4_len0.080",
        "mu0.50_slope-5_steps4_len0.040",
    ]
    assert dict(jobs[2].cell) == {"mu": 0.5, "slope_deg": -5.0}
    assert dict(jobs[2].overrides) == {
        "mu": 0.5,
        "slope_deg": -5.0,
        "steps": 4,
        "step_length_m": 0.04,
    }


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("mu = [0.5]\ncolour = [1]\n", "colour"),
        ("mu = [0.5]\ncriterion = 'safest'\n", "criterion"),
        ("slope_deg = [0.0]\n", "mu"),
        ("mu = [0.5, 0.50]\n", "mu"),
        ("mu = [0.5]\nslope_deg = [0.0]\nstair_height_m = [0.02]\n", "stair_height_m"),
        ("mu = [0.5]\nsteps = [0]\n", "steps[0]"),
        ("mu = [0.5]\nstep_length_m = [0.5]\n", "step_length_m[0]"),
        ("mu = []\n", "mu"),
        ("mu = [0.5]\ndiagnose = 'yes'\n", "diagnose"),
    ],
)
def test_bad_specs_name_the_key(tmp_path, text, key):
    with pytest.raises(ProblemFileError) as info:
        load_atlas_spec(write_spec(tmp_path, text))
    assert info.value.key == key


def test_atlas_jobs_skip_the_infeasibility_diagnosis_unless_the_spec_asks(tmp_path):
    """The base problem diagnoses by default; an atlas job's problem does not, unless the spec
    says ``diagnose = true`` (no atlas column uses the diagnosis' blocks)."""
    assert load_problem(PROBLEMS / "flat_wood.toml").solver.diagnose is True
    (job,) = load_atlas_spec(write_spec(tmp_path, "mu = [0.5]\n")).jobs()
    assert job.load().solver.diagnose is False
    (job,) = load_atlas_spec(write_spec(tmp_path, "mu = [0.5]\ndiagnose = true\n")).jobs()
    assert job.load().solver.diagnose is True and job.load().friction.default_mu == 0.5


def test_the_atlas_plans_its_jobs_problems_read_back_from_their_own_files(tmp_path):
    """What the driver ships to the workers is each job's problem read back from the text of
    its folder's problem.toml: the spec's values, ``diagnose`` as the spec says, the source
    the file's place in the job folder."""
    from slipplan.atlas.runner import _load_all

    spec = "mu = [0.4]\nslope_deg = [-5.0]\nstep_length_m = [0.05]\nsteps = [3]\n"
    (job,) = load_atlas_spec(write_spec(tmp_path, spec)).jobs()
    out = tmp_path / "out"
    ((problem, text),) = _load_all([job], out).values()
    assert problem.source == (out / "jobs" / job.name / "problem.toml").resolve()
    assert problem.solver.diagnose is False  # the spec's default, not the base's true
    assert problem.friction.default_mu == 0.4 and problem.limits.length_max_m == 0.05
    assert problem.terrain.height(0.3, 0.0) == pytest.approx(-0.3 * math.tan(math.radians(5)))
    assert 'name = "flat_wood (' in text and "diagnose = false" in text


def test_a_spec_without_a_base_file_is_refused(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text('base = "nowhere.toml"\nmu = [0.5]\n', encoding="utf-8")
    with pytest.raises(ProblemFileError, match="no such problem file"):
        load_atlas_spec(path)


# ------------------------------------------------------ values on a problem
def test_step_length_sets_the_limit_and_the_goal_where_the_longest_walk_ends():
    base = load_problem(PROBLEMS / "flat_wood.toml")
    problem = apply_atlas_overrides(base, {"steps": 5, "step_length_m": 0.07})
    assert problem.limits.length_max_m == 0.07
    assert problem.steps.count == 5
    # start midpoint (0, 0), walking along +x: four steps 0.07 m ahead of the other foot put
    # the feet at 0.07, 0.14, 0.21, 0.28 m and the fifth closes beside the fourth, so the
    # feet's midpoint ends 4 x 0.07 m ahead
    assert problem.goal.position_m == pytest.approx((0.28, 0.0))
    # on treads the last step may land a step ahead of the other foot (final_stance): the
    # midpoint ends half a step further, from the stairs' start midpoint (-0.16, 0)
    stairs = load_problem(PROBLEMS / "stairs_2cm.toml")
    problem = apply_atlas_overrides(stairs, {"steps": 4, "step_length_m": 0.06})
    assert problem.goal.position_m == pytest.approx((-0.16 + 3.5 * 0.06, 0.0))
    assert base.limits.length_max_m == 0.08  # the base is unchanged


def test_timing_values_replace_the_phases_and_widen_free_bounds():
    base = load_problem(PROBLEMS / "flat_wood.toml")
    free = dataclasses.replace(base, timing=dataclasses.replace(base.timing, free=True))
    problem = apply_atlas_overrides(free, {"single_support_s": 1.5, "double_support_s": 0.05})
    assert problem.timing.single_support_s == 1.5
    assert problem.timing.single_support_max_s == 1.5
    assert problem.timing.double_support_s == 0.05
    assert problem.timing.double_support_min_s == 0.05


def test_stair_height_replaces_every_riser_of_a_steps_base():
    base = load_problem(PROBLEMS / "stairs_2cm.toml")
    problem = apply_atlas_overrides(base, {"stair_height_m": 0.03, "mu": 0.6})
    assert problem.terrain.heights_m.tolist() == pytest.approx([0.0, 0.03, 0.06])
    assert problem.terrain.edges_x_m.tolist() == base.terrain.edges_x_m.tolist()
    assert problem.friction.default_mu == 0.6
    assert dict(problem.terrain_spec.parameters)["heights_m"] == pytest.approx([0.0, 0.03, 0.06])
    with pytest.raises(ParameterError, match="steps terrain"):
        apply_atlas_overrides(load_problem(PROBLEMS / "flat_wood.toml"), {"stair_height_m": 0.02})


# --------------------------------------------------------------- required mu
def _fake_plan(normal, forces, t_start=0.0, t_end=1.0):
    times = np.linspace(0.0, 1.0, len(forces))
    foothold = SimpleNamespace(side="left", normal=tuple(normal), t_start_s=t_start, t_end_s=t_end)
    zeros = np.zeros((len(forces), 3))
    return SimpleNamespace(
        times_s=times, footholds=(foothold,), forces_n={"left": np.asarray(forces), "right": zeros}
    )


@settings(max_examples=60, deadline=None)
@given(
    tilt=st.floats(0.0, 1.2),
    heading=st.floats(-math.pi, math.pi),
    ratios=st.lists(st.floats(0.0, 2.0), min_size=2, max_size=8),
    loads=st.lists(st.floats(1.0, 50.0), min_size=8, max_size=8),
)
def test_required_mu_is_the_largest_tangential_over_normal_ratio(tilt, heading, ratios, loads):
    normal = np.array([math.sin(tilt) * math.cos(heading), math.sin(tilt) * math.sin(heading),
                       math.cos(tilt)])  # fmt: skip
    tangent = np.cross(normal, [0.3, -0.5, 0.8])
    tangent /= np.linalg.norm(tangent)
    forces = [f_n * (normal + r * tangent) for r, f_n in zip(ratios, loads, strict=False)]
    forces.append(np.zeros(3))  # the last knot: lift-off, outside [t_start, t_end)
    plan = _fake_plan(normal, forces)
    assert required_mu(plan) == pytest.approx(max(ratios), rel=1e-9, abs=1e-12)


def test_required_mu_skips_unloaded_knots_and_knots_out_of_contact():
    normal = (0.0, 0.0, 1.0)
    forces = [[1.0, 0.0, 10.0], [1e-6, 0.0, 1e-7], [5.0, 0.0, 10.0], [0.0, 0.0, 0.0]]
    # knot 1 carries 1e-7 N (< 1e-4 of 10 N): not loaded; knot 2 (t = 2/3) is after t_end
    plan = _fake_plan(normal, forces, t_end=0.5)
    assert required_mu(plan) == pytest.approx(0.1)
    assert math.isnan(required_mu(_fake_plan(normal, [[0, 0, 0], [0, 0, 0]])))


# ---------------------------------------------------------- best gait, lookup
def _row(name, outcome=Outcome.VERIFIED, step=0.05, speed=0.1, margin=0.2, mu=0.5):
    metrics = {"longest_step_m": step, "speed_mps": speed, "friction_margin": margin}
    job = AtlasJob(name, PROBLEMS / "flat_wood.toml", {"mu": mu}, (("mu", mu),))
    return JobRow(job.name, dict(job.overrides), dict(job.cell), outcome, metrics=metrics)


def test_best_row_maximises_the_criterion_among_verified_jobs_with_margin_ties():
    rows = [
        _row("a", step=0.06, speed=0.10, margin=0.1),
        _row("b", outcome=Outcome.SLIPPED, step=0.09, speed=0.30, margin=0.9),
        _row("c", step=0.08, speed=0.05, margin=0.2),
        _row("d", step=0.08 + 1e-9, speed=0.12, margin=0.3),  # a tie with c, larger margin
        _row("e", outcome=Outcome.INFEASIBLE, step=math.nan, speed=math.nan, margin=math.nan),
    ]
    assert best_row(rows, "longest_step").name == "d"
    assert best_row(rows, "fastest").name == "d"
    assert best_row(rows, "largest_margin").name == "d"
    assert best_row(rows[:3], "fastest").name == "a"
    assert best_row(rows[1:2], "longest_step") is None


def _cells():
    def cell(mu, slope, step, best=True):
        return {"mu": mu, "slope_deg": slope, "criterion": "longest_step",
                "best_job": f"mu{mu}_s{slope}" if best else "", "longest_step_m": step}  # fmt: skip

    return [cell(0.3, 0.0, 0.04), cell(0.6, 0.0, 0.08), cell(0.9, 0.0, 0.07),
            cell(0.3, 10.0, 0.0, best=False), cell(0.6, 10.0, 0.05)]  # fmt: skip


def test_lookup_takes_the_best_cell_whose_mu_is_not_above_the_surface_mu():
    assert lookup(_cells(), 0.45)["best_job"] == "mu0.3_s0.0"
    assert lookup(_cells(), 0.6)["best_job"] == "mu0.6_s0.0"
    assert lookup(_cells(), 5.0)["best_job"] == "mu0.6_s0.0"  # longer than mu 0.9's
    assert lookup(_cells(), 0.7, slope_deg=10)["best_job"] == "mu0.6_s10.0"
    with pytest.raises(NoSafeStep):
        lookup(_cells(), 0.4, slope_deg=10)
    with pytest.raises(ParameterError, match="atlas's values"):
        lookup(_cells(), 0.5, slope_deg=5)
    with pytest.raises(ParameterError, match="smallest mu"):
        lookup(_cells(), 0.2)


# ---------------------------------------------------------------- the CLI
def test_cli_bad_spec_is_one_line_and_exit_2(tmp_path, capsys):
    spec = write_spec(tmp_path, "mu = [0.5]\nsteps = [-1]\n")
    assert main(["atlas", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "steps[0]" in err[0]
    assert not (tmp_path / "out").exists()


def test_cli_dask_without_scheduler_and_missing_extra(tmp_path, capsys, monkeypatch):
    spec = write_spec(tmp_path, "mu = [0.5]\nsteps = [2]\n")
    assert main(["atlas", str(spec), "-o", str(tmp_path / "o"), "--engine", "dask"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if not installed
    assert main(["atlas", str(spec), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'slipplan[atlas]'" in err[0]


def test_max_step_reads_an_atlas_table(tmp_path, capsys):
    import pyarrow
    import pyarrow.parquet

    rows = _cells()
    for r in rows:
        r.update(required_mu=0.2, friction_margin=0.3, speed_mps=0.05, steps=4)
    pyarrow.parquet.write_table(pyarrow.Table.from_pylist(rows), str(tmp_path / "atlas.parquet"))
    code = main(["max-step", "--atlas", str(tmp_path), "--mu", "0.7", "--slope-deg", "0"])
    out = capsys.readouterr().out
    assert code == 0
    assert "mu0.6_s0.0" in out and "80.0 mm" in out
    assert main(["max-step", "--atlas", str(tmp_path), "--mu", "0.4", "--slope-deg", "10"]) == 2


def test_a_stairs_spec_names_its_jobs_and_maps_risers_in_mm(tmp_path):
    from slipplan.atlas.figures import atlas_figure

    spec = load_atlas_spec(
        write_spec(tmp_path, "mu = [0.6, 0.9]\nstair_height_m = [0.01, -0.02]\n", "stairs_2cm.toml")
    )
    assert [j.name for j in spec.jobs()] == [
        "mu0.60_stair+0.010",
        "mu0.60_stair-0.020",
        "mu0.90_stair+0.010",
        "mu0.90_stair-0.020",
    ]
    down = spec.jobs()[1].load()
    assert down.terrain.heights_m.tolist() == pytest.approx([0.0, -0.02, -0.04])
    cells = [
        {**cell, "longest_step_m": 0.1 if cell["mu"] > 0.7 else math.nan, "required_mu": 0.5}
        for cell in spec.cells()
    ]
    figure = atlas_figure(spec, cells)
    left, right = (ax for ax in figure.axes if ax.get_label() != "<colorbar>")
    assert [t.get_text() for t in left.get_yticklabels()] == ["10", "-20"]
    texts = sorted(t.get_text() for t in left.texts)
    assert texts == ["-", "-", "100", "100"]  # no verified gait at mu 0.6: "-"
    assert "riser" in right.get_ylabel()
