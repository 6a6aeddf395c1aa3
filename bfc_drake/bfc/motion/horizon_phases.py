"""The MPC's horizon QPs along a motion whose contacts are removed and added.

A contact schedule (``bfc.motion.contact_schedule``) changes the reduced model's contact
set. The MPC's prediction (``bfc.mpc``: Φ, Γ, C_y) is one contact set's, so this module
builds one horizon QP per contact set the motion passes through: the static design
(eqs. 14–22) of the sub-model of the contacts in the model, at the quasi-static
equilibrium where that set first holds (``transition_gains.sub_model_design``, the design
``TransitionGains`` embeds), and ``bfc.mpc.build_horizon_qp`` on it with those contacts'
limits.

Along the horizon, from the reference time τ, the rows move with the schedule
(`schedule_rhs_offset`):

- a contact that is switching out (its gains blending, β > 0) or out of the model at a
  node has its rows there dropped (the MPC does not hold a contact that leaves);
- an unloading contact's normal row is relaxed at each node to
  f_z ≥ min(f_min, ½ f*_z(τ + t_j)), as the internal-force regulator keeps it, so that the
  reference's own unloading stays inside the rows.

A contact that joins within the horizon is not in the current set: it enters the plan at
the first plan after it is in the model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from bfc_drake.bfc.constrained import WrenchLimits
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.bfc.motion.transition_gains import _input_rows, _state_columns, sub_model_design
from bfc_drake.bfc.motion.tvlqr import BlendedLqrWeights
from bfc_drake.bfc.mpc import BIG, HorizonQp, MpcLayout, build_horizon_qp, scaled_constraint_rows

__all__ = ["PhaseQp", "SetHorizonQps", "sub_model_design_at"]


def sub_model_design_at(reference: MotionReference, weights: BlendedLqrWeights, idx,
                        t: float) -> SimpleNamespace:
    """``transition_gains.sub_model_design`` of the contacts `idx` at the reference's
    quasi-static equilibrium at time t (its CoM p(t), the schedule's prescribed wrenches)."""
    com = reference.path.position(t)
    s, _ = reference.quasi_static_deflection(com, None, t=t)
    pos, rot = reference.contact_poses(s, t)
    design = sub_model_design(reference, weights, idx, com, pos, rot)
    design.time = t
    return design


@dataclass
class PhaseQp:
    """The horizon QP of one contact set: `contacts` (indices in the full layout), its QP,
    the full y^Δ's columns and u's rows it reads and writes, and each contact's rows per
    node, (N, r) indices into the QP's rows."""

    contacts: tuple[int, ...]
    qp: HorizonQp
    state_columns: np.ndarray
    input_rows: np.ndarray
    contact_rows: tuple[np.ndarray, ...]
    normal_rows: tuple[np.ndarray, ...]  # (N,) each contact's f_min row per node
    normal_scale: tuple[float, ...]      # c of that row, c (−f_z) ≤ −c f_min
    min_normal_force: tuple[float, ...]
    design_time: float


class SetHorizonQps:
    """One `PhaseQp` per contact set of a scheduled reference (module docstring)."""

    def __init__(self, reference: MotionReference, weights: BlendedLqrWeights, limits, layout: MpcLayout,
                 max_correction: float, slack_linear: float, slack_quadratic: float,
                 sample_step: float = 0.01):
        if reference.schedule is None:
            raise ValueError("SetHorizonQps needs a reference with a contact schedule")
        t0 = time.perf_counter()
        self.reference = reference
        self.layout = layout
        self._node_times = layout.node_period * np.arange(1, layout.nodes + 1)
        limits = tuple(limits)
        first: dict[tuple, float] = {}
        ts = np.unique(np.concatenate([np.arange(0.0, reference.end_time + sample_step, sample_step),
                                       [b + 1e-6 for b in reference.schedule.breakpoints]]))
        for t in ts:
            first.setdefault(self.in_model(t), float(t))
        self._weights, self._limits = weights, limits
        self._settings = (max_correction, slack_linear, slack_quadratic)
        self.phases: dict[tuple, PhaseQp] = {}
        for idx, t in first.items():
            self.phases[idx] = self._build(idx, t)
        self.build_time_s = time.perf_counter() - t0

    def _build(self, idx, t: float) -> PhaseQp:
        design = sub_model_design_at(self.reference, self._weights, idx, t)
        lims = [self._limits[i] for i in idx]
        qp = build_horizon_qp(design, lims, self.layout, *self._settings)
        return self._phase(idx, qp, lims, t)

    def phase_for(self, idx) -> PhaseQp:
        """The set's `PhaseQp`; every set of the schedule has one (sampled every 10 ms and
        just after every phase boundary)."""
        idx = tuple(idx)
        if idx not in self.phases:
            raise KeyError(f"no horizon QP for the contact set {idx}: the schedule's sets are "
                           f"{list(self.phases)}")
        return self.phases[idx]

    def in_model(self, t: float) -> tuple[int, ...]:
        """The contacts in the reduced model at t (the schedule's phases)."""
        return tuple(i for i, ph in enumerate(self.reference.schedule.phases(t)) if ph.in_model)

    def _phase(self, idx, qp: HorizonQp, lims: list[WrenchLimits], t: float) -> PhaseQp:
        N = self.layout.nodes
        per_node = qp.A.shape[0] // N
        rows, normals, scales, offset = [], [], [], 0
        for lim in lims:
            D, _, names = scaled_constraint_rows(lim)
            r = np.arange(offset, offset + D.shape[0])
            rows.append(np.stack([j * per_node + r for j in range(N)]))
            k = names.index("normal")
            normals.append(np.array([j * per_node + offset + k for j in range(N)]))
            scales.append(float(-D[k, 2]))
            offset += D.shape[0]
        return PhaseQp(contacts=tuple(idx), qp=qp, state_columns=_state_columns(idx),
                       input_rows=_input_rows(idx), contact_rows=tuple(rows), normal_rows=tuple(normals),
                       normal_scale=tuple(scales),
                       min_normal_force=tuple(lim.min_normal_force for lim in lims), design_time=t)

    def schedule_rhs_offset(self, phase: PhaseQp, tau: float, reference_normal_forces) -> np.ndarray:
        """(rows,) the offset of the rows of `phase` from τ along the horizon (module
        docstring); `reference_normal_forces`: (N, n) f*_z at the nodes."""
        off = np.zeros(phase.qp.A.shape[0])
        fz = np.asarray(reference_normal_forces, float)
        for j, t in enumerate(tau + self._node_times):
            phases = self.reference.schedule.phases(t)
            for k, i in enumerate(phase.contacts):
                ph = phases[i]
                if not ph.in_model or ph.beta > 0.0:
                    off[phase.contact_rows[k][j]] = BIG
                    continue
                f_min = phase.min_normal_force[k]
                relaxed = min(f_min, 0.5 * fz[j, i])
                if relaxed < f_min:
                    off[phase.normal_rows[k][j]] = phase.normal_scale[k] * (f_min - relaxed)
        return off
