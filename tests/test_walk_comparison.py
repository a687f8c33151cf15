"""The placo walk-generator comparison (examples/placo_walk_comparison.py) on a short walk."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "placo_walk_comparison.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("placo_walk_comparison", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rows(example):
    return example.compare(["4cm", "8cm-fast"], [0.9, 0.5, 0.25, 0.1], n_steps=3)


def test_utilisation_scales_as_one_over_mu(rows):
    # The same joint angles give the same force ratio; utilisation = ratio / mu exactly.
    for walk in ("4cm", "8cm-fast"):
        mine = [r for r in rows if r.walk == walk]
        ratio = [r.worst_utilisation * r.mu for r in mine]
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
        assert len({r.stance_samples for r in mine}) == 1


def test_slip_grows_as_friction_drops_and_ice_defeats_placo(rows):
    for walk in ("4cm", "8cm-fast"):
        mine = sorted((r for r in rows if r.walk == walk), key=lambda r: -r.mu)
        shares = [r.slip_share for r in mine]
        assert np.all(np.diff(shares) >= 0)
        assert all(r.over_cone_share <= r.slip_share for r in mine)
        carpet, ice = mine[0], mine[-1]
        assert carpet.over_cone_share == 0.0 and carpet.worst_utilisation < 1.0
        assert carpet.verified and carpet.slip_share == 0.0
        assert ice.over_cone_share > 0.5 and not ice.verified


def test_main_prints_one_row_per_walk_and_mu(example, capsys):
    assert example.main(["--walks", "4cm", "--mu", "0.5", "0.1", "--steps", "2"]) == 0
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line.startswith("| 4cm")]
    assert len(table) == 2 and "| 0.5 |" in table[0] and "| 0.1 |" in table[1]
