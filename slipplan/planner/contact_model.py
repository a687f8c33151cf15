"""The contact models of the planner: the force variables, the force on the COM, the centre of
pressure and the contact constraint blocks of each ``[model] friction`` (internal).

All forces are per unit mass (m/s^2) on the robot; the free-force variables are normalised by
the weight (``u = f / (m g)``), the leg-axis ones are ``w`` in 1/s^2 with ``f = m w (c - p)``.

* **leg_axis** (the paper's model, eq. 15): each stance foot pushes along ``p -> c`` from its
  sole point ``p``; the cone is the geometric one, ``mu^2 (l.n)^2 >= |l_t|^2``, ``l = c - p``.
* **cone** (eq. 4): in double support a free force per foot in the Coulomb cone at its sole
  point, the moments about the COM summing to zero; in single support zero moment puts the
  force on the leg axis.
* **wrench** (flat soles, the default for NAO): the contact wrench cone of a rectangular sole
  (Caron, Pham, Nakamura, ICRA 2015) restricted to what a point-mass model can use. Per stance
  foot and knot the variables are the force ``f`` (``u = f / (m g)``), the centre of pressure
  ``(a, b)`` in the sole frame (m, bounded to the sole rectangle less ``cop_margin_m`` by the
  variable bounds) and the yaw moment ``tau`` about the sole normal at the CoP, written
  ``tau = m g r t`` with ``r = cop_margin_m``. Constraints:

  - friction (``friction_cone``): ``|f_t| + |tau| / r <= (mu / safety) f_n``, a conservative
    yaw bound of our own instead of Caron's closed form: a disc of radius ``r`` about the CoP
    lies on the sole (the margin), and two point forces ``f / 2 +- q`` at ``p +- r e``
    (``e`` in the sole plane, ``q`` perpendicular to it, ``|q| = |tau| / (2 r)``) make up
    ``(f, tau)`` with each point inside its own Coulomb cone; so every accepted wrench is
    realisable on the sole (it needs no pyramid approximation of the circular cone and
    reduces to eq. 4 when ``tau = 0``);
  - ``unilateral``: ``f_n >= 2 %`` of the weight in double support (the squared cone's
    tolerance would otherwise admit any direction for a vanishing force);
  - ``moment``: zero angular momentum about the COM, ``sum_i (p_i - c) x f_i + tau_i n_i = 0``
    (the point-mass model has no angular momentum to change). We keep it exact rather than a
    penalised rate: it converges as it is, and in single support it makes the force pass
    through the COM from the CoP with ``tau = 0`` (the linear-inverted-pendulum / ZMP
    model), which is written directly as ``f = m w (c - p)``, ``w >= 0`` (the three moment
    rows would be rank-deficient there).

  The leg-axis model is the special case with the CoP pinned at the sole point.

Every model also bounds the friction the plan needs: with the objective's weight ``friction``
> 0, a global variable ``rho >= 0`` with each loaded contact's cone written for ``rho`` as for
``mu`` (block ``required_mu``), and ``w_friction * rho`` in the objective, so that among the
plans that reach the goal the one needing the least friction wins. On one friction
everywhere (no patches, no margin variable) the cones for ``rho`` are the friction cones
(block ``friction_cone``) and ``rho <= mu / safety_factor`` is a variable bound: the cones
for ``mu`` would repeat them.
"""

from __future__ import annotations

import math
from typing import Any

import casadi
import numpy as np

from slipplan.planner import physics
from slipplan.planner.layout import Constraints, Limit, Ref
from slipplan.planner.symbols import Symbols
from slipplan.problem import SIDES, Problem

#: Stand-in for an unbounded variable bound, as IPOPT reads it (its nlp_upper_bound_inf).
UNBOUNDED = math.inf


