"""`InternalForceRegulator`: an explicit handle on the internal contact wrenches (beyond the paper).

The torque layer (eq. 2) feeds −Jᵀ F back. With F = F_measured, the internal part of
the measured wrenches (the part the net wrench cannot see, `bfc/internal_forces.py`) is
re-applied every tick: in a closed chain on stiction the next internal wrench is the
last one plus the controller's and the sensor noise's increments, an integrator
that random-walks (±240 N between the feet of scenario (a)); with regularized
friction the creep closes that integrator into an unstable loop (docs/results/contacts.md,
"Tangential contact models"). This system replaces the internal part:

    F = (I − P) F_m + P F_d + P z,      z ← sat(z + k_i·δt·P (F_d − F_m)),

with P = `internal_projector` of the current contact poses (null(G), torques weighed
as τ/ℓ), F_m the measured wrenches and F_d a distribution of the *measured* net
wrench G F_m over the contacts with the least internal wrench that keeps each
contact inside shrunk limits (friction pyramid with a margin, CoP region shrunk by a
margin, yaw, f_z ≥ f_min): `internal_forces.least_internal_distribution`, a DAQP QP
with the net wrench as an equality. Without active limits P F_d = 0: the joints
squeeze nothing.

Per tick (`internal_forces.InternalDistribution`, built in the constructor for the
limits): the QP's limit rows are constant; P comes from a 6 × 6 solve on the grasp map
(G̃ G̃ᵀ, of full rank); and where the closed form (I − P) F_m + P F_a meets every limit
(the common case: no limit binds) it is the QP's solution and DAQP is not called.

The net part is the measured one, so the floating-base rows of eq. (2) and the base
acceleration the QP derives from them are unchanged; only the squeeze the joints apply
changes. z, a bounded integral of the internal error, corrects what the other torque
terms add to the internal wrench.

Inputs: `measured_wrenches` (6n, (f, τ) per contact in its contact frame),
`contact_states` (the estimator's, 18n: poses in the CoM frame; null(G) does not
depend on the frame or the moment point). Output: `regulated_wrenches` (6n), for the
torque layer's `contact_wrenches`. Where no split of the measured net wrench fits
the limits, F_d = (I − P) F_m (no internal wrench at all) for that tick, or with
`infeasible_fallback: nearest_measured` the wrenches nearest F_m with f_z ≥ f_min, with an
event (`events(context)`); with `soft_limits` ρ > 0 the friction, CoP and yaw rows are soft at
an exact penalty (`InternalDistribution.solve`), so that F_d moves continuously through the
ticks where the limits stop fitting (the fallbacks then only where the floors do not fit);
unloaded contacts (Σ f_z below n·f_min: before the first plant step, or in the air) pass F_m
through (the paper's eq. 2), without one.

With a moving anchor (a moving reference's wrenches), a contact the anchor unloads (a
contact being removed or added, `bfc.motion.contact_schedule`) keeps f_z ≥ min(f_min, ½ its
anchor's f_z) in the distribution, so that its internal force stays regulated down to the
model switch; a contact the anchor does not load at all (removed, in the air) leaves the
distribution: its F is its measured wrench, and the others share the rest of the net wrench.
(Passing an unloading contact's measured wrench through instead let the internal force
random-walk as with eq. (2): 140 N of squeeze on scenario (f)'s right foot at 10 N of load.)
"""

import itertools
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from bfc_drake.bfc.internal_forces import (
    INTERNAL_WRENCH_LENGTH,
    InternalDistribution,
    InternalForceConfig,
)
from bfc_drake.robot.record import ContactSpec
from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.sensors import CONTACT_STATE_SIZE

LIMIT_TOLERANCE = 1e-6  # N: a soft distribution beyond its limits by more than this is reported


