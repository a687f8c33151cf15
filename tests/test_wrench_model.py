"""The wrench contact model's pieces: its casadi Functions against finite differences and
numpy references, the soundness of its yaw-moment bound (a two-point force distribution on
the sole realises every accepted wrench), and its configuration (defaults per robot)."""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import ParameterError, ProblemFileError
from slipplan.geometry import surface_frame
from slipplan.model.robot import RobotParams
from slipplan.planner import physics
from slipplan.planner.recheck_wrench import sole_axes
from slipplan.problem import FrictionModel, Problem, load_problem
from slipplan.terrain import Flat, FrictionMap

RNG = np.random.default_rng(7)


def _fd_jacobian(fn: casadi.Function, args: list[np.ndarray], out: int, h: float = 1e-6):
    """Central finite-difference Jacobian of output ``out`` w.r.t. all inputs stacked."""
    flat = np.concatenate([np.atleast_1d(a).ravel() for a in args])
    sizes = [np.atleast_1d(a).size for a in args]

    def call(vec: np.ndarray) -> np.ndarray:
        parts = np.split(vec, np.cumsum(sizes)[:-1])
        return (
            np.asarray(fn(*parts)[out]).ravel()
            if fn.n_out() > 1
            else np.asarray(fn(*parts)).ravel()
        )

    cols = []
    for i in range(flat.size):
        e = np.zeros_like(flat)
        e[i] = h
        cols.append((call(flat + e) - call(flat - e)) / (2 * h))
    return np.column_stack(cols)


def _ad_jacobian(fn: casadi.Function, args: list[np.ndarray], out: int) -> np.ndarray:
    syms = [casadi.SX.sym(f"a{i}", np.atleast_1d(a).size) for i, a in enumerate(args)]
    expr = fn(*syms)
    expr = expr[out] if fn.n_out() > 1 else expr
    jac = casadi.Function("j", syms, [casadi.jacobian(expr, casadi.vertcat(*syms))])
    return np.asarray(jac(*[np.atleast_1d(a) for a in args]))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@pytest.mark.parametrize(
    ("name", "args", "outs"),
    [
        (
            "sole_point",
            [
                RNG.normal(size=3),
                _unit(np.array([0.2, -0.1, 1.0])),
                np.array(0.03),
                np.array(-0.01),
            ],
            [0],
        ),
        (
            "wrench_moment",
            [
                RNG.normal(size=3),
                RNG.normal(size=3),
                _unit(RNG.normal(size=3)),
                RNG.normal(size=3),
                np.array(0.4),
            ],
            [0],
        ),
        (
            "torsion_cone",
            [
                np.array([0.1, -0.05, 0.6]),
                _unit(np.array([0.1, 0.0, 1.0])),
                np.array(0.3),
                np.array(0.02),
            ],
            [0, 1, 2],
        ),
    ],
)
def test_functions_match_finite_differences(name: str, args: list, outs: list[int]) -> None:
    fn = getattr(physics, name)()
    for out in outs:
        ad = _ad_jacobian(fn, args, out)
        fd = _fd_jacobian(fn, args, out)
        assert np.allclose(ad, fd, atol=1e-6, rtol=1e-5), (name, out)


@given(
    st.floats(0.0, 0.5), st.floats(-math.pi, math.pi), st.floats(-0.08, 0.1), st.floats(-0.05, 0.05)
)
@settings(max_examples=40, deadline=None)
def test_sole_point_is_the_sole_frame_of_the_targets(slope, direction, a, b) -> None:
    """The planner's sole frame is the one the gait targets put the soles in (yaw 0)."""
    n = np.array(
        [
            -math.sin(slope) * math.cos(direction),
            -math.sin(slope) * math.sin(direction),
            math.cos(slope),
        ]
    )
    foot = np.array([0.3, -0.05, 0.02])
    got = np.asarray(physics.sole_point()(foot, n, a, b)).ravel()
    rot = surface_frame(n)
    assert np.allclose(got, foot + rot @ np.array([a, b, 0.0]), atol=1e-12)
    tx, ty = sole_axes(n)
    assert np.allclose(np.column_stack([tx, ty]), rot[:, :2], atol=1e-12)


def test_wrench_moment_is_the_cross_product_plus_the_yaw() -> None:
    com, cop, n, f = (RNG.normal(size=3) for _ in range(4))
    got = np.asarray(physics.wrench_moment()(com, cop, n, f, 0.7)).ravel()
    assert np.allclose(got, np.cross(cop - com, f) + 0.7 * n)