class LegAxis:
    """The paper's model: each stance foot's force along its sole point -> COM."""

    kind = "leg_axis"

    def variables(self) -> dict[str, int]:
        """Per-knot force variables: name -> rows."""
        return {"force": 2}

    def free(self, sym: Symbols, k: int) -> bool:
        """Whether knot ``k`` carries free 3D forces (else forces along a leg)."""
        return False

    def cop(self, sym: Symbols, k: int, s: int) -> Any:
        """Point of application of side ``s``'s force at knot ``k`` (m)."""
        return sym.foot(k, s)

    def force(self, sym: Symbols, k: int, s: int) -> Any:
        """Force of side ``s`` on the robot at knot ``k`` over the mass (m/s^2)."""
        k = min(k, sym.n - 1)  # at rest over the last interval: the forces of knot N - 1
        w = sym.v["force"][self._axis_row(s), k]
        return w * (sym.v["com"][:, k] - self.cop(sym, k, s))

    def yaw(self, sym: Symbols, k: int, s: int) -> Any:
        """Moment of side ``s``'s contact about its sole normal at the CoP, over the mass."""
        return casadi.SX(0.0)

    def _axis_row(self, s: int) -> int:
        return s

    def effort(self, sym: Symbols, k: int) -> Any:
        """Objective terms of the force variables at knot ``k`` (beyond the COM's)."""
        return casadi.SX(0.0)

    def add_constraints(self, sym: Symbols, g: Constraints, k: int) -> None:
        """The contact blocks of knot ``k``: unilateral, friction_cone, required_mu, moment."""
        com, scale = sym.v["com"][:, k], sym.par("leg_scale")
        axis = physics.cone_leg_axis()
        for s, fh in sym.touching(k):
            label = f"knot {k} {SIDES[s]} foot (foothold {fh})"
            if sym.sched.knot_foothold[k, s] < 0:
                self.lift_off(sym, g, k, s, fh, label)
                continue
            if self.free(sym, k):
                if k < sym.n:
                    self.free_contact(sym, g, k, s, fh, label)
                continue  # the forces of knot N are those of knot N - 1, checked there
            p, normal = self.cop(sym, k, s), sym.normal(k, s)
            for i, (block, mu) in enumerate(sym.friction_bounds(k, fh)):
                along, cone = axis(com, p, normal, mu, scale)
                if i == 0:
                    g.add("unilateral", along, label, 0.0, math.inf)
                g.add(block, cone, label, 0.0, math.inf)
        if self.free(sym, k) and k < sym.n:
            self.moment(sym, g, k)

    def lift_off(self, sym: Symbols, g: Constraints, k: int, s: int, fh: int, label: str) -> None:
        """Lift-off instant: the foot is still down, unloaded. Its leg stays within the
        friction angle (the paper's geometric stick condition, as verification checks it from
        the joint angles)."""
        along, cone = physics.cone_leg_axis()(
            sym.v["com"][:, k],
            sym.foot(k, s),
            sym.normal(k, s),
            sym.mu_eff(k, fh),
            sym.par("leg_scale"),
        )
        g.add("unilateral", along, label + " lift-off", 0.0, math.inf)
        g.add("friction_cone", cone, label + " lift-off", 0.0, math.inf)

    def free_contact(
        self, sym: Symbols, g: Constraints, k: int, s: int, fh: int, label: str
    ) -> None:
        """The cone rows of a free force (none in this model)."""

    def moment(self, sym: Symbols, g: Constraints, k: int) -> None:
        """The moment balance about the COM (none: leg forces pass through it)."""

    def guess(self, problem: Problem, sched: Any) -> dict[str, tuple[np.ndarray, ...]]:
        """Initial values and bounds ``(x0, lbx, ubx)`` of the force variables, ``(rows, N)``:
        the weight shared by the stance feet."""
        in_contact, _, w = _shares(problem, sched)
        hi = np.where(in_contact, UNBOUNDED, 0.0)
        return {"force": (w[:, :-1], np.zeros_like(w[:, :-1]), hi[:, :-1])}


