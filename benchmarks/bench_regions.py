"""Benchmark: the paper's whole stick/slip parameter space with the critical-mu form.

The space of the paper (section 5): D = 5..140 mm at 1 mm (136 distances), mu = 0.25..0.90 at
0.01 (66 values), hip grid at 1 mm (x in [0, D], h in [0, 200] mm). In one run it times

* the vectorised critical-mu sweep (:func:`slipplan.model.critical_mu.critical_mu_sweep`): one pass
  over every cell of every D, after which each (D, mu, cell) label is one comparison;
* its exact run-length form for all 66 mu (first sticking row per column and mu);
* materialising the full int8 label cube from it (for reference);
* the baseline: writing an int8 cube of that size to memory (freshly allocated, and again
  into the same already-touched buffer);
* the literal loop of Algorithm 1 (:func:`slipplan.model.regions.region_map_loop`) on a subset of
  (D, mu) pairs, scaled per label to the whole space.

Targets (issue 2, item 9): whole space in no more time than writing its label cube, and at
least 1000 times faster than the loop. Run:

    .venv/bin/python benchmarks/bench_regions.py
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable

import numpy as np

from slipplan.model.critical_mu import critical_mu_sweep
from slipplan.model.regions import region_map, region_map_loop

D_M = np.arange(5, 141) * 1e-3
MU = np.round(np.arange(25, 91) * 0.01, 2)
RES_M = 1e-3


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Best wall time of ``repeats`` calls (s)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--loop-subset", type=int, default=5, help="D values in the loop subset")
    args = parser.parse_args()

    sweep = critical_mu_sweep(D_M, resolution_m=RES_M)
    cells = sum(c.critical_mu.size for c in sweep)
    labels = cells * MU.size

    touched = np.empty(labels, dtype=np.int8)
    touched.fill(0)

    def write_fresh() -> None:
        buf = np.empty(labels, dtype=np.int8)
        buf.fill(1)

    # Interleaved repeats, so that the code and its baselines see the same machine load.
    timed = {
        "sweep": lambda: critical_mu_sweep(D_M, resolution_m=RES_M),
        "rle": lambda: critical_mu_sweep(D_M, resolution_m=RES_M).first_stick_row(MU),
        "fresh": write_fresh,
        "touched": lambda: touched.fill(2),
    }
    best = dict.fromkeys(timed, np.inf)
    for _ in range(args.repeats):
        for key, fn in timed.items():
            best[key] = min(best[key], best_of(fn, 1))
    t_sweep, t_rle, t_write_fresh, t_write_touched = (best[k] for k in timed)
    t_cube = best_of(lambda: [c.labels(MU) for c in sweep], max(1, args.repeats // 3))

    # The literal loop on a subset of (D, mu) pairs, timed per label.
    subset_d = D_M[np.linspace(0, D_M.size - 1, args.loop_subset).round().astype(int)]
    subset_mu = (0.25, 0.5, 0.9)
    loop_cells = 0
    t0 = time.perf_counter()
    for d in subset_d:
        for mu in subset_mu:
            m = region_map_loop(float(d), mu, resolution_m=RES_M)
            loop_cells += m.labels.size
    t_loop_subset = time.perf_counter() - t0
    for d in subset_d:  # the loop and the vectorised code agree on the subset
        for mu in subset_mu:
            ref = region_map(float(d), mu, resolution_m=RES_M).labels
            assert np.array_equal(region_map_loop(float(d), mu, resolution_m=RES_M).labels, ref)
    t_loop_space = t_loop_subset / loop_cells * labels

    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"space: {D_M.size} D x {MU.size} mu, {cells:,} hip cells, {labels:,} labels")
    rows = [
        ("critical-mu sweep (whole space)", t_sweep),
        ("  + run-length form for all 66 mu", t_rle),
        ("materialise full int8 cube from it", t_cube),
        ("baseline: write int8 cube (fresh buffer)", t_write_fresh),
        ("baseline: write int8 cube (touched buffer)", t_write_touched),
        (f"literal loop, subset ({loop_cells:,} labels)", t_loop_subset),
        ("literal loop, scaled to whole space", t_loop_space),
    ]
    for name, t in rows:
        print(f"| {name:<45} | {1e3 * t:12.2f} ms |")
    print(f"sweep / fresh write      = {t_sweep / t_write_fresh:.3f}")
    print(f"sweep / touched write    = {t_sweep / t_write_touched:.3f}")
    print(f"run-length / touched     = {t_rle / t_write_touched:.3f}")
    print(f"loop / sweep             = {t_loop_space / t_sweep:,.0f}x")
    print(f"loop / run-length        = {t_loop_space / t_rle:,.0f}x")


if __name__ == "__main__":
    main()
