"""Shared test configuration."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Deterministic property tests: the same examples on every run and machine.
settings.register_profile(
    "slipplan",
    derandomize=True,
    deadline=None,
    max_examples=100,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("slipplan")

# The suite (and the workers it spawns) leaves the user's on-disk solver cache alone; the
# cache's own tests give SolverCache a temporary folder.
os.environ.setdefault("SLIPPLAN_CACHE", "off")
# nor compiles solver libraries (minutes each): the compiled-library tests ask for it.
os.environ.setdefault("SLIPPLAN_CACHE_COMPILE", "off")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED = REPO_ROOT.parent / "shared"


@pytest.fixture
def reference_urdf() -> Path:
    """The BSD NAO V5.0 reference URDF beside the repository; skips when it is absent."""
    path = SHARED / "reference" / "nao_v50_reference.urdf"
    if not path.is_file():
        pytest.skip("../shared/reference/nao_v50_reference.urdf is not present")
    return path
