"""The BFC's gains K(t) along a motion whose contacts are removed and added.

A motion with contact events (``bfc.motion.contact_schedule``) changes the reduced model's
contact set: x* and u* stay continuous (``bfc.motion.reference``), and so must the gains.
At each time t of a grid (every `time_step` s, plus every phase boundary) this module
designs the static BFC (eqs. 14–22) at the quasi-static equilibrium of the contacts in
the model at t, under the schedule's prescribed wrenches, with the CoM at p(t), on the
sub-model of those contacts (Q, P and W restricted to their blocks), and embeds its gain
in the full (6n × (12 + 12n)) layout with zero rows and columns for the contacts out of
the model. While a contact switches (releasing or joining, blend β from 0 to 1) the gain
is the blend

    K(t) = (1 − β) K_with(t) + β K_without(t) + β K_free,j,

so that K is continuous across the switch; K(t) is linear between grid points.

K_free,j is the free-contact task: the rows of contact j's acceleration (eq. 7, in the
CoM frame) track its reference pose, a PD of stiffness ω² and damping 2ω on its block of
y^Δ (eq. 16). The blend W scales the pose errors of y^Δ by (1 − w) when the F/T reads no
force (z^Δ = 0), so the pose columns are ω²/(1 − w); on a touching contact the force part
of y^Δ, w z^Δ, makes the free contact yield to the load it meets, as an admittance. The
task is in the world: the contact's world error is, to first order,

    e_W = e_com + R* e_rel − S(ℓ) e_Ω,   ℓ = R* p*_rel (the CoM-to-contact lever, world),

so its rows also read the CoM's position, velocity, orientation and angular velocity errors
(rotated into the CoM frame by R*ᵀ). Without them the free foot follows the CoM's error: on scenario
(f) the believed stiffness (−20 %) leaves the CoM 6.3 mm high in single support, and a
foot tracking 5 mm below its site relative to the CoM hung 1.3 mm above the ground; and
without the orientation columns the base's tilt in single support (a few mrad, on a
0.8 m lever) put the foot down 3.7 mm from its site.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from bfc_drake.bfc.design import blended_system
from bfc_drake.bfc.linearization import blend_jacobian_analytic, linearize_analytic
from bfc_drake.bfc.load_weighted_split import load_scheduled_input_weights
from bfc_drake.bfc.model import _NC, _NCOM, ReducedModel, state_from_world
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.bfc.motion.tvlqr import BlendedLqrWeights
from bfc_drake.math.lqr import continuous_lqr
from bfc_drake.math.so3 import skew

__all__ = ["TransitionGains", "free_contact_gain", "embed_gain", "sub_model_design", "FREE_CONTACT_FREQUENCY"]

FREE_CONTACT_FREQUENCY = 10.0  # rad/s: the free-contact task's natural frequency (critically damped)


def _state_columns(idx) -> np.ndarray:
    blocks = [np.arange(_NCOM + _NC * i, _NCOM + _NC * (i + 1)) for i in idx]
    return np.concatenate([np.arange(_NCOM)] + blocks)


def _input_rows(idx) -> np.ndarray:
    return np.concatenate([np.arange(6 * i, 6 * i + 6) for i in idx])


def sub_model_design(reference: MotionReference, weights: BlendedLqrWeights, idx, com, positions,
                     rotations, wrenches=None) -> SimpleNamespace:
    """The static design (eqs. 14–22) of the sub-model of contacts `idx` at rest with the CoM at
    `com` and the contacts at (positions, rotations) (all n of them, (n, 3) and (n, 3, 3)):
    A_y, B_y, K, N, x_star, model, P and Q (what ``bfc.mpc.horizon_prediction`` reads).
    `wrenches` (n, 6): the contacts' loads there, for the reference's `load_weighting` input
    power (``load_weighted_split.load_scheduled_input_weights``); None: P as the static design's."""
    m = reference.model
    idx = list(idx)
    sub = ReducedModel(m.mass, m.inertia, [m.contacts[i] for i in idx], m.rest_positions[idx],
                       m.rest_rotations[idx], m.gravity)
    xs = state_from_world(com, np.zeros(3), reference.base_rotation, np.zeros(3), positions[idx],
                          rotations[idx])
    cols, rows = _state_columns(idx), _input_rows(idx)
    A, B = linearize_analytic(sub, xs)
    M = blend_jacobian_analytic(sub, xs)
    N, A_y, B_y = blended_system(A, B, M, weights.w_diag[cols])
    Q, P = weights.Q[np.ix_(cols, cols)], weights.P[np.ix_(rows, rows)]
    if wrenches is not None:
        P = load_scheduled_input_weights(P, np.asarray(wrenches)[idx], rotations[idx],
                                         reference.base_rotation, getattr(reference, "load_weighting", None))
    K, _ = continuous_lqr(A_y, B_y, Q, P)
    return SimpleNamespace(A_y=A_y, B_y=B_y, K=K, N=N, x_star=xs, model=sub, P=P, Q=Q)


def embed_gain(K_sub: np.ndarray, idx, n: int) -> np.ndarray:
    """The sub-model's gain (6k × (12 + 12k)) for contacts `idx` in the full layout for n contacts."""
    K = np.zeros((6 * n, _NCOM + _NC * n))
    K[np.ix_(_input_rows(idx), _state_columns(idx))] = K_sub
    return K


