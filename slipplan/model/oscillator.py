"""The paper's 3D frictional oscillator (section 2) with exact Coulomb friction.

A point mass ``M`` (kg) with displacement ``u = (u1, u2, u3)`` (m) from the rest position of a
linear elastic support (stiffness ``K``, N/m, and damping ``C``, N s/m, both 3x3) is driven by
an applied force ``F(t)`` (N) and may touch the rigid plane ``u3 = 0`` (the rest position lies
on the plane, ``u3 >= 0`` is free space) with friction coefficient ``mu``:

    M u'' + C u' + K u = F(t) + R,

where ``R`` is the reaction of the plane (eq. 1-6): zero in separation; ``R3 > 0`` and
``u' = 0`` with ``|R_t| < mu R3`` in stick; ``R3 > 0`` and ``R_t = -mu R3 u'_t / |u'_t|`` in
slip.

Integration: semi-implicit (symplectic) Euler at impulse level (Moreau's time stepping). Each
step first forms the free velocity ``v_free = v + dt/M (F(t+dt) - C v - K u)``; the contact
problem is then solved *exactly* for the reaction because the step's Delassus operator is the
scalar ``dt/M``:

* contact closes when ``u3 + dt v_free3 <= 0``; then ``u3`` is set to 0 and the normal
  reaction is the impulse that stops the normal motion (inelastic impact);
* stick trial ``R_t = -M v_free_t / dt``; if ``|R_t| < mu R3`` the mass sticks and its
  tangential velocity is **exactly zero** (no regularisation, no creep);
* otherwise it slips: ``R_t = -mu R3 v_free_t / |v_free_t|`` and
  ``v_t = v_free_t (1 - mu R3 dt / (M |v_free_t|))``, which points along ``v_free_t``, so the
  friction force has magnitude ``mu R3`` and opposes the new sliding velocity (eq. 6);
* a free velocity leaving the plane is separation, ``R = 0`` (eq. 1).

Because ``R_t`` and ``v_t`` are parallel and opposite in slip and ``v_t = 0`` in stick, the
friction power ``R_t . v_t`` is never positive, step by step, in floating point too. A trial
exactly on the cone's edge is counted as slip (with zero resulting speed), as everywhere in
slipplan. The scheme is first order; it is stable while ``dt sqrt(k_max / M) < 2``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.model.contact import ContactState

__all__ = ["OscillatorResult", "simulate_oscillator"]

#: Longest simulation accepted (steps), to refuse absurd inputs early.
_MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class OscillatorResult:
    """Time history of :func:`simulate_oscillator`; row ``k`` is time ``k * dt_s``.

    Attributes:
        times_s: Sample times, (T,), s.
        position_m: Displacement ``u``, (T, 3), m.
        velocity_mps: Velocity ``u'``, (T, 3), m/s.
        reaction_n: Reaction of the plane during the step ending at each sample, (T, 3), N
            (zero at t = 0).
        state: :class:`~slipplan.model.contact.ContactState` over that step, (T,) int8.
        limiting: Limiting state: closed with zero reaction, or a stick trial on the cone's
            edge, (T,).
        friction_power_w: ``R_t . u'_t``, (T,), W (never positive).
        friction_work_j: Cumulative work of the friction force, (T,), J (never positive).
        mu: Friction coefficient used.
        mass_kg: Mass used (kg).
    """

    times_s: NDArray
    position_m: NDArray
    velocity_mps: NDArray
    reaction_n: NDArray
    state: NDArray
    limiting: NDArray
    friction_power_w: NDArray
    friction_work_j: NDArray
    mu: float
    mass_kg: float


def simulate_oscillator(
    force_n: Callable[[float], ArrayLike] | ArrayLike,
    *,
    mass_kg: float,
    mu: float,
    duration_s: float,
    dt_s: float = 1e-4,
    stiffness_npm: ArrayLike | None = None,
    damping_nspm: ArrayLike | None = None,
    position0_m: ArrayLike = (0.0, 0.0, 0.0),
    velocity0_mps: ArrayLike = (0.0, 0.0, 0.0),
) -> OscillatorResult:
    """Integrate the frictional oscillator with exact stick and Coulomb slip.

    Args:
        force_n: Applied force ``F(t)`` (N): a callable ``t_s -> (3,)`` or an array of the
            force at every sample, (T, 3) with ``T = round(duration_s / dt_s) + 1``.
        mass_kg: Mass ``M``, > 0 (kg).
        mu: Friction coefficient of the plane, > 0.
        duration_s: Simulated time, > 0 (s).
        dt_s: Time step, > 0 (s).
        stiffness_npm: Support stiffness ``K``, (3, 3), N/m; ``None`` for none.
        damping_nspm: Support damping ``C``, (3, 3), N s/m; ``None`` for none.
        position0_m: Initial displacement, (3,), m; ``u3 >= 0`` (no penetration).
        velocity0_mps: Initial velocity, (3,), m/s.

    Returns:
        An :class:`OscillatorResult`.

    Raises:
        ParameterError: Bad values or shapes, penetration at t = 0, or a step too large for
            the stiffness.
    """
    mass = check_scalar("mass_kg", mass_kg, 0.0, None, low_inclusive=False, unit="kg")
    mu_f = check_scalar("mu", mu, 0.0, None, low_inclusive=False)
    duration = check_scalar("duration_s", duration_s, 0.0, None, low_inclusive=False, unit="s")
    dt = check_scalar("dt_s", dt_s, 0.0, duration, low_inclusive=False, unit="s")
    stiff = _matrix("stiffness_npm", np.zeros((3, 3)) if stiffness_npm is None else stiffness_npm)
    damp = _matrix("damping_nspm", np.zeros((3, 3)) if damping_nspm is None else damping_nspm)
    u = _vector("position0_m", position0_m).copy()
    v = _vector("velocity0_mps", velocity0_mps).copy()
    if u[2] < 0.0:
        raise ParameterError(
            "position0_m", tuple(u), "u3 >= 0 (the mass may not start inside the plane)"
        )
    n_steps = round(duration / dt)
    if n_steps > _MAX_STEPS:
        raise ParameterError("dt_s", dt, f"at least duration_s / {_MAX_STEPS:g} s")
    k_max = float(np.max(np.abs(np.linalg.eigvals(stiff))))
    if dt * np.sqrt(k_max / mass) >= 2.0:
        raise ParameterError(
            "dt_s", dt, f"below 2 sqrt(M / k_max) = {2.0 * np.sqrt(mass / k_max):.3g} s (stability)"
        )
    times = np.arange(n_steps + 1) * dt
    forces = _forces(force_n, times)

    pos = np.zeros((n_steps + 1, 3))
    vel = np.zeros((n_steps + 1, 3))
    reac = np.zeros((n_steps + 1, 3))
    state = np.zeros(n_steps + 1, dtype=np.int8)
    limiting = np.zeros(n_steps + 1, dtype=bool)
    power = np.zeros(n_steps + 1)
    pos[0], vel[0] = u, v
    state[0] = ContactState.SEPARATION
    limiting[0] = u[2] == 0.0
    for k in range(1, n_steps + 1):
        v_free = v + (dt / mass) * (forces[k] - damp @ v - stiff @ u)
        r = np.zeros(3)
        if u[2] + dt * v_free[2] > 0.0:  # leaves (or stays off) the plane: separation
            v_new = v_free
            st = ContactState.SEPARATION
            lim = False
        else:
            v_n = -u[2] / dt  # lands exactly on the plane during this step
            r[2] = mass * (v_n - v_free[2]) / dt
            trial = -(mass / dt) * v_free[:2]
            cap = mu_f * r[2]
            size = float(np.hypot(trial[0], trial[1]))
            v_new = np.empty(3)
            v_new[2] = 0.0
            if r[2] > 0.0 and size < cap:  # stick: exact zero tangential velocity
                r[:2] = trial
                v_new[:2] = 0.0
                st = ContactState.STICK
                lim = False
            elif r[2] > 0.0:  # slip: friction mu R3 against the sliding direction
                speed = float(np.hypot(v_free[0], v_free[1]))
                direction = v_free[:2] / speed
                r[:2] = -cap * direction
                v_new[:2] = v_free[:2] * (1.0 - cap * dt / (mass * speed))
                st = ContactState.SLIP
                lim = size == cap
            else:  # touching with zero reaction: limiting separation
                v_new[:2] = v_free[:2]
                st = ContactState.SEPARATION
                lim = True
        u = u + dt * v_new
        if st != ContactState.SEPARATION or lim:
            u[2] = 0.0
        v = v_new
        pos[k], vel[k], reac[k] = u, v, r
        state[k], limiting[k] = st, lim
        power[k] = r[0] * v[0] + r[1] * v[1]
    work = np.cumsum(power * dt)
    return OscillatorResult(
        times_s=times,
        position_m=pos,
        velocity_mps=vel,
        reaction_n=reac,
        state=state,
        limiting=limiting,
        friction_power_w=power,
        friction_work_j=work,
        mu=mu_f,
        mass_kg=mass,
    )


def _matrix(name: str, value: Any) -> NDArray:
    arr = as_float_array(name, value)
    if arr.shape != (3, 3):
        raise ParameterError(name, f"<array shape {arr.shape}>", "a 3x3 matrix")
    return arr


def _vector(name: str, value: Any) -> NDArray:
    arr = as_float_array(name, value)
    if arr.shape != (3,):
        raise ParameterError(name, f"<array shape {arr.shape}>", "three numbers")
    return arr


def _forces(force_n: Callable[[float], Any] | Any, times: NDArray) -> NDArray:
    if callable(force_n):
        rows = [as_float_array("force_n", force_n(float(t))) for t in times]
        if any(r.shape != (3,) for r in rows):
            raise ParameterError("force_n", "a callable", "a callable returning three numbers (N)")
        return np.array(rows)
    arr = as_float_array("force_n", force_n)
    if arr.shape != (times.size, 3):
        raise ParameterError(
            "force_n",
            f"<array shape {arr.shape}>",
            f"a callable or an array of shape ({times.size}, 3)",
        )
    return arr
