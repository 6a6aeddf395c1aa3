"""The reduced model's reference along a CoM path: x*(t), u*(t) and the contact wrenches (§VI).

The static design (§IV.A, ``bfc.equilibrium``) holds x* fixed, u* = 0. Along a CoM path
p(t) (``bfc.motion.path``) with a fixed contact set, this module gives the time-dependent
reference §VI asks for, a solution of the reduced model's dynamics (eq. 13):

    ẋ*(t) = f(x*(t), u*(t)).

At time t the CoM is at p(t) with velocity ṗ(t), the base keeps the orientation R* of
the design (ω* = 0), and the contacts must exert on the robot the net wrench that
accelerates the CoM along the path, about the CoM (eqs. 8 and 11 with ω = 0):

    Σ f_i = m (p̈(t) − g),   Σ (p_c,i − p(t)) × f_i + t_i = 0,

with the feed-forward acceleration p̈(t) included. The project's split of a net wrench
over the contacts does the rest: ``equilibrium.distribute_wrenches`` (``split =
"least_norm"``, the default x* of eq. 14) or ``friction_split.min_friction_wrenches``
(``"min_friction"``), each called with the effective gravity g − p̈(t), about the
contacts' current poses. Each contact then carries its share w_i(t) through the
viscoelastic law (eqs. 4–5) around its fixed rest pose (p_cr, R_cr) (the environment,
``ReducedModel.rest_positions``/``rest_rotations``):

    −K_fp R_cᵀ d − K_fd R_cᵀ ḋ = f_l,i(t),    d = p_c − p_cr,
    −K_tp Θ(E) − K_td R_cᵀ ω_c = t_l,i(t),   E = R_crᵀ R_c = exp(S(φ)).

With the damping this is not an algebraic "deflection = wrench / stiffness": the
deflection follows the split through a first-order lag of time constant K_fp⁻¹K_fd
(33 ms for Table I (a)), and only that makes the reference a solution of the model with
the split's wrenches exactly. It is integrated from the quasi-static equilibrium at the
path's start (``quasi_static_deflection``, the static fixed point: the lever arms depend
on the deflections), segment by segment (``scipy.integrate.solve_ivp``, DOP853, dense
output; or RK4 at a fixed step, ``bfc.motion.fixed_step``), and on for ``settle_time``
after the path so that the reference ends at the final equilibrium (the lag decays as
exp(−t/τ)). Then

    x*(t) = (p, ṗ, R*, 0, per contact (Rᵀ(p_c − p), Rᵀ R_c, Rᵀ(ḋ − ṗ), Rᵀ ω_c))   (eq. 6),
    u*(t) = (Rᵀ(p̈_c − p̈), Rᵀ ω̇_c) per contact                                  (eq. 7),

where ḋ and ω_c come from the law above and p̈_c, ω̇_c by central differences in t of
those rates (one-sided next to a keyframe, where the jerk of a ``minimum_jerk`` path
jumps and u* with it). ``ReferenceSample.u_star_step_error`` compares two step sizes.

With a ``ContactSchedule`` (``bfc.motion.contact_schedule``, contacts removed and added)
the split is over the contacts in the reduced model at t: a contact whose wrench the
schedule prescribes (unloading, releasing, joining, loading) exerts it, the others carry
the rest by the same split; a free contact exerts none, its deflection relaxes under the
law, and its frame is displaced along its surface normal by the schedule's rise or
descent (whose rate and acceleration enter x* and u*).

``bfc.motion.feasibility.check_feasibility`` checks each sample's wrenches: f_z ≥ f_min, CoP in the sole, the
friction cone, the yaw torque (in the frames the split kept them in: ``split_frames``); it
names the sample, the contact and the keyframe. Where
the split has no solution within those limits (a CoM beyond the feet), the reference
uses the weighted least-norm split without them, so the check can say who fails.

A motion's reference takes tens of thousands of right-hand sides (RK4 at 1 ms), each a
few dozen numpy calls on 3-vectors and 3 × 3 matrices: with the ``least_norm`` split they
run in ``bfc.motion.compiled_reference``, numba kernels that do numpy's floating-point
operations in numpy's order, so that the reference is the same bit for bit, in a tenth
of the time. The numpy formulas below remain the definition, and what runs with the
``min_friction`` split or where numpy's products are ordered otherwise (another BLAS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from bfc_drake.bfc.equilibrium import DEFAULT_WRENCH_WEIGHTS, distribute_wrenches
from bfc_drake.bfc.errors import EquilibriumError, InfeasibleWrenchError
from bfc_drake.bfc.friction_split import min_friction_wrenches
from bfc_drake.bfc.internal_forces import grasp_matrix
from bfc_drake.bfc.load_weighted_split import LoadWeighting, load_weighted_wrenches
from bfc_drake.bfc.model import ReducedModel, ReducedState, _check_rotation, state_from_world
from bfc_drake.bfc.motion import compiled_rates
from bfc_drake.bfc.motion.compiled_reference import CompiledRates
from bfc_drake.bfc.motion.contact_schedule import ContactSchedule
from bfc_drake.bfc.motion.fixed_step import HermiteDense, rk4_piece
from bfc_drake.bfc.motion.path import CoMKeyframePath
from bfc_drake.math.so3 import axis_sine, exp_so3, right_jacobian_inverse

__all__ = ["SPLITS", "ReferenceSample", "MotionReference", "InfeasibleMotionError"]

SPLITS = ("least_norm", "min_friction")


class InfeasibleMotionError(ValueError):
    """A reference sample's contact wrenches break a contact's limits (names sample, contact, keyframe)."""


@dataclass(frozen=True)
class _PosedContact:
    """What the splits read of a contact, at its current pose (cheaper than a ReducedContact)."""

    name: str
    position: np.ndarray
    rotation: np.ndarray
    mu: float
    half_size: tuple[float, float]
    f_min: float
    torsion_mu: float


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at `time`: x* (eq. 6), its rate ẋ* (tangent, ``model.dynamics`` layout),
    u* (eq. 7), the contacts' wrenches on the robot (n, 6) in their frames and in the world,
    the CoM acceleration p̈, whether the split met the contact limits, the path segment and
    max |u*(h) − u*(h/2)| of the finite differences (NaN unless asked for)."""

    time: float
    x_star: ReducedState
    x_star_rate: np.ndarray
    u_star: np.ndarray
    wrenches_local: np.ndarray
    wrenches_world: np.ndarray
    com_acceleration: np.ndarray
    split_within_limits: bool
    segment: int
    u_star_step_error: float = math.nan