def free_contact_gain(n: int, j: int, w_diag, frequency: float = FREE_CONTACT_FREQUENCY,
                      base_rotation=None, lever=None) -> np.ndarray:
    """K_free,j (module docstring): contact j's rows, a critically damped PD on its block of y^Δ,
    and with `base_rotation` R* on the CoM's errors (its world error), with `lever` ℓ (world,
    CoM to contact) on the base orientation's too."""
    w = np.asarray(w_diag, float)[_NCOM + _NC * j:_NCOM + _NC * (j + 1)]
    if np.any(w[0:6] >= 1.0):
        raise ValueError(f"contact {j}: a blend weight of 1 leaves no pose error to track (W = {w[0:6]})")
    kp, kd = frequency ** 2, 2.0 * frequency
    K = np.zeros((6 * n, _NCOM + _NC * n))
    c = _NCOM + _NC * j
    for r in range(3):
        K[6 * j + r, c + r] = kp / (1.0 - w[r])           # position
        K[6 * j + r, c + 6 + r] = kd                      # linear velocity
        K[6 * j + 3 + r, c + 3 + r] = kp / (1.0 - w[3 + r])  # orientation
        K[6 * j + 3 + r, c + 9 + r] = kd                  # angular velocity
    if base_rotation is not None:
        RT = np.asarray(base_rotation, float).T
        K[6 * j:6 * j + 3, 0:3] = kp * RT
        K[6 * j:6 * j + 3, 3:6] = kd * RT
        if lever is not None:
            turn = -RT @ skew(np.asarray(lever, float))
            K[6 * j:6 * j + 3, 6:9] = kp * turn
            K[6 * j:6 * j + 3, 9:12] = kd * turn
    return K


class TransitionGains:
    """K(t) on a time grid along a reference with a contact schedule (module docstring)."""

    def __init__(self, reference: MotionReference, weights: BlendedLqrWeights, time_step: float = 0.05,
                 free_frequency: float = FREE_CONTACT_FREQUENCY):
        if reference.schedule is None:
            raise ValueError("TransitionGains needs a reference with a contact schedule")
        if not time_step > 0:
            raise ValueError(f"time_step must be > 0 s, got {time_step}")
        t0 = time.perf_counter()
        self.reference = reference
        self.weights = weights
        self.free_frequency = float(free_frequency)
        model = reference.model
        self._n = model.n_contacts
        end = reference.end_time
        grid = np.arange(0.0, end + 0.5 * time_step, time_step)
        extra = [b for b in reference.breakpoints if 0.0 <= b <= end]
        # Both sides of each phase boundary (a phase starts at its boundary).
        extra += [b - 1e-6 for b in reference.schedule.breakpoints if 0.0 < b <= end]
        self.times = np.unique(np.concatenate([grid, extra]))
        self._cache: dict[tuple, np.ndarray] = {}
        self._K = np.stack([self._gain_at(t) for t in self.times])
        self.n_designs = len(self._cache)
        self.build_time_s = time.perf_counter() - t0

    def _design(self, idx, com, positions, rotations, wrenches=None) -> np.ndarray:
        key = (tuple(idx), tuple(np.round(np.concatenate([com, positions[idx].ravel(),
                                                          rotations[idx].ravel()]), 10)))
        if wrenches is not None:  # the loads set the input weights (`sub_model_design`)
            key = (*key, tuple(np.round(np.asarray(wrenches)[idx, 2], 10)))
        if key in self._cache:
            return self._cache[key]
        design = sub_model_design(self.reference, self.weights, idx, com, positions, rotations, wrenches)
        K = embed_gain(design.K, idx, self._n)
        self._cache[key] = K
        return K

    def _gain_at(self, t: float) -> np.ndarray:
        ref = self.reference
        n = self._n
        phases = ref.schedule.phases(t)
        com = ref.path.position(t)
        s, loads = ref.quasi_static_deflection(com, None, t=t)
        pos, rot = ref.contact_poses(s, t)
        in_model = [i for i in range(n) if phases[i].in_model]
        # The loads weigh the inputs only with the reference's load weighting (else the key and
        # the design are the static design's, as before).
        loads = loads if getattr(ref, "load_weighting", None) is not None else None
        K = self._design(in_model, com, pos, rot, loads)
        for j in range(n):
            beta = phases[j].beta
            if beta <= 0.0:
                continue
            if phases[j].in_model:  # releasing or joining: blend toward the design without it
                without = self._design([i for i in in_model if i != j], com, pos, rot, loads)
                K = (1.0 - beta) * K + beta * without
            K = K + beta * free_contact_gain(n, j, self.weights.w_diag, self.free_frequency,
                                             ref.base_rotation, pos[j] - com)
        return K

    def gain(self, t: float) -> np.ndarray:
        """K(t), linear between the grid's points, held outside."""
        ts = self.times
        if t <= ts[0]:
            return self._K[0].copy()
        if t >= ts[-1]:
            return self._K[-1].copy()
        k = int(np.searchsorted(ts, t, side="right") - 1)
        a = (t - ts[k]) / (ts[k + 1] - ts[k])
        return (1.0 - a) * self._K[k] + a * self._K[k + 1]
