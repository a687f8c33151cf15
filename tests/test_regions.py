"""Algorithm 1: vectorised == loop == critical mu, monotone in mu, mirror symmetry, edges."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.model.critical_mu import critical_mu, critical_mu_sweep
from slipplan.model.regions import Region, region_map, region_map_loop
from slipplan.model.robot import RobotParams
from slipplan.model.stance import check_stance

U, K, P = Region.UNREACHABLE, Region.STICK, Region.SLIP

distances = st.floats(0.002, 0.16)
mus = st.floats(0.05, 2.0)
resolutions = st.sampled_from([0.002, 0.0025, 0.003, 0.004, 2.0**-9])
robots = st.builds(
    lambda lo, span: RobotParams(leg_min_m=lo, leg_max_m=lo + span),
    st.floats(0.0, 0.1).map(lambda v: max(v, 1e-3)),
    st.floats(0.02, 0.15),
)


@settings(max_examples=25)
@given(D=distances, mu=mus, res=resolutions, margin=st.floats(0.0, 0.01), robot=robots)
def test_vectorised_equals_loop_and_critical_mu(
    D: float, mu: float, res: float, margin: float, robot: RobotParams
) -> None:
    kw = {"robot": robot, "resolution_m": res, "x_margin_m": margin}
    vec = region_map(D, mu, **kw)
    loop = region_map_loop(D, mu, **kw)
    crit = critical_mu(D, **kw)
    np.testing.assert_array_equal(vec.labels, loop.labels)
    np.testing.assert_array_equal(crit.labels(mu), vec.labels)
    np.testing.assert_array_equal(crit.reachable, vec.labels != U)
    # Away from the cone's edge (float rounding), STICK <=> mu > critical mu.
    clear = np.abs(mu - crit.critical_mu) > 1e-9
    np.testing.assert_array_equal((vec.labels == K)[clear], (mu > crit.critical_mu)[clear])


@given(D=distances, mu1=mus, mu2=mus, res=resolutions)
def test_stick_set_grows_with_mu(D: float, mu1: float, mu2: float, res: float) -> None:
    lo, hi = sorted((mu1, mu2))
    a = region_map(D, lo, resolution_m=res).labels
    b = region_map(D, hi, resolution_m=res).labels
    np.testing.assert_array_equal(a == U, b == U)  # reachability does not depend on mu
    assert np.all((b == K) | (a != K))  # stick(lo) is a subset of stick(hi)


@given(D=distances, mu=mus, res=resolutions, margin=st.floats(0.0, 0.02))
def test_chart_is_mirror_symmetric(D: float, mu: float, res: float, margin: float) -> None:
    m = region_map(D, mu, resolution_m=res, x_margin_m=margin)
    np.testing.assert_array_equal(m.labels, m.labels[:, ::-1])
    np.testing.assert_allclose(m.x_m + m.x_m[::-1], D, atol=1e-12)
    crit = critical_mu(D, resolution_m=res, x_margin_m=margin).critical_mu
    np.testing.assert_array_equal(crit, crit[:, ::-1])


@settings(max_examples=20)
@given(D=distances, mu=mus, res=st.sampled_from([0.003, 0.004, 0.005]))
def test_labels_match_check_stance_cell_for_cell(D: float, mu: float, res: float) -> None:
    m = region_map(D, mu, resolution_m=res, x_margin_m=0.01)
    u = (np.arange(m.x_m.size) - (m.x_m.size - 1) / 2.0) * res  # the grid's offsets from D/2
    uu, hh = np.meshgrid(u, m.h_m[1:])  # h > 0: at h = 0 the COM would sit on a foot
    labels = m.labels[1:]
    com = np.stack([uu, np.zeros_like(uu), hh], axis=-1)
    feet = np.array([[-D / 2.0, 0.0, 0.0], [D / 2.0, 0.0, 0.0]])
    res_st = check_stance(np.broadcast_to(feet, (*uu.shape, 2, 3)), com, mu)
    between = np.abs(uu) <= D / 2.0 + 1e-9 * res
    reach = between & np.all(res_st.leg_in_range, axis=-1)
    np.testing.assert_array_equal(labels != U, reach)
    np.testing.assert_array_equal((labels == K)[reach], res_st.all_stick[reach])
    # Between the feet the legs carry the weight; outside, no push along the legs can.
    assert np.all(res_st.balanced[between])
    assert not np.any(res_st.balanced[~between])


def test_critical_mu_closed_form_and_exact_edge() -> None:
    res = 2.0**-10  # dyadic grid: every product below is exact
    D = 2.0**-4
    crit = critical_mu(D, resolution_m=res)
    col = int(np.argmin(np.abs(crit.x_m - D / 2.0)))
    assert crit.x_m[col] == D / 2.0
    row = 64  # h = 2**-4: the middle cell sits on the cone's edge for mu = 0.5
    assert crit.h_m[row] == 2.0**-4 and crit.critical_mu[row, col] == 0.5
    assert region_map(D, 0.5, resolution_m=res).labels[row, col] == P  # edge = slip
    assert region_map(D, 0.5, resolution_m=res).labels[row + 1, col] == K
    assert region_map(D, np.nextafter(0.5, 1), resolution_m=res).labels[row, col] == K
    # Closed form max(x, D - x) / h everywhere reachable, inf elsewhere and at h = 0.
    xx, hh = np.meshgrid(crit.x_m, crit.h_m)
    expected = np.maximum(xx, D - xx) / np.where(hh > 0, hh, np.nan)
    reach = crit.reachable & (hh > 0)
    np.testing.assert_allclose(crit.critical_mu[reach], expected[reach], rtol=1e-12)
    assert np.all(np.isinf(crit.critical_mu[~crit.reachable | (hh == 0)]))


def test_leg_range_edges_are_reachable() -> None:
    res = 2.0**-10
    robot = RobotParams(leg_min_m=2.0**-4, leg_max_m=2.0**-3)
    m = region_map(2.0**-5, 10.0, resolution_m=res, robot=robot)
    col = int(np.argmin(np.abs(m.x_m)))  # hip above foot 1: legs h and hypot(D, h)
    assert m.x_m[col] == 0.0
    rows = np.flatnonzero(m.labels[:, col] != U)
    assert m.h_m[rows[0]] == 2.0**-4  # shortest leg exactly leg_min: reachable
    longest = np.hypot(2.0**-5, m.h_m[rows[-1]])
    assert longest <= 2.0**-3 < np.hypot(2.0**-5, m.h_m[rows[-1] + 1])


@given(D=st.lists(distances, min_size=1, max_size=4), res=resolutions)
def test_sweep_and_run_length_form_reproduce_the_label_cube(D: list[float], res: float) -> None:
    grid = np.round(np.arange(0.25, 0.91, 0.05), 2)
    for d, crit in zip(D, critical_mu_sweep(D, resolution_m=res), strict=True):
        cube = crit.labels(grid)
        assert cube.shape == (grid.size, crit.h_m.size, crit.x_m.size)
        for mu, labels in zip(grid, cube, strict=True):
            np.testing.assert_array_equal(labels, region_map(d, mu, resolution_m=res).labels)
        first = crit.first_stick_row(grid)
        rows = np.arange(crit.h_m.size)[None, :, None]
        reach = crit.reachable[None]
        rebuilt = np.where(reach, np.where(rows >= first[:, None, :], K, P), U)
        np.testing.assert_array_equal(rebuilt, cube)


def test_paper_trends_more_slip_with_wider_feet_and_less_friction() -> None:
    def stick_share(D: float, mu: float) -> float:
        labels = region_map(D, mu).labels
        return float(np.sum(labels == K) / np.sum(labels != U))

    for mu in (0.25, 0.5, 0.9):
        assert stick_share(0.005, mu) > stick_share(0.07, mu) > stick_share(0.14, mu)
    for D in (0.07, 0.14):
        assert stick_share(D, 0.25) < stick_share(D, 0.5) < stick_share(D, 0.9)
    assert stick_share(0.14, 0.25) == 0.0  # 2 L_max sin(arctan 0.25) = 97 mm < 140 mm


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: region_map(0.0, 0.5), "D_m"),
        (lambda: region_map(-0.1, 0.5), "D_m"),
        (lambda: region_map(np.nan, 0.5), "D_m"),
        (lambda: region_map(0.1, 0.0), "mu"),
        (lambda: region_map(0.1, np.inf), "mu"),
        (lambda: region_map(0.1, [0.5, 0.6]), "mu"),
        (lambda: region_map(0.1, 0.5, resolution_m=0.0), "resolution_m"),
        (lambda: region_map(0.1, 0.5, resolution_m=1e-7), "resolution_m"),
        (lambda: region_map(0.1, 0.5, x_margin_m=-1.0), "x_margin_m"),
        (lambda: critical_mu(0.1).labels(-0.5), "mu"),
        (lambda: critical_mu_sweep([0.1, -0.1]), "D_m"),
        (lambda: RobotParams(leg_min_m=0.2, leg_max_m=0.2), "leg_min_m"),
    ],
)
def test_bad_input_names_the_parameter(call, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.name == name


@given(D=distances, mu=mus, res=resolutions, margin=st.floats(0.0, 0.03))
def test_margin_adds_unreachable_cells_without_shifting_the_grid(
    D: float, mu: float, res: float, margin: float
) -> None:
    base = region_map(D, mu, resolution_m=res)
    wide = region_map(D, mu, resolution_m=res, x_margin_m=margin)
    extra = (wide.x_m.size - base.x_m.size) // 2
    inner = slice(extra, extra + base.x_m.size)
    np.testing.assert_array_equal(wide.x_m[inner], base.x_m)
    np.testing.assert_array_equal(wide.labels[:, inner], base.labels)
    assert np.all(wide.labels[:, :extra] == U) and np.all(wide.labels[:, inner.stop :] == U)
