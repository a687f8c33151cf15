"""How far a trailing sole slides where the servo-compliance split leaves its cone.

:mod:`slipplan.verification.compliance` gives the force each position-servoed leg holds in a
double support. A force outside the friction cone does not make a walk slip by itself: the
sole starts to slide, the slide relaxes the legs' springs, and the sole stops once the force
is back on the cone, or lifts off first. The MuJoCo replay's verdict is such a distance (a
stance phase that slides more than :data:`SLIP_MARGIN_M` beyond its high-friction control
run), so this module estimates the distance, not the cone test:

* **Spring.** A slide ``s`` of the trailing sole (a translation in the ground's tangent
  plane, the floor holding its orientation) with the landing sole held and the body free
  changes the trailing sole's force by ``K s``: ``K`` is the tangential block of the two legs
  in series, ``k (K_t^-1 + K_l^-1)^-1`` with the legs' stiffness per unit servo stiffness of
  :func:`~slipplan.verification.compliance.leg_stiffness` and ``k`` the servos' (N m / rad).
  The servos' damping ``c`` makes a damper ``(c / k) K``.
* **Mass.** What slides is the sole with its leg: the leg's inertia seen at the sole with the
  torso held and the sole's orientation held, ``(J^-T M J^-1)`` (translation block), ``M`` the
  leg's joint-space inertia with each joint's reflected rotor inertia added.
* **Friction.** Coulomb's: the sole sticks while the force the ground must give,
  ``f_0 + K s + (c / k) K s'`` (``f_0`` the split's tangential force), is inside
  ``mu f_n``; it slides against ``mu f_n`` otherwise. ``f_n`` (at least 0) is the split's
  normal force or one given: ``verify(double_support="slide")`` gives its own split's, set
  by where the soles' centres of pressure must be, because the compliance split keeps most
  of the load on the trailing sole to the last sample where the MuJoCo replay shares it
  about equally after the landing (README, "Where verify and the replay part"). From the
  touch-down (no slide) to the last sample the sole is planned in contact; there the sole
  lifts off and the slide ends, so a cone exceeded only in the last samples moves the sole
  only as far as the excess accelerates its mass against the spring before it leaves.

On the slope jobs of ``examples/wrench_vs_replay.py`` it estimates 0.3-0.4 mm per double
support up a 10-degree slope at mu 0.25 where the replay's trailing sole slides 0.4-0.8 mm
beyond its control run, and at most 0.4 mm anywhere measured: the legs in series are about
20 kN/m stiff, so a 1 mm slide takes about 20 N over the cone.

The forces, stiffness and mass are interpolated linearly between the samples and the motion
integrated at :data:`SUBSTEP_S`. What it neglects: how a slide changes the normal forces, the
slide's turn about the normal, the body's inertia (the body moves by about half the slide),
and the landing's impact (the split is static).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipplan.robots import NaoModel
from slipplan.verification.compliance import (
    LEG_JOINTS,
    compliance_split,
    leg_stiffness,
    trailing_soles,
)
from slipplan.verification.kinematics import SOLE_FRAMES

__all__ = [
    "ROTOR_INERTIA_KGM2",
    "SERVO_DAMPING_NMS_PER_RAD",
    "SERVO_STIFFNESS_NM_PER_RAD",
    "SLIP_MARGIN_M",
    "SUBSTEP_S",
    "TrailingSlides",
    "slide_path_m",
    "sole_mass_kg",
    "trailing_slides",
]

#: NAO's leg servos' stiffness, N m / rad (the value ``slipplan simulate`` drives them with).
SERVO_STIFFNESS_NM_PER_RAD = 1000.0
#: The servos' damping, N m s / rad (as ``slipplan simulate``).
SERVO_DAMPING_NMS_PER_RAD = 10.0
#: Reflected rotor inertia of every leg joint, kg m^2 (NAO's motors behind 130-200:1 gears;
#: the URDF has none; as ``slipplan simulate``).
ROTOR_INERTIA_KGM2 = 2e-3
#: A slide longer than this is a slip (m): the MuJoCo replay's margin over its control run.
SLIP_MARGIN_M = 1e-3
#: Integration step of the sole's motion (s).
SUBSTEP_S = 1e-4


@dataclass(frozen=True)
class TrailingSlides:
    """The estimated slides of the trailing soles.

    Attributes:
        slide_m: Path the trailing sole has slid since its double support began (T, 2), m;
            NaN where no trailing sole is in a double support after a single support.
        phases: One ``(first sample, last sample, sole, slide m)`` per such double support
            (sole 0 left, 1 right).
    """

    slide_m: NDArray
    phases: tuple[tuple[int, int, int, float], ...]

    @property
    def max_slide_m(self) -> float:
        """The longest slide of any double support (m; 0 without one)."""
        return max((p[3] for p in self.phases), default=0.0)


def sole_mass_kg(nao: NaoModel, q: NDArray) -> NDArray:
    """Each leg's translational inertia at its sole (2, 3, 3), kg, torso and sole
    orientation held, reflected rotor inertia :data:`ROTOR_INERTIA_KGM2` added (torso frame).

    Args:
        nao: The loaded model (torso as the root at the origin).
        q: One configuration (nq,).
    """
    import pinocchio as pin

    model, data = nao.model, nao.data
    inertia = pin.crba(model, data, q)
    pin.computeJointJacobians(model, data, q)
    out = np.empty((2, 3, 3))
    for s, prefix in enumerate("LR"):
        cols = [model.joints[model.getJointId(prefix + j)].idx_v for j in LEG_JOINTS]
        leg = inertia[np.ix_(cols, cols)] + ROTOR_INERTIA_KGM2 * np.eye(len(cols))
        jac = pin.getFrameJacobian(model, data, nao.frame_id(SOLE_FRAMES[s]), pin.WORLD)[:, cols]
        inv = np.linalg.inv(jac)
        out[s] = (inv.T @ leg @ inv)[:3, :3]
    return out


def _tangent_basis(normal: NDArray) -> NDArray:
    """Two unit vectors (3, 2) spanning the plane normal to ``normal`` (3,)."""
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return np.stack([t1, np.cross(n, t1)], axis=1)


def slide_path_m(
    times_s: NDArray,
    force_n: NDArray,
    cap_n: NDArray,
    stiffness_n_per_m: NDArray,
    mass_kg: NDArray,
    damping_s: float,
) -> NDArray:
    """The path a sole slides, from rest at the first time to each time (n,), m.

    The sole (mass ``mass_kg`` (n, 2, 2), kg) hangs on a spring (``stiffness_n_per_m`` (n, 2,
    2), N/m) with a damper ``damping_s`` times it (s); it sticks while the force the ground
    must give, ``force_n + K s + damping_s K s'`` (``force_n`` (n, 2) that force without a
    slide, N), is within ``cap_n`` (n,) N, and slides against ``cap_n`` otherwise (Coulomb).
    All are linear between the times ``times_s`` (n,), s; the motion is integrated
    (semi-implicit Euler, friction implicit in the velocity: the sole sticks in a step when
    the force that stops it within the step is inside the cap, else slides against the cap
    along that force) at :data:`SUBSTEP_S` at most.
    """
    times, force, cap = np.asarray(times_s), np.asarray(force_n), np.asarray(cap_n)
    stiffness, mass, ratio = np.asarray(stiffness_n_per_m), np.asarray(mass_kg), damping_s
    s, v, path = np.zeros(2), np.zeros(2), 0.0
    out = np.zeros(times.size)
    for k in range(times.size - 1):
        steps = max(1, math.ceil((times[k + 1] - times[k]) / SUBSTEP_S))
        dt = (times[k + 1] - times[k]) / steps
        for i in range(steps):
            w = (i + 0.5) / steps
            f0 = (1 - w) * force[k] + w * force[k + 1]
            limit = max((1 - w) * cap[k] + w * cap[k + 1], 0.0)
            spring = (1 - w) * stiffness[k] + w * stiffness[k + 1]
            m = (1 - w) * mass[k] + w * mass[k + 1]
            need = f0 + spring @ (s + ratio * v)
            hold = need - m @ v / dt  # the ground force that stops the sole within the step
            size = math.hypot(hold[0], hold[1])
            if size <= limit:
                new = np.zeros(2)
            else:
                new = v + dt * np.linalg.solve(m, limit * hold / size - need)
            s = s + dt * new
            path += dt * math.hypot(new[0], new[1])
            v = new
        out[k + 1] = path
    return out


def trailing_slides(
    nao: NaoModel,
    q: NDArray,
    times_s: NDArray,
    torso_pose: NDArray,
    com_m: NDArray,
    force_n: NDArray,
    moment_nm: NDArray,
    contacts: NDArray,
    normal: NDArray,
    mu: NDArray,
    *,
    servo_stiffness_nm_per_rad: float = SERVO_STIFFNESS_NM_PER_RAD,
    servo_damping_nms_per_rad: float = SERVO_DAMPING_NMS_PER_RAD,
    normal_force_n: NDArray | None = None,
) -> TrailingSlides:
    """The trailing soles' slides under the servo-compliance split (module docstring).

    Args:
        nao, q, torso_pose, com_m, force_n, moment_nm, contacts: As
            :func:`~slipplan.verification.compliance.compliance_split`.
        times_s: Sample times (T,), s.
        normal: Terrain normal under each sole (T, 2, 3), unit.
        mu: Friction coefficient under each sole (T, 2).
        servo_stiffness_nm_per_rad: The leg servos' stiffness (N m / rad).
        servo_damping_nms_per_rad: Their damping (N m s / rad).
        normal_force_n: Each sole's normal force (T, 2), N, for the friction limit; default
            the servo-compliance split's.
    """
    on = np.asarray(contacts, dtype=bool)
    forces = compliance_split(nao, q, torso_pose, com_m, force_n, moment_nm, on)
    out = np.full(on.shape, np.nan)
    phases = []
    both, held = on[:, 0] & on[:, 1], trailing_soles(on)
    edges = np.flatnonzero(np.diff(both.astype(int)) != 0) + 1
    ratio = servo_damping_nms_per_rad / servo_stiffness_nm_per_rad
    f_normal = (np.einsum("tsi,tsi->ts", forces, normal) if normal_force_n is None
                else np.asarray(normal_force_n, dtype=float))  # fmt: skip
    for run in np.split(np.arange(on.shape[0]), edges):
        if not both[run[0]] or not held[run[0]].any():
            continue
        trailing = int(np.argmax(held[run[0]]))
        path = _run_slide(nao, q, times_s, torso_pose, forces, normal, mu, f_normal, run,
                          trailing, servo_stiffness_nm_per_rad, ratio)  # fmt: skip
        out[run, trailing] = path
        phases.append((int(run[0]), int(run[-1]), trailing, float(path[-1])))
    return TrailingSlides(slide_m=out, phases=tuple(phases))


def _run_slide(
    nao: NaoModel,
    q: NDArray,
    times_s: NDArray,
    torso_pose: NDArray,
    forces: NDArray,
    normal: NDArray,
    mu: NDArray,
    f_normal: NDArray,
    run: NDArray,
    sole: int,
    servo_stiffness: float,
    ratio: float,
) -> NDArray:
    """The path sole ``sole`` slides over the double support ``run`` (samples), m."""
    f_n = f_normal[run, sole]
    f_t = np.linalg.norm(forces[run, sole] - np.einsum("ti,ti->t", forces[run, sole],
                         normal[run, sole])[:, None] * normal[run, sole], axis=1)  # fmt: skip
    if np.all(f_t <= mu[run, sole] * f_n):  # inside the cone throughout: no slide
        return np.zeros(run.size)
    n = run.size
    tangential, cap = np.empty((n, 2)), mu[run, sole] * f_n
    stiffness, mass = np.empty((n, 2, 2)), np.empty((n, 2, 2))
    for i, k in enumerate(run):
        basis = _tangent_basis(normal[k, sole])
        local = torso_pose[k, :3, :3].T @ basis  # tangent plane in the torso frame
        legs = leg_stiffness(nao, q[k])
        series = np.linalg.inv(np.linalg.inv(legs[0]) + np.linalg.inv(legs[1]))
        stiffness[i] = servo_stiffness * local.T @ series[:3, :3] @ local
        mass[i] = local.T @ sole_mass_kg(nao, q[k])[sole] @ local
        tangential[i] = basis.T @ forces[k, sole]
    return slide_path_m(times_s[run], tangential, cap, stiffness, mass, ratio)