class Cone(LegAxis):
    """Eq. 4: free forces at the sole points in double support, zero moment about the COM."""

    kind = "cone"

    def variables(self) -> dict[str, int]:
        return {"force": 6}

    def free(self, sym: Symbols, k: int) -> bool:
        return len(sym.stance(k)) == 2

    def _axis_row(self, s: int) -> int:
        return 3 * s

    def force(self, sym: Symbols, k: int, s: int) -> Any:
        k = min(k, sym.n - 1)
        if self.free(sym, k):
            return sym.par("gravity") * sym.v["force"][3 * s : 3 * s + 3, k]
        return super().force(sym, k, s)

    def effort(self, sym: Symbols, k: int) -> Any:
        if not self.free(sym, k):
            return casadi.SX(0.0)
        return casadi.sumsqr(sym.v["force"][:, k])

    def lift_off(self, sym: Symbols, g: Constraints, k: int, s: int, fh: int, label: str) -> None:
        """A free force has no leg geometry to check at lift-off."""

    def _cone_rows(self, sym: Symbols, u: Any, normal: Any, mu: Any, k: int, s: int) -> Any:
        along, cone = physics.cone_force()(u, normal, mu)
        return along, cone

    def free_contact(
        self, sym: Symbols, g: Constraints, k: int, s: int, fh: int, label: str
    ) -> None:
        u, normal = sym.v["force"][3 * s : 3 * s + 3, k], sym.normal(k, s)
        for i, (block, mu) in enumerate(sym.friction_bounds(k, fh)):
            along, cone = self._cone_rows(sym, u, normal, mu, k, s)
            if i == 0:
                g.add("unilateral", along, label, Ref(Limit.MIN_NORMAL_FORCE), math.inf)
            g.add(block, cone, label, 0.0, math.inf)

    def moment(self, sym: Symbols, g: Constraints, k: int) -> None:
        com, fn = sym.v["com"][:, k], physics.moment()
        total = sum(
            (
                fn(com, sym.foot(k, s), sym.v["force"][3 * s : 3 * s + 3, k])
                for s, _ in sym.stance(k)
            ),
            casadi.SX.zeros(3),
        )
        g.add("moment", total, f"knot {k}", 0.0, 0.0)

    def guess(self, problem: Problem, sched: Any) -> dict[str, tuple[np.ndarray, ...]]:
        """Double support: free forces ``u = f / (m g)``, half the weight each; single
        support: ``w`` along the leg (row ``3 s``)."""
        in_contact, count, w = _shares(problem, sched)
        double = count == 2
        free = np.repeat(in_contact & double, 3, axis=0)
        force = np.zeros((6, len(count)))
        force[2] = np.where(double, 0.5, 0.0)
        force[5] = np.where(double, 0.5, 0.0)
        for s in (0, 1):
            single = in_contact[s] & ~double
            force[3 * s] = np.where(single, w[s], force[3 * s])
            free[3 * s] |= single
        lo = np.where(np.repeat(in_contact & double, 3, axis=0), -UNBOUNDED, 0.0)
        hi = np.where(free, UNBOUNDED, 0.0)
        return {"force": (force[:, :-1], lo[:, :-1], hi[:, :-1])}