@given(
    st.floats(0.05, 1.0),  # mu
    st.floats(0.0, 1.0),  # share of the friction used by the tangential force
    st.floats(0.0, 1.0),  # share of what is left used by the yaw moment
    st.floats(-math.pi, math.pi),  # tangential direction
    st.booleans(),  # yaw sign
    st.floats(0.005, 0.03),  # radius (the CoP margin), m
)
@settings(max_examples=60, deadline=None)
def test_accepted_wrenches_are_realisable_on_the_sole(mu, share, rest, angle, positive, r) -> None:
    """Every (f, tau) the torsion cone accepts is two point forces at p +- r e, each inside
    its own Coulomb cone, that sum to f with the moment tau about the normal at p: the bound
    is conservative (the soundness claim of the wrench model)."""
    f_n = 10.0
    f_t = share * mu * f_n
    tau = (1 if positive else -1) * rest * (mu * f_n - f_t) * r
    f = np.array([f_t * math.cos(angle), f_t * math.sin(angle), f_n])
    n = np.array([0.0, 0.0, 1.0])
    along, linear, cone = (np.asarray(v).ravel() for v in physics.torsion_cone()(f, n, mu, tau / r))
    assert along[0] == pytest.approx(f_n)
    assert np.all(linear >= -1e-9) and np.all(cone >= -1e-9)
    e = np.array([1.0, 0.0, 0.0])
    q = np.cross(n, e) * tau / (2 * r)  # in the plane, perpendicular to e
    points, forces = [r * e, -r * e], [f / 2 + q, f / 2 - q]
    total_moment = sum(np.cross(p, g) for p, g in zip(points, forces, strict=True))
    assert np.allclose(sum(forces), f)
    assert np.allclose(total_moment, tau * n, atol=1e-12)
    for g in forces:
        assert np.linalg.norm(g[:2]) <= mu * g[2] * (1 + 1e-9) + 1e-12


def test_torsion_cone_rejects_too_much_yaw() -> None:
    f, n = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])
    _, linear, _ = physics.torsion_cone()(f, n, 0.2, 0.21)
    assert float(np.min(np.asarray(linear))) < 0


def test_model_defaults_follow_the_robot() -> None:
    """NAO (soles of an area) defaults to the wrench model, the paper's point-leg robot to its
    leg-axis model; wrench needs soles."""
    nao = Problem(terrain=Flat(), friction=FrictionMap(0.5), robot=RobotParams.nao())
    paper = Problem(terrain=Flat(), friction=FrictionMap(0.5), robot=RobotParams.paper())
    assert nao.model.kind == "wrench" and paper.model.kind == "leg_axis"
    wrench = Problem(terrain=Flat(), friction=FrictionMap(0.5), model=FrictionModel("wrench"))
    assert wrench.model.kind == "wrench"
    assert RobotParams.nao().sole_box_m("left") == pytest.approx((-0.06, 0.1, -0.0406, 0.0474))
    assert RobotParams.nao().sole_box_m("right") == pytest.approx((-0.06, 0.1, -0.0474, 0.0406))
    with pytest.raises(ParameterError, match=r"model\.friction"):
        Problem(
            terrain=Flat(),
            friction=FrictionMap(0.5),
            robot=RobotParams.paper(),
            model=FrictionModel("wrench"),
        )
    with pytest.raises(ParameterError, match=r"cop_margin_m"):
        Problem(
            terrain=Flat(),
            friction=FrictionMap(0.5),
            robot=RobotParams.nao(),
            model=FrictionModel("wrench", cop_margin_m=0.05),
        )


def test_problem_file_reads_the_model(tmp_path) -> None:
    path = tmp_path / "p.toml"
    base = "[goal]\ndistance_m = 0.1\n[steps]\ncount = 2\n[friction]\nmu = 0.3\n"
    path.write_text(base + "[model]\ncop_margin_m = 0.01\n", encoding="utf-8")
    assert load_problem(path).model.kind == "wrench"  # NAO's default
    path.write_text(base + '[model]\nfriction = "leg_axis"\n', encoding="utf-8")
    assert load_problem(path).model.kind == "leg_axis"
    path.write_text(base + '[model]\nfriction = "wrench"\ncop_margin_m = 0.01\n', encoding="utf-8")
    problem = load_problem(path)
    assert problem.model.kind == "wrench" and problem.model.cop_margin_m == 0.01
    path.write_text(base + '[robot]\nmodel = "paper"\n', encoding="utf-8")
    assert load_problem(path).model.kind == "leg_axis"
    path.write_text(
        base + '[robot]\nmodel = "paper"\n[model]\nfriction = "wrench"\n', encoding="utf-8"
    )
    with pytest.raises(ProblemFileError, match=r"model\.friction"):
        load_problem(path)
