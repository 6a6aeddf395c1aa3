"""Static equilibrium of the reduced model (paper §IV.A): the desired wrenches and x*.

``distribute_wrenches`` chooses the contact wrenches that hold the robot still
within friction, CoP and yaw limits (a DAQP QP); ``static_equilibrium`` derives the
contacts' rest poses that make x* an equilibrium of the contact law (eqs. 4–5) and
returns the model, x* and u* = 0 around which the controller is linearized (eq. 14).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import daqp
import numpy as np

from bfc_drake.bfc.errors import EquilibriumError, InfeasibleWrenchError
from bfc_drake.bfc.model import ReducedContact, ReducedModel, ReducedState, _check_rotation, state_from_world
from bfc_drake.math.constants import GRAVITY_VECTOR
from bfc_drake.math.so3 import exp_so3, skew

__all__ = ["Equilibrium", "DEFAULT_WRENCH_WEIGHTS", "distribute_wrenches", "split_limits",
           "static_equilibrium"]


@dataclass
class Equilibrium:
    """Static equilibrium (§IV.A): model with rest poses, x*, u* = 0, desired wrenches (n, 6)."""

    model: ReducedModel
    x_star: ReducedState
    u_star: np.ndarray
    wrenches_local: np.ndarray
    wrenches_world: np.ndarray


DEFAULT_WRENCH_WEIGHTS = (1e4, 1e4, 1.0, 1.0, 1.0, 1.0)


def distribute_wrenches(mass: float, com_position, contacts: Sequence[ReducedContact],
                        weights=None, gravity=GRAVITY_VECTOR, applied_wrench=None,
                        extra_limits=None) -> np.ndarray:
    """Desired contact wrenches (docs/modelling_notes.md §3), each in its contact frame, (n, 6).

    Minimizes Σ w_iᵀ diag(weights) w_i subject to Σ f + m g = 0 and
    Σ (p_c − p_com) × f + t = 0 (world), the friction pyramid |f_x|, |f_y| ≤ μ f_z,
    the CoP rectangle |t_x| ≤ Y f_z, |t_y| ≤ X f_z, the yaw limit |t_z| ≤ torsion_mu f_z
    and f_z ≥ f_min, solved with daqp.
    The default weights (1e4 on tangential forces) prefer CoP shifts to friction.
    `applied_wrench`: (force, torque about the CoM), world, that other contacts already
    exert (a contact whose wrench is prescribed, ``bfc.motion.contact_schedule``); these
    contacts carry the rest. `extra_limits`: (A, lower, upper), more rows lower ≤ A F ≤ upper
    (``bfc.load_weighted_split``'s friction margin).
    Raises InfeasibleWrenchError when no distribution exists.
    """
    n = len(contacts)
    nv = 6 * n
    wts = np.broadcast_to(np.asarray(DEFAULT_WRENCH_WEIGHTS if weights is None else weights, float),
                          (n, 6)).reshape(-1)
    if np.any(wts <= 0):
        raise ValueError("wrench weights must be positive")
    H = np.diag(wts)
    c = np.asarray(com_position, float)
    g = np.asarray(gravity, float)
    Aeq = np.zeros((6, nv))
    for i, ct in enumerate(contacts):
        Rc = ct.rotation
        Aeq[0:3, 6 * i:6 * i + 3] = Rc
        Aeq[3:6, 6 * i:6 * i + 3] = skew(ct.position - c) @ Rc
        Aeq[3:6, 6 * i + 3:6 * i + 6] = Rc
    beq = np.concatenate([-mass * g, np.zeros(3)])
    if applied_wrench is not None:
        beq = beq - np.asarray(applied_wrench, float).reshape(6)
    limits, lo, hi = split_limits(contacts)
    if extra_limits is not None:
        rows, extra_lo, extra_hi = extra_limits
        limits = np.vstack([limits, rows])
        lo = np.concatenate([lo, extra_lo])
        hi = np.concatenate([hi, extra_hi])
    A = np.vstack([Aeq, limits])
    bu = np.concatenate([beq, hi])
    bl = np.concatenate([beq, lo])
    sense = np.concatenate([np.full(6, 5), np.zeros(len(lo))]).astype(np.int32)
    sol, _, flag, _ = daqp.solve(H, np.zeros(nv), A, bu, bl, sense)
    if flag != 1:
        raise InfeasibleWrenchError(
            f"no contact wrench distribution balances gravity within the friction and CoP limits "
            f"(daqp exit flag {flag}); check contact placements, mu and half_size")
    return np.asarray(sol, float).reshape(n, 6)


def split_limits(contacts: Sequence[ReducedContact]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inequality rows of ``distribute_wrenches`` for `contacts` (anything with `mu`,
    `half_size`, `f_min`, `torsion_mu`): (A (11 n, 6 n), lower, upper), 11 rows per contact
    (f_z ≥ f_min, the friction pyramid, the CoP rectangle, the yaw limit), ±1e30 for no
    bound. They depend on the contacts' limits alone: built once per set of limits (a
    motion's reference splits tens of thousands of times over the same contacts); the
    arrays are shared, read-only."""
    return _split_limits(tuple((float(ct.mu), *(float(h) for h in ct.half_size), float(ct.f_min),
                                float(ct.torsion_mu)) for ct in contacts))


@functools.lru_cache(maxsize=64)
def _split_limits(limits: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nv = 6 * len(limits)
    big = 1e30
    rows, lo, hi = [], [], []
    for i, (mu, X, Y, f_min, torsion_mu) in enumerate(limits):
        o = 6 * i
        for coef, lb, ub in (
            ({o + 2: 1.0}, f_min, big),
            ({o + 0: 1.0, o + 2: -mu}, -big, 0.0), ({o + 0: 1.0, o + 2: mu}, 0.0, big),
            ({o + 1: 1.0, o + 2: -mu}, -big, 0.0), ({o + 1: 1.0, o + 2: mu}, 0.0, big),
            ({o + 3: 1.0, o + 2: -Y}, -big, 0.0), ({o + 3: 1.0, o + 2: Y}, 0.0, big),
            ({o + 4: 1.0, o + 2: -X}, -big, 0.0), ({o + 4: 1.0, o + 2: X}, 0.0, big),
            ({o + 5: 1.0, o + 2: -torsion_mu}, -big, 0.0),
            ({o + 5: 1.0, o + 2: torsion_mu}, 0.0, big),
        ):
            row = np.zeros(nv)
            for k, v in coef.items():
                row[k] = v
            rows.append(row)
            lo.append(lb)
            hi.append(ub)
    out = (np.array(rows).reshape(len(rows), nv), np.array(lo, float), np.array(hi, float))
    for a in out:
        a.flags.writeable = False
    return out


def static_equilibrium(mass: float, inertia, com_position, base_rotation,
                       contacts: Sequence[ReducedContact], desired_wrenches=None,
                       wrench_weights=None, gravity=GRAVITY_VECTOR) -> Equilibrium:
    """Static equilibrium x* and the rest poses that make it one (docs/modelling_notes.md §3).

    The desired wrenches (contact frames, (n, 6)) come from ``distribute_wrenches``
    unless supplied. Rest poses follow from the contact law at zero velocity:
    p_cr = p_c + R_c K_fp⁻¹ f_l and Θ(R_crᵀ R_c) = −K_tp⁻¹ t_l (|·| ≤ 1 required).
    """
    contacts = tuple(contacts)
    n = len(contacts)
    R = _check_rotation("base_rotation", base_rotation)
    c = np.asarray(com_position, float).reshape(3)
    g = np.asarray(gravity, float)
    if desired_wrenches is None:
        wl = distribute_wrenches(mass, c, contacts, wrench_weights, g)
    else:
        wl = np.asarray(desired_wrenches, float).reshape(n, 6)
        fw = np.stack([ct.rotation @ wl[i, :3] for i, ct in enumerate(contacts)])
        tw = np.stack([ct.rotation @ wl[i, 3:] for i, ct in enumerate(contacts)])
        pos = np.stack([ct.position for ct in contacts])
        res = np.concatenate([fw.sum(0) + mass * g, (np.cross(pos - c, fw) + tw).sum(0)])
        if np.abs(res).max() > 1e-6 * mass * np.linalg.norm(g):
            raise EquilibriumError(f"supplied wrenches do not balance gravity about the CoM: "
                                   f"residual (force, torque) = {res}")
    rest_p = np.empty((n, 3))
    rest_R = np.empty((n, 3, 3))
    for i, ct in enumerate(contacts):
        rest_p[i] = ct.position + ct.rotation @ np.linalg.solve(ct.K_fp, wl[i, :3])
        sigma = -np.linalg.solve(ct.K_tp, wl[i, 3:])
        s = np.linalg.norm(sigma)
        if s >= 1.0:
            raise EquilibriumError(f"contact {ct.name}: torque {wl[i, 3:]} needs |Θ| = {s:.3f} ≥ 1 "
                                   "under K_tp; the axis-sine law cannot produce it")
        phi = np.zeros(3) if s == 0 else np.arcsin(s) * sigma / s
        rest_R[i] = ct.rotation @ exp_so3(phi).T  # E = R_crᵀ R_c = exp(S(φ))
    model = ReducedModel(mass, inertia, contacts, rest_p, rest_R, g)
    x_star = state_from_world(c, np.zeros(3), R, np.zeros(3),
                              np.stack([ct.position for ct in contacts]),
                              np.stack([ct.rotation for ct in contacts]))
    ww = np.concatenate([np.stack([ct.rotation @ wl[i, :3] for i, ct in enumerate(contacts)]),
                         np.stack([ct.rotation @ wl[i, 3:] for i, ct in enumerate(contacts)])], axis=1)
    return Equilibrium(model, x_star, np.zeros(6 * n), wl, ww)
