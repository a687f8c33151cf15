"""Contact states of a point on a rigid plane (section 2, eq. 1-6).

A point contact has a normal gap ``u_n`` (m, positive = open), a velocity ``u_dot`` (m/s) and
a reaction ``R`` (N) exerted by the plane on the body. With ``R_n = R . n`` and ``R_t`` the
part of ``R`` in the plane, the paper defines

* **separation** (eq. 1): ``u_n >= 0`` and ``R = 0``; with ``u_n = 0`` this is the *limiting*
  state of separation;
* **stick** (eq. 2-4): ``u_n = 0``, ``u_dot = 0``, ``R_n > 0`` and ``|R_t| < mu R_n``;
* **slip** (eq. 5-6): ``u_n = 0``, ``R_n > 0`` and ``R_t = -mu R_n v_t / |v_t|``.

:func:`classify_contact` decides from gap and reaction first, then velocity: a contact that is
closed (``u_n <= gap_tol_m``) and pushed (``R_n > 0``) is STICK when it does not move
(``|u_dot| <= velocity_tol_mps``) and its reaction is strictly inside the cone, otherwise SLIP
(moving, or at rest with a reaction on or outside the cone's edge: the strict ``<`` of eq. 4
makes the edge a limiting state, counted as SLIP, as in :mod:`slipplan.model.stance`). Anything else
is SEPARATION. ``limiting`` flags the two limiting states the paper names: a closed contact
with zero normal reaction, and a contact at rest with its reaction on the cone's edge (within
``cone_rtol``). ``admissible`` says whether the data obey the law of the state found (eq. 1:
R = 0; eq. 4: inside the cone; eq. 6: on the edge, opposing the sliding velocity).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_range, check_scalar
from slipplan.errors import ParameterError
from slipplan.model.stance import unit_normals

__all__ = ["ContactClassification", "ContactState", "classify_contact", "contact_states"]


class ContactState(enum.IntEnum):
    """State of a contact (section 2.1)."""

    SEPARATION = 0
    STICK = 1
    SLIP = 2


@dataclass(frozen=True)
class ContactClassification:
    """Result of :func:`classify_contact`; arrays of shape ``(...)`` of the contacts.

    Attributes:
        state: :class:`ContactState` values (int8).
        limiting: Limiting state: closed with ``R = 0``, or at rest on the cone's edge.
        utilisation: ``|R_t| / (mu R_n)``; ``inf`` where ``R_n <= 0``.
        normal_reaction_n: ``R_n = R . n`` (N).
        tangential_reaction_n: ``|R_t|`` (N).
        sliding_speed_mps: ``|v_t|``, speed in the plane (m/s).
        admissible: The reaction obeys the law of the state (eq. 1, 4 or 6) within tolerance.
    """

    state: NDArray
    limiting: NDArray
    utilisation: NDArray
    normal_reaction_n: NDArray
    tangential_reaction_n: NDArray
    sliding_speed_mps: NDArray
    admissible: NDArray


def contact_states(closed: NDArray, pushed: NDArray, at_rest: NDArray, inside: NDArray) -> NDArray:
    """The decision of :func:`classify_contact` from its four conditions (int8 states).

    Args:
        closed: Gap within the tolerance.
        pushed: Normal reaction ``R_n > 0``.
        at_rest: Speed within the tolerance.
        inside: ``|R_t| < mu R_n`` (strictly inside the cone).
    """
    stick = at_rest & inside
    # closed & pushed: STICK (1) or SLIP (2); otherwise SEPARATION (0).
    return ((closed & pushed) * (2 - stick.astype(np.int8))).astype(np.int8)


def classify_contact(
    gap_m: ArrayLike,
    velocity_mps: ArrayLike,
    reaction_n: ArrayLike,
    mu: ArrayLike,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    *,
    gap_tol_m: float = 1e-6,
    velocity_tol_mps: float = 1e-6,
    cone_rtol: float = 1e-9,
) -> ContactClassification:
    """Classify point contacts as SEPARATION, STICK or SLIP (eq. 1-6), vectorised.

    Args:
        gap_m: Normal gap ``u_n`` (...), m; positive is open.
        velocity_mps: Contact point velocity (..., 3), m/s.
        reaction_n: Reaction of the plane on the body (..., 3), N.
        mu: Friction coefficient, > 0, scalar or (...).
        normal: Unit normal of the plane, (3,) or (..., 3); normalised here.
        gap_tol_m: A gap up to this value counts as closed (m).
        velocity_tol_mps: A speed up to this value counts as rest (m/s).
        cone_rtol: Relative tolerance of "on the cone's edge" for ``limiting`` and of the
            slip law for ``admissible``.

    Returns:
        A :class:`ContactClassification`.

    Raises:
        ParameterError: Non-finite input, wrong shapes, mu <= 0 or negative tolerances.
    """
    gap = as_float_array("gap_m", gap_m)
    vel = as_float_array("velocity_mps", velocity_mps, shape=(3,))
    reac = as_float_array("reaction_n", reaction_n, shape=(3,))
    mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)
    tol_g = check_scalar("gap_tol_m", gap_tol_m, 0.0, None, unit="m")
    tol_v = check_scalar("velocity_tol_mps", velocity_tol_mps, 0.0, None, unit="m/s")
    rtol = check_scalar("cone_rtol", cone_rtol, 0.0, 1.0)
    try:
        shape = np.broadcast_shapes(gap.shape, vel.shape[:-1], reac.shape[:-1], mu_arr.shape)
    except ValueError as exc:
        raise ParameterError(
            "gap_m/velocity_mps/reaction_n/mu",
            f"shapes {gap.shape}, {vel.shape}, {reac.shape}, {mu_arr.shape}",
            "gap (...), velocity and reaction (..., 3), mu scalar or (...)",
        ) from exc
    nrm = unit_normals("normal", normal, (*shape, 3))
    vel = np.broadcast_to(vel, (*shape, 3))
    reac = np.broadcast_to(reac, (*shape, 3))
    gap = np.broadcast_to(gap, shape)
    mu_b = np.broadcast_to(mu_arr, shape)

    r_n = np.sum(reac * nrm, axis=-1)
    r_t_vec = reac - r_n[..., None] * nrm
    r_t = np.sqrt(np.sum(r_t_vec * r_t_vec, axis=-1))
    v_n = np.sum(vel * nrm, axis=-1)
    v_t_vec = vel - v_n[..., None] * nrm
    v_t = np.sqrt(np.sum(v_t_vec * v_t_vec, axis=-1))
    speed = np.sqrt(np.sum(vel * vel, axis=-1))
    cap = mu_b * r_n  # the cone's radius at this normal reaction

    closed = gap <= tol_g
    pushed = r_n > 0.0
    at_rest = speed <= tol_v
    inside = r_t < cap
    on_edge = pushed & (np.abs(r_t - cap) <= rtol * cap)

    state = contact_states(closed, pushed, at_rest, inside)
    in_contact = closed & pushed

    r_norm = np.sqrt(np.sum(reac * reac, axis=-1))
    r_scale = np.maximum(r_norm, 1.0)
    no_reaction = r_norm <= rtol * r_scale
    limiting = (closed & (gap >= -tol_g) & no_reaction) | (in_contact & at_rest & on_edge)

    # Slip law (eq. 6): R_t = -mu R_n v_t / |v_t| (checked when the contact slides).
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = v_t_vec / np.where(v_t > 0.0, v_t, 1.0)[..., None]
    slip_law = np.linalg.norm(r_t_vec + cap[..., None] * direction, axis=-1) <= rtol * np.maximum(
        cap, 1.0
    )
    admissible = np.where(
        state == ContactState.SEPARATION,
        no_reaction & (gap >= -tol_g),
        np.where(
            state == ContactState.STICK,
            np.abs(v_n) <= tol_v,
            (gap >= -tol_g)
            & (np.abs(v_n) <= tol_v)
            & (((v_t > tol_v) & slip_law) | (at_rest & on_edge)),
        ),
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        utilisation = np.where(pushed, r_t / np.where(pushed, cap, 1.0), np.inf)
    return ContactClassification(
        state=state,
        limiting=limiting,
        utilisation=utilisation,
        normal_reaction_n=r_n,
        tangential_reaction_n=r_t,
        sliding_speed_mps=v_t,
        admissible=admissible,
    )