class Wrench(Cone):
    """Flat soles: a force in the cone at a CoP on the sole, with a bounded yaw moment."""

    kind = "wrench"

    def variables(self) -> dict[str, int]:
        return {"force": 6, "cop": 4, "torsion": 2}

    def cop(self, sym: Symbols, k: int, s: int) -> Any:
        k = min(k, sym.n - 1)
        ab = sym.v["cop"][2 * s : 2 * s + 2, k]
        return physics.sole_point()(sym.foot(k, s), sym.normal(k, s), ab[0], ab[1])

    def yaw(self, sym: Symbols, k: int, s: int) -> Any:
        k = min(k, sym.n - 1)
        if not self.free(sym, k):
            return casadi.SX(0.0)
        return sym.par("gravity") * sym.par("torsion_radius") * sym.v["torsion"][s, k]

    def effort(self, sym: Symbols, k: int) -> Any:
        # The CoP and the yaw moment are not unique in double support: a small pull towards
        # the sole point and zero yaw picks one (the leg scale normalises the CoP).
        cop = casadi.sumsqr(sym.v["cop"][:, k]) / sym.par("leg_scale") ** 2
        return super().effort(sym, k) + cop + casadi.sumsqr(sym.v["torsion"][:, k])

    def _cone_rows(self, sym: Symbols, u: Any, normal: Any, mu: Any, k: int, s: int) -> Any:
        along, linear, cone = physics.torsion_cone()(u, normal, mu, sym.v["torsion"][s, k])
        return along, casadi.vertcat(linear, cone)

    def moment(self, sym: Symbols, g: Constraints, k: int) -> None:
        com, fn = sym.v["com"][:, k], physics.wrench_moment()
        radius = sym.par("torsion_radius")
        total = casadi.SX.zeros(3)
        for s, _ in sym.stance(k):
            u, t = sym.v["force"][3 * s : 3 * s + 3, k], sym.v["torsion"][s, k]
            total += fn(com, self.cop(sym, k, s), sym.normal(k, s), u, radius * t)
        g.add("moment", total, f"knot {k}", 0.0, 0.0)

    def guess(self, problem: Problem, sched: Any) -> dict[str, tuple[np.ndarray, ...]]:
        """The cone's forces; each stance foot's CoP at its sole point (clipped into the box
        of :func:`cop_box`), zero yaw; unused entries fixed at zero."""
        out = super().guess(problem, sched)
        in_contact, count, _ = _shares(problem, sched)
        n = len(count) - 1
        cop0, cop_lo, cop_hi = (np.zeros((4, n)) for _ in range(3))
        for s, side in enumerate(SIDES):
            box = cop_box(problem, side)
            on = in_contact[s, :-1]
            for axis in (0, 1):
                row = 2 * s + axis
                lo, hi = box[2 * axis], box[2 * axis + 1]
                cop_lo[row] = np.where(on, lo, 0.0)
                cop_hi[row] = np.where(on, hi, 0.0)
                cop0[row] = np.where(on, min(max(0.0, lo), hi), 0.0)
        double = (count == 2)[:-1]
        free = np.vstack([in_contact[s, :-1] & double for s in (0, 1)])
        t_lo, t_hi = np.where(free, -UNBOUNDED, 0.0), np.where(free, UNBOUNDED, 0.0)
        out["cop"] = (cop0, cop_lo, cop_hi)
        out["torsion"] = (np.zeros((2, n)), t_lo, t_hi)
        return out


MODELS: dict[str, type[LegAxis]] = {"leg_axis": LegAxis, "cone": Cone, "wrench": Wrench}


def contact_model(kind: str) -> LegAxis:
    """The contact model called ``kind`` (``"leg_axis"``, ``"cone"`` or ``"wrench"``)."""
    return MODELS[kind]()


def cop_box(problem: Problem, side: str) -> tuple[float, float, float, float]:
    """Where the wrench model keeps ``side``'s CoP: the sole rectangle less ``cop_margin_m``
    on every edge, ``(x_lo, x_hi, y_lo, y_hi)`` in the sole frame (m)."""
    x_min, x_max, y_min, y_max = problem.robot.sole_box_m(side)
    m = problem.model.cop_margin_m
    return (x_min + m, x_max - m, y_min + m, y_max - m)


def _shares(problem: Problem, sched: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stance flags ``(2, N + 1)``, stance counts ``(N + 1,)`` and the leg-axis ``w`` (1/s^2)
    that carries the weight shared by the stance feet at the nominal COM height."""
    in_contact = (sched.knot_foothold >= 0).T
    count = in_contact.sum(axis=0)
    w = in_contact * (problem.robot.gravity_mps2 / (problem.nominal_com_height_m * count))[None, :]
    return in_contact, count, w
