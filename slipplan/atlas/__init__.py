"""The safe-gait atlas: for each surface (mu, slope or riser), the best verified gait.

An atlas spec (:func:`load_atlas_spec`, TOML like a sweep file) lists surface values (the
cells) and gait values (the candidates tried in every cell) over one base problem.
:func:`run_atlas` runs every job through the full pipeline (plan, NAO joints, verification)
on an engine (:class:`LocalEngine`: local processes; :class:`DaskEngine`: a Dask distributed
cluster), streams each result back to the driver, which writes its files and ``done.json``, and
writes one tidy table per cell (``atlas.parquet`` / ``.csv``: the best verified gait by the
spec's criterion, its required mu, margins, timings, output folder), one per job
(``jobs.parquet`` / ``.csv``) and the maps ``atlas.png``. Resumable like ``slipplan batch``.
:func:`read_atlas` and :func:`lookup` read a table back. With the spec's ``replay``, each
cell's best verified gait is confirmed by a MuJoCo replay, the next best taking its place
when it does not walk (:mod:`~slipplan.atlas.confirm`; the ``sim`` extra).

Dask and pyarrow are the ``atlas`` extra: ``pip install 'slipplan[atlas]'``.

Module layout: :mod:`~slipplan.atlas.spec` (spec files, jobs, values applied to a problem),
:mod:`~slipplan.atlas.metrics` (required mu, margins), :mod:`~slipplan.atlas.job` (worker
side), :mod:`~slipplan.atlas.engines`, :mod:`~slipplan.atlas.runner` (driver),
:mod:`~slipplan.atlas.confirm` (replays),
:mod:`~slipplan.atlas.table`, :mod:`~slipplan.atlas.figures`, :mod:`~slipplan.atlas.lookup`.
"""

from slipplan.atlas.confirm import ReplayRow, replay_atlas_job
from slipplan.atlas.engines import ENGINES, DaskEngine, LocalEngine, make_engine
from slipplan.atlas.job import JobResult, run_atlas_job
from slipplan.atlas.lookup import lookup
from slipplan.atlas.metrics import METRIC_COLUMNS, required_mu, run_metrics
from slipplan.atlas.runner import run_atlas
from slipplan.atlas.spec import (
    CRITERIA,
    GAIT_KEYS,
    SURFACE_KEYS,
    AtlasJob,
    AtlasSpec,
    apply_atlas_overrides,
    load_atlas_spec,
)
from slipplan.atlas.table import AtlasResult, JobRow, best_row, read_atlas

__all__ = [
    "CRITERIA",
    "ENGINES",
    "GAIT_KEYS",
    "METRIC_COLUMNS",
    "SURFACE_KEYS",
    "AtlasJob",
    "AtlasResult",
    "AtlasSpec",
    "DaskEngine",
    "JobResult",
    "JobRow",
    "LocalEngine",
    "ReplayRow",
    "apply_atlas_overrides",
    "best_row",
    "load_atlas_spec",
    "lookup",
    "make_engine",
    "read_atlas",
    "replay_atlas_job",
    "required_mu",
    "run_atlas",
    "run_atlas_job",
    "run_metrics",
]
