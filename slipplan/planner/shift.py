"""Time-shifted warm starts for receding-horizon re-planning (internal).

A control loop re-plans from the measured state at a touch-down of the previous plan, with
the same goal and step count: the new NLP is the previous one shifted by the knots already
walked, one step further along (its first swing is the other side, so it may be the other
cached structure). :func:`shifted_state` maps the previous primal-dual solution onto the new
NLP: knot ``k`` of the new plan takes knot ``k + shift`` of the previous one (variables,
bound multipliers and constraint multipliers, matched by block, side and foothold), the
footholds already reached keep their values, and what lies beyond the previous horizon (the
last step) keeps the new NLP's own initial guess with zero multipliers. The initial-state
multipliers take those of the previous dynamics rows they replace.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import Any

import numpy as np

from slipplan.planner.result import Plan, SolverState

#: How far (m) a new start foot may be from the previous plan's foothold it stands on.
FOOT_MATCH_M = 0.02


def _shift_of(previous: Plan, nlp: Any) -> int | None:
    """The previous plan's knot the new problem starts from: a double-support knot with the
    feet on the new start feet, the COM nearest the new start COM; ``None`` when none fits."""
    p = nlp.structure.p
    feet = p.get(nlp.p, "start_feet").T[:, :2]
    com0 = p.get(nlp.p, "com0").ravel()
    best, where = None, None
    for k in range(len(previous.times_s) - 1):
        on = [f for f in previous.footholds if f.t_start_s - 1e-9 <= previous.times_s[k]]
        on = [f for f in on if previous.times_s[k] <= f.t_end_s + 1e-9]
        down = {f.side: np.asarray(f.position_m[:2]) for f in on}
        if len(down) < 2:
            continue
        miss = max(np.linalg.norm(down[s] - feet[i]) for i, s in enumerate(("left", "right")))
        if miss > FOOT_MATCH_M:
            continue
        dist = float(np.linalg.norm(previous.com_m[k] - com0))
        if best is None or dist < best:
            best, where = dist, k
    return where


def _canonical(label: str, shift: int, steps_done: int, fh_map: dict[int, int]) -> str | None:
    """A previous constraint row's label in the new NLP's numbering (``None``: outside it)."""
    outside = []

    def renumber(offset: int, least: int) -> Any:
        def sub(m: re.Match) -> str:
            value = int(m.group(2)) - offset
            outside.append(value < least)
            return f"{m.group(1)} {value}"

        return sub

    def foothold(m: re.Match) -> str:
        new = fh_map.get(int(m.group(1)), -1)
        outside.append(new < 0)
        return f"foothold {new}"

    out = re.sub(r"(knot) (\d+)", renumber(shift, 0), label)
    out = re.sub(r"(step) (\d+)", renumber(steps_done, 1), out)
    out = re.sub(r"foothold (\d+)", foothold, out)
    return None if any(outside) else out


def shifted_state(previous: Plan, nlp: Any, cache: dict[tuple, Any]) -> SolverState | None:
    """A warm start for ``nlp`` from ``previous`` shifted in time, or ``None`` when the new
    problem does not start at a double-support knot of ``previous`` with the same contact
    pattern from there on."""
    state = previous.solver_state
    if state is None or state.key not in cache:
        return None
    old = cache[state.key]
    new = nlp.structure
    shift = _shift_of(previous, nlp)
    if shift is None:
        return None
    o_sched, n_sched = old.schedule, new.schedule
    n_old, n_new = o_sched.n_intervals, n_sched.n_intervals
    overlap = min(n_old - shift, n_new)  # the previous last knot (at rest) is not mapped
    pattern_old = o_sched.knot_foothold[shift : shift + overlap] >= 0
    if not np.array_equal(pattern_old, n_sched.knot_foothold[:overlap] >= 0):
        return None
    # footholds: new index <- old index, from the knots where both stand on them
    fh_map: dict[int, int] = {}
    for k in range(overlap):
        for s in (0, 1):
            a, b = o_sched.knot_foothold[shift + k, s], n_sched.knot_foothold[k, s]
            if a >= 0 and b >= 0:
                fh_map.setdefault(int(a), int(b))
    steps_done = int(o_sched.knot_foothold[shift].max()) - 1
    x0, lam_x = nlp.x0.copy(), np.zeros_like(nlp.x0)
    xo, xn = old.x, new.x
    for name, (rows, cols) in xn.shapes.items():
        if not xo.has(name) or xo.shapes[name][0] != rows:
            continue
        o_val, o_lam = xo.get(state.x, name), xo.get(state.lam_x, name)
        n_val, n_lam = xn.get(x0, name), xn.get(lam_x, name)
        if name == "footholds":
            for old_fh, new_fh in fh_map.items():
                if old_fh >= 2 and new_fh >= 2:
                    n_val[:, new_fh - 2] = o_val[:, old_fh - 2]
                    n_lam[:, new_fh - 2] = o_lam[:, old_fh - 2]
        elif cols > 1 and name != "durations":
            for k in range(cols):
                j = shift + k
                if j < xo.shapes[name][1] and k < overlap:
                    n_val[:, k], n_lam[:, k] = o_val[:, j], o_lam[:, j]
                elif name in ("com", "vel", "foot_state"):
                    n_val[:, k] = o_val[:, -1]
        xn.set(x0, name, n_val)
        xn.set(lam_x, name, n_lam)
    # constraint multipliers, matched by (canonical label, ordinal)
    old_rows: dict[tuple[str, str], list[int]] = defaultdict(list)
    for i, label in enumerate(old.g.labels):
        canon = _canonical(label, shift, steps_done, fh_map)
        if canon is not None:
            old_rows[(_block_of(old.g, i), canon)].append(i)
    dyn = [i for i, lab in enumerate(old.g.labels) if lab == f"knot {shift - 1}"]
    old_rows[("boundary", "initial COM")] = dyn[0:3]
    old_rows[("boundary", "initial velocity")] = dyn[3:6]
    lam_g = np.zeros(new.g.size)
    seen: dict[tuple[str, str], int] = defaultdict(int)
    for i, label in enumerate(new.g.labels):
        key = (_block_of(new.g, i), label)
        rows = old_rows.get(key, [])
        if seen[key] < len(rows):
            lam_g[i] = state.lam_g[rows[seen[key]]]
        seen[key] += 1
    return SolverState(new.key, x0, lam_x, lam_g)


def _block_of(g: Any, row: int) -> str:
    if not hasattr(g, "_row_block"):
        table = np.empty(g.size, dtype=object)
        for name, rows in g.blocks.items():
            table[rows] = name
        g._row_block = table
    return str(g._row_block[row])