# The dense output's name in references pickled before it moved to ``fixed_step``.
_HermiteDense = HermiteDense


def _rotation_vector_from_axis_sine(sigma: np.ndarray, name: str) -> np.ndarray:
    s = float(np.linalg.norm(sigma))
    if s >= 1.0:
        raise EquilibriumError(f"contact {name}: the torque needs |Θ| = {s:.3f} ≥ 1 under K_tp; "
                               "the axis-sine law cannot produce it")
    return np.zeros(3) if s == 0.0 else math.asin(s) * sigma / s


class MotionReference:
    """x*(t), u*(t) and the contact wrenches along `path` for the model's contact set.

    `model`: the reduced model with the environment's rest poses, e.g. the static design's
    (``BalanceForceGains.model``, the believed stiffness); `base_rotation`: R* of x*.
    `split`: ``SPLITS``; `wrench_weights` for ``least_norm``, `cop_margin` and
    `min_normal_force` for ``min_friction`` (as the scenario's `split_*`). `settle_time`:
    the time after the path over which the deflections' lag decays (default 20 τ_max).
    `integration_step`: integrate the deflections with RK4 at this step (s) instead of
    the adaptive DOP853 (whose rtol, atol apply otherwise): a bounded number of splits,
    for the ``min_friction`` split's LP (τ/5 keeps RK4's error below 1e-3 of the lag).
    `schedule`: contacts removed and added (module docstring; ``least_norm`` only).
    `split_frames`: the frames the split weighs and limits the wrenches in: ``"deflected"``
    (the contacts' current frames) or ``"rest"`` (their rest frames, the wrenches then
    expressed in the current ones). In the deflected frames a contact's roll feeds back
    through the split: a tilted frame turns its normal force, whose moment about the CoM
    (m g h, about 585 N·m/rad on scenario (a)) the split answers with ankle torques that
    roll the frames further, against a roll stiffness of about 100 N·m/rad; with a lightly
    loaded foot the lag then runs away (measured: 0.32 rad of roll at 95 % of a weight
    shift). In the rest frames the split does not see the roll.
    `compiled`: whether the right-hand side runs in ``compiled_rates``' kernels (the same
    floating-point operations as the numpy formulas here, in a fraction of the time; the
    ``least_norm`` split only, with a `load_weighting` without a friction margin): None where
    they agree with numpy bit for bit on this machine (``compiled_rates.matches_numpy``),
    False for the numpy formulas.
    `load_weighting`: the ``least_norm`` split's tangential weights follow the contacts'
    loads (``bfc.load_weighted_split``); None or inactive: the least-norm split.
    """

    def __init__(self, model: ReducedModel, base_rotation, path: CoMKeyframePath, *,
                 split: str = "least_norm", wrench_weights=None, cop_margin: float = 0.0,
                 min_normal_force: float = 0.0, settle_time: float | None = None,
                 rtol: float = 1e-10, atol: float = 1e-13, fd_step: float = 1e-3,
                 integration_step: float | None = None, schedule: ContactSchedule | None = None,
                 split_frames: str = "deflected", compiled: bool | None = None,
                 load_weighting: LoadWeighting | None = None):
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; choose one of {SPLITS}")
        if not fd_step > 0:
            raise ValueError(f"fd_step must be > 0 s, got {fd_step}")
        if schedule is not None and split != "least_norm":
            raise ValueError("contact transitions need the least_norm split (a prescribed wrench "
                             "is subtracted from the net one, the rest split by least norm)")
        if schedule is not None and schedule.n_contacts != model.n_contacts:
            raise ValueError(f"the schedule has {schedule.n_contacts} contacts, the model {model.n_contacts}")
        self.schedule = schedule
        if split_frames not in ("deflected", "rest"):
            raise ValueError(f"split_frames must be 'deflected' or 'rest', got {split_frames!r}")
        self.split_frames = split_frames
        self._normals = np.asarray(model.rest_rotations)[:, :, 2].copy()
        self.model = model
        self.base_rotation = _check_rotation("base_rotation", base_rotation)
        self.path = path
        self.split = split
        if load_weighting is not None and load_weighting.active and split != "least_norm":
            raise ValueError("load_weighting weighs the least_norm split; got split " + repr(split))
        self.load_weighting = load_weighting if load_weighting is not None and load_weighting.active else None
        self.wrench_weights = np.broadcast_to(np.asarray(
            DEFAULT_WRENCH_WEIGHTS if wrench_weights is None else wrench_weights, float),
            (model.n_contacts, 6)).copy()
        self.cop_margin = float(cop_margin)
        self.min_normal_force = float(min_normal_force)
        self.fd_step = float(fd_step)
        if integration_step is not None and not integration_step > 0:
            raise ValueError(f"integration_step must be > 0 s, got {integration_step}")
        self.integration_step = None if integration_step is None else float(integration_step)
        n = model.n_contacts
        self._K_fd_inv = np.linalg.inv(model.K_fd)
        self._K_td_inv = np.linalg.inv(model.K_td)
        self.compiled = compiled
        taus = [np.max(np.abs(np.linalg.eigvals(model.K_fp_inv[i] @ model.K_fd[i]))) for i in range(n)]
        taus += [np.max(np.abs(np.linalg.eigvals(model.K_tp_inv[i] @ model.K_td[i]))) for i in range(n)]
        self.time_constant = float(max(taus))
        self.settle_time = 20.0 * self.time_constant if settle_time is None else float(settle_time)
        if self.settle_time < 0:
            raise ValueError(f"settle_time must be ≥ 0 s, got {self.settle_time}")
        self.start_time = path.start_time
        last = path.end_time if schedule is None else max(path.end_time, schedule.end_time)
        self.end_time = last + self.settle_time
        p0 = path.sample(path.start_time)
        self.initial_deflection, _ = self.quasi_static_deflection(p0.position, p0.acceleration)
        self._pieces = self._integrate(rtol, atol)
        pe = path.sample(path.end_time)
        self.final_deflection = self._deflection(self.end_time)
        static_end, _ = self.quasi_static_deflection(pe.position, np.zeros(3), t=self.end_time)
        self.settle_residual = float(np.abs(self.final_deflection - static_end).max())
        """max |deflection(t_end) − the final quasi-static one| (m or rad): the lag left over."""
        self.breakpoints = np.concatenate([path.times, [self.end_time]])
        if schedule is not None:
            self.breakpoints = np.unique(np.concatenate([self.breakpoints, schedule.breakpoints]))

    @classmethod
    def from_gains(cls, gains, path: CoMKeyframePath, **kwargs) -> MotionReference:
        """The reference around a static design's model and base orientation (``BalanceForceGains``)."""
        return cls(gains.model, gains.x_star.R, path, **kwargs)

    # ------------------------------------------------------------------ contact poses and splits

    def _poses(self, s: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World contact positions and rotations for the deflection state s = (d_i, φ_i)_i
        (at t, a free contact's frame displaced along its normal by the schedule)."""
        fast = self._compiled()
        if fast is not None:
            return fast.poses(s, None if t is None or self.schedule is None else fast.offsets(t))
        blk = np.asarray(s, float).reshape(-1, 6)
        pos = self.model.rest_positions + blk[:, 0:3]
        if self.schedule is not None and t is not None:
            off = np.array([ph.offset for ph in self.schedule.phases(t)])
            pos = pos + off[:, None] * self._normals
        return pos, self.model.rest_rotations @ exp_so3(blk[:, 3:6])

    # ------------------------------------------------------------------ the compiled right-hand side

    def __getstate__(self):
        # The compiled path is this process's (rebuilt on first use after a load).
        state = self.__dict__.copy()
        state.pop("_compiled_path", None)
        return state

    def _compiled(self) -> CompiledRates | None:
        """The compiled right-hand side (``compiled_reference``), or None for the numpy
        formulas (the class docstring's `compiled`)."""
        path = self.__dict__.get("_compiled_path")
        if path is None:
            choice = getattr(self, "compiled", None)  # (a reference pickled before the option: None)
            weighting = getattr(self, "load_weighting", None)
            use = (choice is not False and self.split == "least_norm"
                   and (weighting is None or weighting.friction_margin <= 0.0)
                   and (choice is True or compiled_rates.matches_numpy()))
            path = self.__dict__["_compiled_path"] = CompiledRates(self) if use else False
        return path or None

    def _posed(self, positions, rotations) -> list[_PosedContact]:
        return [_PosedContact(c.name, positions[i], rotations[i], c.mu, c.half_size, c.f_min, c.torsion_mu)
                for i, c in enumerate(self.model.contacts)]

    def _least_norm_subset(self, idx, com, g_eff, contacts, positions, rotations, applied=None):
        """The least-norm split over the contacts `idx`, the others exerting `applied`
        (force, torque about the CoM, world); (wrenches (len(idx), 6), within limits)."""
        m = self.model.mass
        sub = [contacts[i] for i in idx]
        w = self.wrench_weights[idx]
        try:
            return self._least_norm(m, com, sub, w, g_eff, applied), True
        except InfeasibleWrenchError:
            G = grasp_matrix(positions[idx], rotations[idx], reference=np.asarray(com, float))
            h_inv = 1.0 / w.reshape(-1)
            b = np.concatenate([-m * g_eff, np.zeros(3)])
            if applied is not None:
                b = b - applied
            return (h_inv * (G.T @ np.linalg.solve((G * h_inv) @ G.T, b))).reshape(-1, 6), False

    def _least_norm(self, mass, com, contacts, weights, g_eff, applied=None) -> np.ndarray:
        """The least-norm split, or with `load_weighting` the load-weighted one."""
        weighting = getattr(self, "load_weighting", None)  # (a reference pickled before it: None)
        if weighting is None:
            return distribute_wrenches(mass, com, contacts, weights, g_eff, applied)
        return load_weighted_wrenches(mass, com, contacts, weighting, weights, g_eff, applied)

    def _scheduled_split(self, t, com, g_eff, positions, rotations) -> tuple[np.ndarray, bool]:
        """The split at t under the schedule (module docstring)."""
        n = self.model.n_contacts
        phases = self.schedule.phases(t)
        contacts = self._posed(positions, rotations)
        in_model = [i for i in range(n) if phases[i].in_model]
        # A contact with a held load (`target`): that normal force is its share.
        targeted = [i for i in in_model if phases[i].target > 0.0]
        others = [i for i in in_model if phases[i].target <= 0.0]
        prescribed = [i for i in others if phases[i].prescribed]
        rest = [i for i in others if not phases[i].prescribed]
        wl = np.zeros((n, 6))
        ok = True
        applied = np.zeros(6)
        c = np.asarray(com, float)
        share = {}
        weight = self.model.mass * float(np.linalg.norm(self.model.gravity))
        for i in targeted:
            share[i] = np.array([0.0, 0.0, phases[i].target * weight, 0.0, 0.0, 0.0])
            prescribed.insert(0, i)
        held = np.zeros(6)
        for i in targeted:
            f = rotations[i] @ share[i][:3]
            held[:3] += f
            held[3:] += np.cross(positions[i] - c, f)
        if any(i not in share for i in prescribed):
            s_others, ok = self._least_norm_subset(others, com, g_eff, contacts, positions, rotations,
                                                   held if targeted else None)
            share.update(zip(others, s_others, strict=True))
        for i in prescribed:
            ph = phases[i]
            wl[i] = ph.share_weight * share[i]
            # The floor, or the share where it is below (a contact the CoM has left already).
            wl[i, 2] += ph.floor_weight * min(ph.floor, max(float(share[i][2]), 0.0))
            f = rotations[i] @ wl[i, :3]
            applied[:3] += f
            applied[3:] += np.cross(positions[i] - c, f) + rotations[i] @ wl[i, 3:]
        if rest:
            w_rest, ok_rest = self._least_norm_subset(rest, com, g_eff, contacts, positions, rotations,
                                                      applied)
            wl[rest] = w_rest
            ok = ok and ok_rest
        return wl, ok

    def _split_at_poses(self, com, com_acceleration, positions, rotations, t):
        """The split the deflections follow: in the deflected frames, or with `split_frames =
        "rest"` weighed and limited in the rest frames and then expressed in the deflected
        ones (the law's wrenches, so that ẋ* = f(x*, u*) holds either way)."""
        return self._compiled_split("split_at_poses", self._numpy_split_at_poses,
                                    com, com_acceleration, positions, rotations, t)

    def _compiled_split(self, name, numpy_split, *args):
        """(wrenches, met the limits) from the compiled reference's `name` where it has
        them (`compiled_reference`: None where its split leaves the limits, or none is
        compiled), else from `numpy_split`, the formulas it reproduces."""
        fast = self._compiled()
        wl = None if fast is None else getattr(fast, name)(*args)
        return (wl, True) if wl is not None else numpy_split(*args)

    def _numpy_split_at_poses(self, com, com_acceleration, positions, rotations, t):
        """``_split_at_poses`` in numpy (the formulas ``compiled_rates`` reproduces)."""
        if self.split_frames == "deflected":
            return self._numpy_split_wrenches(com, com_acceleration, positions, rotations, t)
        rest = self.model.rest_rotations
        wl, ok = self._numpy_split_wrenches(com, com_acceleration, positions, rest, t)
        to_deflected = np.swapaxes(rotations, 1, 2) @ rest
        return np.concatenate([np.einsum("nij,nj->ni", to_deflected, wl[:, :3]),
                               np.einsum("nij,nj->ni", to_deflected, wl[:, 3:])], axis=1), ok

    def split_wrenches(self, com, com_acceleration, positions, rotations, t: float | None = None
                       ) -> tuple[np.ndarray, bool]:
        """Contact-frame wrenches (n, 6) producing m(p̈ − g) about `com` with the contacts at
        (positions, rotations), and whether the split met the limits (else least norm without
        them); with a schedule, the split at time t (module docstring)."""
        return self._compiled_split("split_wrenches", self._numpy_split_wrenches,
                                    com, com_acceleration, positions, rotations, t)

    def _numpy_split_wrenches(self, com, com_acceleration, positions, rotations, t: float | None = None
                              ) -> tuple[np.ndarray, bool]:
        """``split_wrenches`` in numpy (the formulas ``compiled_rates`` reproduces)."""
        m = self.model.mass
        g_eff = self.model.gravity - np.asarray(com_acceleration, float)
        if self.schedule is not None:
            return self._scheduled_split(self.start_time if t is None else t, com, g_eff,
                                         np.asarray(positions, float), np.asarray(rotations, float))
        contacts = self._posed(positions, rotations)
        try:
            if self.split == "least_norm":
                return self._least_norm(m, com, contacts, self.wrench_weights, g_eff), True
            return min_friction_wrenches(
                m, com, positions, rotations, [c.mu for c in contacts], [c.half_size for c in contacts],
                cop_margin=self.cop_margin, min_normal_force=self.min_normal_force, gravity=g_eff), True
        except InfeasibleWrenchError:
            G = grasp_matrix(positions, rotations, reference=np.asarray(com, float))
            h_inv = 1.0 / self.wrench_weights.reshape(-1)
            b = np.concatenate([-m * g_eff, np.zeros(3)])
            w = h_inv * (G.T @ np.linalg.solve((G * h_inv) @ G.T, b))
            return w.reshape(-1, 6), False

    def quasi_static_deflection(self, com, com_acceleration=None, tol: float = 1e-14,
                                max_iterations: int = 100, t: float | None = None
                                ) -> tuple[np.ndarray, np.ndarray]:
        """(s, wrenches_local): the deflections at rest (ḋ = 0, ω_c = 0) that carry the split of
        m(p̈ − g) about `com`, a fixed point (the split's lever arms depend on the deflections).

        Their static design is ``static_equilibrium`` with these contact poses and wrenches."""
        acc = np.zeros(3) if com_acceleration is None else np.asarray(com_acceleration, float)
        com = np.asarray(com, float)
        mdl = self.model
        n = mdl.n_contacts
        s = np.zeros(6 * n)
        blk = s.reshape(n, 6)
        blk[:, 0:3] = np.stack([c.position for c in mdl.contacts]) - mdl.rest_positions
        if self.schedule is not None and t is None:
            t = self.start_time
        for it in range(max_iterations):
            pos, rot = self._poses(s, t)
            wl, _ = self._split_at_poses(com, acc, pos, rot, t)
            new = np.empty_like(s)
            nb = new.reshape(n, 6)
            for i, ct in enumerate(mdl.contacts):
                nb[i, 0:3] = -rot[i] @ (mdl.K_fp_inv[i] @ wl[i, :3])
                nb[i, 3:6] = _rotation_vector_from_axis_sine(-mdl.K_tp_inv[i] @ wl[i, 3:], ct.name)
            step = float(np.abs(new - s).max())
            s = new
            if step <= tol and it > 0:
                return s, wl
        raise EquilibriumError(f"the quasi-static deflections at CoM {com.tolist()} did not converge in "
                               f"{max_iterations} iterations (last step {step:.3g})")

    def _rates(self, t: float, s: np.ndarray):
        """ṡ at (t, s) and (ḋ (n, 3), ω_c (n, 3) world, wrenches_local, within_limits, path sample)."""
        fast = self._compiled()
        if fast is not None:
            return fast.rates(t, s)
        mdl = self.model
        n = mdl.n_contacts
        ps = self.path.sample(t)
        pos, rot = self._poses(s, t)
        wl, ok = self._split_at_poses(ps.position, ps.acceleration, pos, rot, t)
        blk = np.asarray(s, float).reshape(n, 6)
        ds = np.empty((n, 6))
        d_rate = np.empty((n, 3))
        w_world = np.empty((n, 3))
        for i in range(n):
            Rc = rot[i]
            d_rate[i] = -Rc @ (self._K_fd_inv[i] @ (wl[i, :3] + mdl.K_fp[i] @ (Rc.T @ blk[i, 0:3])))
            w_body = -self._K_td_inv[i] @ (wl[i, 3:] + mdl.K_tp[i] @ axis_sine(exp_so3(blk[i, 3:6])))
            ds[i, 0:3] = d_rate[i]
            ds[i, 3:6] = right_jacobian_inverse(blk[i, 3:6]) @ w_body
            w_world[i] = Rc @ w_body
        ds = ds.reshape(-1)
        if self.schedule is not None:
            # A free contact's frame moves along its normal too (its velocity, not ḋ).
            rate = np.array([ph.offset_rate for ph in self.schedule.phases(t)])
            d_rate = d_rate + rate[:, None] * self._normals
        return ds, d_rate, w_world, wl, ok, ps

    def _rhs(self):
        """ṡ(t, s) for the integrators (compiled: ``CompiledRates.rhs``)."""
        fast = self._compiled()
        return (lambda t, y: self._rates(t, y)[0]) if fast is None else fast.rhs()

    def _split_feasible_along_path(self, step: float = 0.01) -> bool:
        """Whether the split meets the limits on a grid of the path (contacts at their initial poses)."""
        pos, rot = self._poses(self.initial_deflection)
        ts = np.arange(self.path.start_time, self.path.end_time + step, step)
        return all(self.split_wrenches(ps.position, ps.acceleration, pos, rot)[1]
                   for ps in (self.path.sample(t) for t in ts))

    def _integrate(self, rtol: float, atol: float) -> list:
        edges = list(self.path.times) + ([self.end_time] if self.settle_time > 0 else [])
        if self.schedule is not None:
            edges = sorted(set(edges) | {b for b in self.schedule.breakpoints if b < self.end_time})
            if self.settle_time == 0 and edges[-1] < self.end_time:
                edges.append(self.end_time)
        s = self.initial_deflection.copy()
        pieces = []
        # Where the split leaves its limits the wrenches switch to the unconstrained split, a
        # discontinuous right-hand side an adaptive step cannot cross efficiently: fixed-step RK4.
        # `integration_step` asks for it (a split that costs an LP per call: a fixed number of calls).
        self.fixed_step = (self.integration_step is not None or self.schedule is not None
                           or not self._split_feasible_along_path())
        step = self.fd_step if self.integration_step is None else self.integration_step
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if self.fixed_step:
                dense = self._rk4_piece(a, b, s, step, settles=self._static_piece(a, b))
                pieces.append((a, b, dense))
                s = dense(b)
                continue
            sol = solve_ivp(self._rhs(), (a, b), s, method="DOP853",
                            rtol=rtol, atol=atol, dense_output=True)
            if not sol.success:
                raise EquilibriumError(f"the reference's deflections failed to integrate on "
                                       f"[{a}, {b}] s: {sol.message}")
            pieces.append((a, b, sol.sol))
            s = sol.y[:, -1]
        return pieces

    # m or rad per s: in a piece where nothing moves (`_static_piece`), a deflection rate below
    # this ends the integration; the state is held from there (the lag's e^(-t/τ) tail, far
    # below the F/T noise).
    SETTLED_RATE = 1e-9

    def _static_piece(self, a: float, b: float) -> bool:
        """Whether nothing drives the deflections on [a, b]: the CoM holds (a keyframe's hold,
        or before or after the path) and, with a schedule, every contact's phase is constant
        (loaded or free at rest, no ramp, no rise). Only with a schedule (a reference without
        one integrates every step, as it always has)."""
        if self.schedule is None:
            return False
        mid = 0.5 * (a + b)
        k = self.path.segment_at(mid)
        if 0 <= k and mid < self.path.end_time:
            p0, p1 = self.path.segment_endpoints(k)
            if not np.allclose(p0, p1, rtol=0.0, atol=0.0):
                return False
        for ph_a, ph_m in zip(self.schedule.phases(a + 1e-9), self.schedule.phases(mid), strict=True):
            if ph_m.mode not in ("loaded", "free") or ph_m.offset_rate != 0.0 or ph_a != ph_m:
                return False
        return True

    def _rk4_piece(self, a: float, b: float, s: np.ndarray, step: float,
                   settles: bool = False) -> HermiteDense:
        return rk4_piece(self._rhs(), a, b, s, step, self.SETTLED_RATE if settles else None)

    def _deflection(self, t: float) -> np.ndarray:
        if t <= self.start_time:
            return self.initial_deflection.copy()
        for a, b, sol in self._pieces:
            if t <= b:
                return sol(max(t, a))
        return self._pieces[-1][2](self._pieces[-1][1]) if self._pieces else self.initial_deflection.copy()

    # ------------------------------------------------------------------ the reference

    def _world_rates(self, t: float) -> np.ndarray:
        _, d_rate, w_world, *_ = self._rates(t, self._deflection(t))
        return np.concatenate([d_rate.reshape(-1), w_world.reshape(-1)])

    def _rate_derivative(self, t: float, h: float) -> np.ndarray:
        """d/dt of (ḋ, ω_c): central differences, one-sided (2nd order) next to a breakpoint."""
        near = self.breakpoints[np.abs(self.breakpoints - t) < 2.0 * h]
        if near.size == 0:
            return (self._world_rates(t + h) - self._world_rates(t - h)) / (2.0 * h)
        g0 = self._world_rates(t)
        if np.any(near <= t):   # a breakpoint at or just before t: forward (right-continuous)
            return (-3.0 * g0 + 4.0 * self._world_rates(t + h) - self._world_rates(t + 2 * h)) / (2.0 * h)
        return (3.0 * g0 - 4.0 * self._world_rates(t - h) + self._world_rates(t - 2 * h)) / (2.0 * h)

    def sample(self, t: float, check_step: bool = False) -> ReferenceSample:
        """The reference at t (module docstring); `check_step` also differentiates with h/2."""
        t = float(t)
        mdl = self.model
        n = mdl.n_contacts
        R = self.base_rotation
        s = self._deflection(t)
        _, d_rate, w_world, wl, ok, ps = self._rates(t, s)
        if t < self.start_time or t > self.end_time:
            d_rate = np.zeros_like(d_rate)
            w_world = np.zeros_like(w_world)
            accel = np.zeros(6 * n)
        else:
            accel = self._rate_derivative(t, self.fd_step)
        err = math.nan
        if check_step:
            err = float(np.abs(accel - self._rate_derivative(t, 0.5 * self.fd_step)).max())
        pos, rot = self._poses(s, t)
        x = state_from_world(ps.position, ps.velocity, R, np.zeros(3), pos, rot, d_rate, w_world)
        p_acc = accel[:3 * n].reshape(n, 3)
        w_acc = accel[3 * n:].reshape(n, 3)
        u = np.concatenate([(p_acc - ps.acceleration) @ R, w_acc @ R], axis=1).reshape(-1)
        rate = np.zeros(mdl.n_state)
        rate[0:3] = ps.velocity
        rate[3:6] = ps.acceleration
        blk = rate[12:].reshape(n, 12)
        blk[:, 0:3] = x.v_c
        blk[:, 3:6] = x.omega_cb
        blk[:, 6:12] = u.reshape(n, 6)
        ww = np.concatenate([np.einsum("nij,nj->ni", rot, wl[:, :3]),
                             np.einsum("nij,nj->ni", rot, wl[:, 3:])], axis=1)
        return ReferenceSample(t, x, rate, u, wl, ww, ps.acceleration.copy(), ok, ps.segment, err)

    def deflection(self, t: float) -> np.ndarray:
        """The deflection state s(t) = (d_i, φ_i)_i (6n) the reference integrated."""
        return self._deflection(float(t))

    def contact_poses(self, s: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World contact positions (n, 3) and rotations (n, 3, 3) for the deflection state s
        (at t, a free contact's frame displaced along its normal by the schedule)."""
        return self._poses(s, t)

    def wrenches_at(self, t: float) -> tuple[np.ndarray, bool, int]:
        """(wrenches_local (n, 6), within_limits, segment) at t: one split, no differences."""
        _, _, _, wl, ok, ps = self._rates(float(t), self._deflection(float(t)))
        return wl, ok, ps.segment

    def static_share_at(self, com, t: float) -> np.ndarray:
        """The contact-frame wrenches (n, 6) that hold the robot still with the CoM at `com`
        under the schedule's phases at t (the contacts at their initial static poses)."""
        pos, rot = self._poses(self.initial_deflection, t)
        return self._split_at_poses(com, np.zeros(3), pos, rot, t)[0]

    def static_share(self, com) -> np.ndarray:
        """The contact-frame wrenches (n, 6) that hold the robot still with the CoM at `com`."""
        return self.quasi_static_deflection(com)[1]

    def static_contact_poses(self, com) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions, rotations, wrenches_local) of the contacts at rest with the CoM at `com`:
        with ``static_equilibrium`` they rebuild the model's rest poses (the static design there)."""
        s, wl = self.quasi_static_deflection(com)
        pos, rot = self._poses(s)
        return pos, rot, wl