class InternalForceRegulator(LeafSystem):
    """Measured net wrench, distributed internal wrench: the F of eq. (2)."""

    def __init__(self, contacts: Sequence[ContactSpec], contact_friction: dict, period: float,
                 config: InternalForceConfig, length: float = INTERNAL_WRENCH_LENGTH, anchor=None,
                 moving_anchor: bool = False, load_weighting=None):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order (their faces).
        `anchor`: F_a, (n, 6) contact-frame wrenches whose internal part F_d keeps (the
        scenario's `split: min_friction`: its static min_friction split, the BFC's x*
        wrenches); None, the least internal wrench (`split: least_norm`).
        `moving_anchor`: F_a is read every tick from the input `anchor_wrenches` (6n;
        a moving reference's wrenches, `MotionReferenceSource.reference_wrenches`).
        `load_weighting`: a `bfc.load_weighted_split.LoadWeighting` with a threshold: the net
        part (I − P) F_m is split with each contact's tangential forces weighted by the load
        scale s(f_z) of the anchor's normal forces (of the measured ones without an anchor),
        so that a light contact takes less of the measured net tangential force; None or no
        threshold: the least-norm net part (as before)."""
        super().__init__()
        self._weighting = (load_weighting if load_weighting is not None and load_weighting.threshold > 0.0
                           else None)
        self._anchor = None if anchor is None else np.asarray(anchor, float).reshape(-1).copy()
        self._names = [c.name for c in contacts]
        n = len(self._names)
        self._n = n
        self._config = config
        self._period = period
        self._length = length
        self._limits = []
        for spec in contacts:
            hx, hy = spec.half_size
            self._limits.append((contact_friction[spec.name] * (1.0 - config.friction_margin),
                                 max(hx - config.cop_margin, 1e-3), max(hy - config.cop_margin, 1e-3)))
        # The distribution's rows depend only on the limits: built here, once for all the
        # contacts and, with a moving anchor, once for every set of them that the anchor
        # can leave loaded (`_subset_target`), with that set's wrench indices.
        self._distribution = InternalDistribution(self._limits, length)
        self._subsets = {}
        if moving_anchor:
            for k in range(1, n + 1):
                for keep in itertools.combinations(range(n), k):
                    cols = np.concatenate([np.arange(6 * i, 6 * i + 6) for i in keep])
                    dist = (self._distribution if k == n else
                            InternalDistribution([self._limits[i] for i in keep], length))
                    self._subsets[keep] = (dist, cols, np.ix_(cols, cols))
        lim = config.integral_limit
        self._z_max = np.tile(np.r_[np.full(3, lim), np.full(3, lim * length)], n)
        self._log = SystemEventLog(self, "InternalForceRegulator")
        self._fallback_note = (
            "the distribution of the soft limits, beyond them as little as their penalty allows"
            if config.soft_limits > 0.0 else
            "the wrenches nearest the measured ones with f_z >= f_min"
            if config.infeasible_fallback == "nearest_measured" else
            "the least internal wrench (I - P) F_measured")
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * n)
        self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * n)
        self._anchor_in = self.DeclareVectorInputPort("anchor_wrenches", 6 * n) if moving_anchor else None
        self._z = self.DeclareDiscreteState(6 * n)
        # F_m + P (F_d − F_m) and P (F_d − F_m), once per tick for the output and the update.
        self._target = self.DeclareCacheEntry(
            "internal_target",
            ValueProducer(
                allocate=lambda: AbstractValue.Make((np.zeros(6 * n), np.zeros(6 * n), np.eye(6 * n))),
                calc=lambda c, v: v.set_value(self._calc_target(c))),
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )
        if config.integral_gain > 0:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                period, 0.0,
                lambda context, state: self._integrate(context, state.get_mutable_discrete_state()))
        self.DeclareVectorOutputPort(
            "regulated_wrenches", 6 * n, self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket()},
        )

    def _poses(self, context):
        x = np.asarray(self._contacts_in.Eval(context)).reshape(self._n, CONTACT_STATE_SIZE)
        return x[:, 0:3].copy(), x[:, 3:12].reshape(self._n, 3, 3).copy()

    def events(self, context) -> list[dict]:
        """The run's events (infeasible distributions) in `context` (this system's)."""
        return self._log.events(context)

    def split(self, F_m: np.ndarray, positions, rotations, anchor=None):
        """F_d: the measured net wrench with the least internal wrench inside the limits
        (`least_internal_distribution`), or, with an anchor (`anchor`, else the
        constructor's), the internal wrench nearest the anchor's; None if the limits
        cannot hold it."""
        anchor = self._anchor if anchor is None else anchor
        return self._distribution.solve(F_m, positions, rotations, self._config.min_normal_force, anchor)

    def target(self, F_m: np.ndarray, positions, rotations, anchor=None):
        """(F_m + P (F_d − F_m), P (F_d − F_m), P): the regulated wrenches before the
        integral, the internal error, the projector. On a failed distribution (or no
        reading yet) F_m itself and a zero error."""
        return self._target_and_status(F_m, positions, rotations, anchor)[:3]

    def _target_and_status(self, F_m, positions, rotations, anchor=None):
        """`target`'s three values and whether the distribution failed."""
        anchor = self._anchor if anchor is None else anchor
        f_min = self._config.min_normal_force
        if anchor is not None and self._anchor_in is not None:
            a_fz = np.asarray(anchor).reshape(-1, 6)[:, 2]
            if np.any(a_fz < f_min):
                keep = np.flatnonzero(a_fz > 0.0)
                if len(keep):
                    return self._subset_target(F_m, positions, rotations, anchor, keep,
                                               np.minimum(f_min, 0.5 * a_fz[keep]))
        return self._distribute(self._distribution, F_m, positions, rotations, anchor, f_min)

    def _distribute(self, distribution, F_m, positions, rotations, anchor, f_min):
        """`_target_and_status` over the contacts of `distribution` (an
        `InternalDistribution`: their limits) with normal-force floors `f_min` (one, or
        one per contact; all of F_m's contacts). Where no limit binds, F_d is the closed
        form (I − P) F_m + P F_a, the QP's solution then; DAQP otherwise."""
        G = distribution.grasp(positions, rotations)
        weights = self._tangential_weights(F_m if anchor is None else np.asarray(anchor, float).reshape(-1))
        P = distribution.projector(G, weights)
        floors = np.full(distribution.n, f_min) if np.ndim(f_min) == 0 else np.asarray(f_min, float)
        if not np.isfinite(F_m).all() or F_m[2::6].sum() < floors.sum():
            # Unloaded contacts (the reaction port reads zero, plus noise, before the
            # first plant step; a robot in the air): no distribution has f_z ≥ f_min.
            return F_m.copy(), np.zeros_like(F_m), P, False
        F_d = distribution.unconstrained(F_m, P, anchor)
        infeasible = False
        if not distribution.satisfies_limits(F_d, f_min):
            F_d = distribution.solve(F_m, positions, rotations, f_min, anchor, G, weights,
                                     soft_penalty=self._config.soft_limits)
            infeasible = F_d is None or (self._config.soft_limits > 0.0
                                         and not distribution.satisfies_limits(F_d, f_min, LIMIT_TOLERANCE))
        if F_d is None and self._config.infeasible_fallback == "nearest_measured":
            # The wrenches nearest the measured ones with f_z ≥ f_min: continuous across
            # the ticks where the limits stop fitting (InternalForceConfig).
            F_d = distribution.solve(F_m, positions, rotations, f_min, F_m, G, weights, floors_only=True)
        if F_d is None:
            # No split of the measured net wrench fits the limits (e.g. both CoPs on the
            # toe edge after a push): the least internal wrench, (I − P) F_m, rather than
            # the measured one, whose internal part is what random-walks; with an anchor,
            # the anchor's internal part on it, as without active limits (a fallback that
            # dropped it would step the commanded internal wrench at every such tick).
            F_d = F_m - P @ F_m
            if anchor is not None:
                F_d = F_d + P @ anchor
        error = P @ (F_d - F_m)
        return F_m + error, error, P, infeasible

    def _tangential_weights(self, wrenches):
        """The metric (6n,) of `InternalDistribution.projector`: s(f_z) (`load_scale`) on each
        contact's f_x, f_y, 1 elsewhere, from `wrenches`' normal forces; None without a load
        weighting or where every contact is loaded at least the threshold."""
        if self._weighting is None:
            return None
        scale = self._weighting.scale(wrenches[2::6])
        if np.all(scale == 1.0):
            return None
        w = np.ones(len(wrenches))
        w[0::6] = scale
        w[1::6] = scale
        return w

    def _subset_target(self, F_m, positions, rotations, anchor, keep, f_min):
        """`_target_and_status` over the contacts `keep` (their floors `f_min`); the others
        pass F_m through."""
        distribution, cols, block = self._subsets[tuple(int(i) for i in keep)]
        F, error, P_sub, infeasible = self._distribute(
            distribution, F_m[cols], positions[keep], rotations[keep], np.asarray(anchor)[cols], f_min)
        F_out = F_m.copy()
        F_out[cols] = F
        err_out = np.zeros_like(F_m)
        err_out[cols] = error
        P = np.zeros((len(F_m), len(F_m)))
        P[block] = P_sub
        return F_out, err_out, P, infeasible

    def _calc_target(self, context):
        p, R = self._poses(context)
        anchor = None if self._anchor_in is None else np.array(self._anchor_in.Eval(context))
        F, error, P, infeasible = self._target_and_status(self._wrench_in.Eval(context), p, R, anchor)
        if infeasible:
            self._log.record(context, "distribution_infeasible",
                             "the measured net wrench fits no distribution inside the limits; "
                             + self._fallback_note)
        return F, error, P

    def _calc(self, context, output):
        F, _, P = self._target.Eval(context)
        z = context.get_discrete_state(self._z).value()
        output.SetFromVector(F + P @ z)

    def _integrate(self, context, discrete_state):
        _, error, _ = self._target.Eval(context)
        z = context.get_discrete_state(self._z).value()
        z_new = np.clip(z + self._config.integral_gain * self._period * error, -self._z_max, self._z_max)
        discrete_state.set_value(self._z, z_new)
