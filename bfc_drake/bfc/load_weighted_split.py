"""The load-weighted least-norm split: a contact's tangential share follows its normal load.

Pure numpy and DAQP. The least-norm split (``equilibrium.distribute_wrenches``: x* of
eq. 14, a moving reference's x*(t) and u*(t), the regulator's anchor along a motion, the
MPC's reference wrenches) weighs every contact's tangential forces alike: a foot that
carries 60 N is asked the same lateral force as one that carries 400 N, and a contact
that unloads reaches its friction cone long before its load is gone (scenario (d)'s
light foot at the return's onset: 25 N of load, 14 N asked of it sideways).

This split solves the same QP twice. The first pass is the least-norm split with the
given weights; its normal forces f_z,i set the second pass's tangential weights,

    w_t,i = w_t · s(f_z,i),   s(f) = 1 + r(f)³ · f_thr² / (f² + f_floor²),
    r(f) = max(0, 1 − f / f_thr),

f_thr = ``threshold``·f̄ and f_floor = ``floor``·f̄, f̄ = Σ f_z,i / n the contacts' mean
normal load in the first pass (so the same fractions suit two feet and four contacts).
Its properties:

* s = 1 exactly for f ≥ f_thr: where every contact carries at least f_thr, the second
  pass is the first and the split is the least-norm one, bit for bit (the heavily
  loaded, equal-weight limit; scenario (a)'s feet carry the mean load each);
* s is C² in f (r³ and its first two derivatives vanish at f_thr), and the QP's cost is
  strictly convex: with no limit active the split is weighted least squares,
  F = W⁻¹Gᵀ(G W⁻¹ Gᵀ)⁻¹ w, a C² function of the CoM, its acceleration and the contacts'
  poses, so that a reference integrated through it keeps u*(t) C¹ wherever the path is;
  where a limit becomes active the split stays continuous (a strictly convex QP's
  solution is Lipschitz in its data);
* s ≈ (f_thr / f)² for f_floor ≪ f ≪ f_thr: a contact's tangential share falls as the
  square of its load, so its friction utilization falls with its load; the floor caps
  the weights' ratio at (f_thr / f_floor)² (a contact at zero load still closes the QP).

With ``friction_margin`` m > 0 the second pass also keeps each contact's tangential
force inside its cone shrunk by m, by the N-facet pyramid inscribed in it (the gauge of
``friction_split``): cos θ_k f_x + sin θ_k f_y ≤ (1 − m) μ cos(π/N) f_z, so that
‖f_t‖ ≤ (1 − m) μ f_z. That QP is feasible exactly when a split within the same limits
has every gauge at most 1 − m, that is when ``friction_split.min_friction_utilization``
(its LP, the floor any split can reach) is at most 1 − m; where it is not, the second
pass drops the margin rows and keeps the limits of ``distribute_wrenches`` alone.

The same scale weighs the LQR's inputs along a motion (``load_scheduled_input_weights``):
with ``input_power`` q > 0 each design's input weight (eq. 22's P) on a contact's
tangential acceleration is multiplied by s(f_z)^q, f_z that contact's load at the design's
equilibrium, so that the feedback moves a light contact sideways less. A differential
sideways move of two stuck feet is a squeeze in the plant (the reduced model's tangential
spring is not the plant's friction), and scenario (d)'s light foot carried one.
"""

import dataclasses as dc
from collections.abc import Sequence

import numpy as np

from bfc_drake.bfc.equilibrium import DEFAULT_WRENCH_WEIGHTS, distribute_wrenches
from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.math.constants import GRAVITY_VECTOR

__all__ = ["LoadWeighting", "load_scale", "load_weighted_wrenches", "load_scheduled_input_weights",
           "margin_rows"]

_TANGENTIAL = (0, 1)


@dc.dataclass
class LoadWeighting:
    """The scenario's `split_load`: how the least-norm split's tangential weights follow
    the contacts' loads (module docstring).

    Args:
        threshold: f_thr as a fraction of the contacts' mean normal load; a contact loaded at
            least this keeps the least-norm weights; 0 turns the weighting off (the least-norm
            split).
        floor: f_floor as a fraction of the mean normal load (> 0): the load below which the
            tangential weight stops growing.
        friction_margin: m in [0, 1): the split keeps ‖f_t‖ ≤ (1 − m) μ f_z where a split within
            the limits can; 0 adds no rows.
        facets: N, the inscribed pyramid's facets for the margin rows.
        input_power: q ≥ 0: along a motion the LQR's input weight on a contact's tangential
            acceleration is multiplied by s(f_z)^q at each design (0: eq. 22's P unchanged;
            needs `threshold` > 0).
    """

    threshold: float = 0.0
    floor: float = 0.05
    friction_margin: float = 0.0
    facets: int = 8
    input_power: float = 0.0

    def scale(self, normal_forces) -> np.ndarray:
        """s(f_z) (`load_scale`) of each of these normal forces, f_thr and f_floor the
        threshold and the floor times their mean."""
        fz = np.asarray(normal_forces, float)
        mean = max(float(fz.mean()), 0.0)
        return load_scale(fz, self.threshold * mean, self.floor * mean)

    @property
    def active(self) -> bool:
        """Whether the split differs from the least-norm one anywhere."""
        return self.threshold > 0.0 or self.friction_margin > 0.0

    def problems(self) -> list[tuple[str, str]]:
        """(field, what is wrong) for each field out of its range; empty if none is."""
        out = []
        share = "a fraction of the mean normal load"
        if not 0.0 <= self.threshold < 1.0:
            out.append(("threshold", f"must lie in [0, 1) ({share}), got {self.threshold}"))
        if not 0.0 < self.floor < 1.0:
            out.append(("floor", f"must lie in (0, 1) ({share}), got {self.floor}"))
        if not 0.0 <= self.friction_margin < 1.0:
            out.append(("friction_margin", f"must lie in [0, 1), got {self.friction_margin}"))
        if not (isinstance(self.facets, int) and self.facets >= 3):
            out.append(("facets", f"must be an integer ≥ 3, got {self.facets}"))
        if not 0.0 <= self.input_power <= 8.0:
            out.append(("input_power", f"must lie in [0, 8], got {self.input_power}"))
        elif self.input_power > 0.0 and self.threshold <= 0.0:
            out.append(("input_power", f"scales the inputs by the load scale, which is 1 without a "
                        f"threshold; set threshold > 0, got input_power {self.input_power:g} with "
                        f"threshold 0"))
        return out


def load_scale(normal_forces, f_threshold: float, f_floor: float) -> np.ndarray:
    """s(f) of the module docstring for each normal force (N): 1 at or above `f_threshold`."""
    f = np.asarray(normal_forces, float)
    if f_threshold <= 0.0:
        return np.ones_like(f)
    r = np.maximum(0.0, 1.0 - f / f_threshold)
    return 1.0 + r ** 3 * f_threshold ** 2 / (f ** 2 + f_floor ** 2)


def margin_rows(contacts: Sequence, margin: float, facets: int) -> np.ndarray:
    """Rows A (n·N, 6n) with A F ≤ 0 the inscribed pyramid of each contact's cone shrunk by
    `margin`: cos θ_k f_x + sin θ_k f_y − (1 − margin) μ cos(π/N) f_z ≤ 0, θ_k = 2πk/N."""
    n = len(contacts)
    theta = 2.0 * np.pi * np.arange(facets) / facets
    A = np.zeros((n * facets, 6 * n))
    for i, ct in enumerate(contacts):
        rows = slice(i * facets, (i + 1) * facets)
        A[rows, 6 * i] = np.cos(theta)
        A[rows, 6 * i + 1] = np.sin(theta)
        A[rows, 6 * i + 2] = -(1.0 - margin) * float(ct.mu) * np.cos(np.pi / facets)
    return A


def load_weighted_wrenches(mass: float, com_position, contacts: Sequence, weighting: LoadWeighting,
                           weights=None, gravity=GRAVITY_VECTOR, applied_wrench=None) -> np.ndarray:
    """The load-weighted split (module docstring), each contact's wrench in its frame, (n, 6).

    The arguments are ``distribute_wrenches``' (`weights` the least-norm weights, (6,) or
    (n, 6)) and `weighting`. Raises InfeasibleWrenchError as ``distribute_wrenches`` does
    (no split within the limits)."""
    first = distribute_wrenches(mass, com_position, contacts, weights, gravity, applied_wrench)
    if not weighting.active:
        return first
    n = len(contacts)
    scale = weighting.scale(first[:, 2])
    if weighting.friction_margin <= 0.0 and np.all(scale == 1.0):
        return first
    w = np.broadcast_to(np.asarray(DEFAULT_WRENCH_WEIGHTS if weights is None else weights, float),
                        (n, 6)).copy()
    w[:, _TANGENTIAL] *= scale[:, None]
    if weighting.friction_margin > 0.0:
        rows = margin_rows(contacts, weighting.friction_margin, weighting.facets)
        extra = (rows, np.full(len(rows), -1e30), np.zeros(len(rows)))
        try:
            return distribute_wrenches(mass, com_position, contacts, w, gravity, applied_wrench,
                                       extra_limits=extra)
        except InfeasibleWrenchError:
            pass  # no split within the margin: the limits alone (module docstring)
    return distribute_wrenches(mass, com_position, contacts, w, gravity, applied_wrench)


def load_scheduled_input_weights(P: np.ndarray, wrenches_local, rotations, base_rotation,
                                 weighting: LoadWeighting | None) -> np.ndarray:
    """Eq. (22)'s input weight P (6n × 6n) with each contact's tangential acceleration weighted
    by s(f_z)^input_power (module docstring): the 3 × 3 linear block of contact i becomes
    S_i^½ P_i S_i^½, S_i = R diag(s, s, 1) Rᵀ with R = R_bᵀ R_c its frame in the base frame
    (the frame of the inputs). `wrenches_local` (n, 6) are the loads at the design's
    equilibrium. P itself where `weighting` is None, has no input power or no threshold, or
    every contact is loaded at least the threshold."""
    if weighting is None or weighting.input_power <= 0.0 or weighting.threshold <= 0.0:
        return P
    scale = weighting.scale(np.asarray(wrenches_local, float)[:, 2]) ** weighting.input_power
    if np.all(scale == 1.0):
        return P
    out = np.array(P, float, copy=True)
    Rb = np.asarray(base_rotation, float)
    for i, si in enumerate(scale):
        R = Rb.T @ np.asarray(rotations[i], float)
        root = R @ np.diag([np.sqrt(si), np.sqrt(si), 1.0]) @ R.T
        blk = slice(6 * i, 6 * i + 3)
        out[blk, blk] = root @ out[blk, blk] @ root
    return out
