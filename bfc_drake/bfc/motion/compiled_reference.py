"""``MotionReference``'s right-hand side on ``compiled_rates``' kernels: the same numbers, faster.

``MotionReference._rates`` (``bfc.motion.reference``) is the deflections' rate ṡ(t, s):
the contacts' poses, the least-norm split of the net wrench (with a contact schedule, the
split around the prescribed wrenches) and the viscoelastic law. Its reference integrates
it tens of thousands of times (RK4 at 1 ms), and tabulates and checks it thousands more.
``CompiledRates`` computes it in three kernels and the split's QP, in the same
floating-point operations as the numpy formulas (``compiled_rates`` says how):

* what depends on t alone, ``TimeData``: the path's sample, the effective gravity
  g − p̈, and with a schedule the contacts' offsets along their normals, their rates and
  ``SplitPlan``, which contacts the split carries and which the schedule prescribes;
* the QP of ``equilibrium.distribute_wrenches`` per subset of contacts: the cost, the
  limits' rows and the constraint senses built once (``template``), the equality rows
  and bounds per call (``compiled_rates.split_constraints``), the same daqp solve; with a
  load weighting (``bfc.load_weighted_split``, no friction margin) its second pass on the
  same rows.

Where daqp finds no split within the limits, the call is the numpy path's (its
unconstrained least norm); the numpy path is also the only one for the ``min_friction``
split, a load weighting with a friction margin, and where the kernels' arithmetic is not
numpy's (``compiled_rates.matches_numpy``).
"""

import daqp
import numpy as np

from bfc_drake.bfc.equilibrium import split_limits
from bfc_drake.bfc.motion import compiled_rates

__all__ = ["CompiledRates", "TimeData", "SplitPlan"]


class SplitPlan:
    """Who carries what under a contact schedule at one time, as ``_scheduled_split`` sorts
    it: the contacts with a held load (`targeted`, their normal forces `held_forces`), the
    other contacts in the model (`others`), the prescribed ones in the order their wrenches
    are summed (`prescribed_index`: the held ones first, last added first, then the ramps)
    and those the split carries around them (`rest`); `others_split` whether a ramp needs
    the share of the split over `others`, `shares` (n, 6) the held loads' wrenches. It
    depends on the contacts' modes and held loads alone (``CompiledRates.plan``)."""

    __slots__ = ("targeted", "targeted_index", "held_forces", "others", "others_split", "rest",
                 "prescribed", "prescribed_index", "shares")

    def __init__(self, model, phases):
        n = model.n_contacts
        in_model = [i for i in range(n) if phases[i].in_model]
        targeted = [i for i in in_model if phases[i].target > 0.0]
        others = [i for i in in_model if phases[i].target <= 0.0]
        prescribed = [i for i in others if phases[i].prescribed]
        rest = [i for i in others if not phases[i].prescribed]
        weight = model.mass * float(np.linalg.norm(model.gravity))
        self.shares = np.zeros((n, 6))
        forces = []
        order = list(prescribed)
        for i in targeted:
            self.shares[i] = np.array([0.0, 0.0, phases[i].target * weight, 0.0, 0.0, 0.0])
            forces.append(self.shares[i, 2])
            order.insert(0, i)
        self.targeted = tuple(targeted)
        self.targeted_index = np.array(targeted, dtype=np.int64)
        self.held_forces = np.array(forces, dtype=float)
        self.others = tuple(others)
        self.others_split = bool(prescribed)
        self.rest = tuple(rest)
        self.prescribed = tuple(order)
        self.prescribed_index = np.array(order, dtype=np.int64)


class TimeData:
    """What the right-hand side reads of time t alone: `ps` the path's sample (None where the
    CoM is given), `com`, `g_eff` = g − p̈, and with a schedule at t the contacts' `offsets`
    and `offset_rates` along their normals, the split's ``SplitPlan`` and the prescribed
    contacts' `share_weights`, `floor_weights` and `floors` (in the plan's order)."""

    __slots__ = ("ps", "com", "g_eff", "offsets", "offset_rates", "plan", "share_weights", "floor_weights",
                 "floors")

    def __init__(self, compiled, t, com=None, com_acceleration=None):
        reference = compiled.reference
        if com is None:
            self.ps = reference.path.sample(t)
            com, com_acceleration = self.ps.position, self.ps.acceleration
        else:
            self.ps = None
        self.com = np.ascontiguousarray(com, dtype=float)
        self.g_eff = reference.model.gravity - np.asarray(com_acceleration, float)
        schedule = reference.schedule
        if schedule is None or t is None:
            self.offsets = self.offset_rates = self.plan = None
            return
        phases = schedule.phases(t)
        self.offsets = np.array([ph.offset for ph in phases])
        self.offset_rates = np.array([ph.offset_rate for ph in phases])
        self.plan = plan = compiled.plan(phases)
        order = plan.prescribed
        if order:
            self.share_weights = np.array([float(phases[i].share_weight) for i in order])
            self.floor_weights = np.array([float(phases[i].floor_weight) for i in order])
            self.floors = np.array([float(phases[i].floor) for i in order])


class CompiledRates:
    """A ``MotionReference``'s right-hand side, poses and splits in ``compiled_rates``' kernels
    (module docstring); the reference's arrays, contiguous, and the QP templates per subset."""

    def __init__(self, reference):
        m = reference.model
        n = m.n_contacts
        self.reference = reference
        self.rest_positions = np.ascontiguousarray(m.rest_positions, dtype=float)
        self.rest_rotations = np.ascontiguousarray(m.rest_rotations, dtype=float)
        self.normals = np.ascontiguousarray(reference._normals, dtype=float)
        self.K_fp = np.ascontiguousarray(m.K_fp, dtype=float)
        self.K_fd_inv = np.ascontiguousarray(reference._K_fd_inv, dtype=float)
        self.K_tp = np.ascontiguousarray(m.K_tp, dtype=float)
        self.K_td_inv = np.ascontiguousarray(reference._K_td_inv, dtype=float)
        self.mass = float(m.mass)
        self.everyone = tuple(range(n))
        self._zeros = np.zeros(n)
        self._zeros6 = np.zeros(6)
        self._templates = {}
        self._plans = {}

    def at(self, t: float, com=None, com_acceleration=None) -> TimeData:
        return TimeData(self, t, com, com_acceleration)

    def plan(self, phases) -> SplitPlan:
        """The ``SplitPlan`` of `phases`, one per combination of the contacts' modes and loads."""
        key = tuple((ph.mode, ph.target) for ph in phases)
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = SplitPlan(self.reference.model, phases)
        return plan

    def offsets(self, t: float) -> np.ndarray:
        """The contacts' offsets along their normals at t (the schedule's)."""
        return np.array([ph.offset for ph in self.reference.schedule.phases(t)])

    def poses(self, s, offsets=None) -> tuple[np.ndarray, np.ndarray]:
        """``MotionReference._poses``: displaced by `offsets` along the normals where given."""
        s = np.ascontiguousarray(s, dtype=float).reshape(-1)
        if offsets is None:
            offsets = self._zeros
        return compiled_rates.contact_poses(s, self.rest_positions, self.rest_rotations, offsets,
                                            self.normals, offsets is not self._zeros)

    def template(self, idx: tuple):
        """The QP of ``distribute_wrenches`` over the contacts `idx` but its equality rows:
        (H, f, A with the limits' rows, upper, lower, sense, idx as an index array)."""
        tpl = self._templates.get(idx)
        if tpl is None:
            ref = self.reference
            k = len(idx)
            wts = np.broadcast_to(np.asarray(ref.wrench_weights[list(idx)], float), (k, 6)).reshape(-1)
            if np.any(wts <= 0):
                raise ValueError("wrench weights must be positive")
            limits, lo, hi = split_limits([ref.model.contacts[i] for i in idx])
            tpl = (np.diag(wts), np.zeros(6 * k), np.vstack([np.zeros((6, 6 * k)), limits]),
                   np.concatenate([np.zeros(6), hi]), np.concatenate([np.zeros(6), lo]),
                   np.concatenate([np.full(6, 5), np.zeros(len(lo))]).astype(np.int32),
                   np.array(idx, dtype=np.int64))
            self._templates[idx] = tpl
        return tpl

    def least_norm(self, idx: tuple, com, g_eff, positions, rotations, applied):
        """``distribute_wrenches`` over the contacts `idx` (their rows of the weights), the
        others exerting `applied` (or None): (len(idx), 6), or None where daqp finds no split
        within the limits."""
        H, f, A0, upper, lower, sense, index = self.template(idx)
        A, bu, bl = compiled_rates.split_constraints(
            A0, upper, lower, positions, rotations, com, index, self.mass, g_eff,
            self._zeros6 if applied is None else applied, applied is not None)
        sol, _, flag, _ = daqp.solve(H, f, A, bu, bl, sense)
        if flag != 1:
            return None
        first = np.asarray(sol, float).reshape(len(idx), 6)
        weighting = self.reference.load_weighting
        if weighting is None:
            return first
        # ``load_weighted_wrenches``' second pass, in its operations: the same rows, the
        # tangential weights times s(f_z) of the first pass (no margin rows: those references
        # take the numpy path).
        scale = weighting.scale(first[:, 2])
        if np.all(scale == 1.0):
            return first
        w = np.diag(H).reshape(len(idx), 6).copy()
        w[:, 0:2] *= scale[:, None]
        sol, _, flag, _ = daqp.solve(np.diag(w.reshape(-1)), f, A, bu, bl, sense)
        if flag != 1:
            return None
        return np.asarray(sol, float).reshape(len(idx), 6)

    def split(self, at: TimeData, positions, rotations):
        """``split_wrenches``' least-norm split at `at` with the contacts at (positions,
        rotations) (with a schedule, ``_scheduled_split``), or None where a split leaves the
        contacts' limits."""
        com = at.com
        if self.reference.schedule is None:
            return self.least_norm(self.everyone, com, at.g_eff, positions, rotations, None)
        plan = at.plan
        shares = plan.shares
        if plan.others_split:
            held = None
            if plan.targeted:  # the held loads' wrench, which the split over `others` carries around
                held = compiled_rates.held_wrench(positions, rotations, com, plan.targeted_index,
                                                  plan.held_forces)
            share = self.least_norm(plan.others, com, at.g_eff, positions, rotations, held)
            if share is None:
                return None
            shares = shares.copy()
            shares[list(plan.others)] = share
        wl = np.zeros((len(self.everyone), 6))
        if plan.prescribed:
            applied = compiled_rates.prescribed_wrenches(
                positions, rotations, com, plan.prescribed_index, shares, at.share_weights, at.floor_weights,
                at.floors, wl)
        else:
            applied = np.zeros(6)
        if plan.rest:
            w_rest = self.least_norm(plan.rest, com, at.g_eff, positions, rotations, applied)
            if w_rest is None:
                return None
            wl[list(plan.rest)] = w_rest
        return wl

    def _time(self, t, com, com_acceleration) -> TimeData:
        ref = self.reference
        return self.at(ref.start_time if t is None and ref.schedule is not None else t, com, com_acceleration)

    def split_wrenches(self, com, com_acceleration, positions, rotations, t=None):
        """``MotionReference.split_wrenches``' wrenches, or None where the split leaves the limits."""
        return self.split(self._time(t, com, com_acceleration), np.ascontiguousarray(positions, dtype=float),
                          np.ascontiguousarray(rotations, dtype=float))

    def split_at_poses(self, com, com_acceleration, positions, rotations, t):
        """``MotionReference._split_at_poses``' wrenches, or None where the split leaves the limits."""
        positions = np.ascontiguousarray(positions, dtype=float)
        rotations = np.ascontiguousarray(rotations, dtype=float)
        at = self._time(t, com, com_acceleration)
        if self.reference.split_frames == "deflected":
            return self.split(at, positions, rotations)
        wl = self.split(at, positions, self.rest_rotations)
        return None if wl is None else compiled_rates.deflected_wrenches(rotations, self.rest_rotations, wl)

    def rhs(self):
        """ṡ(t, s) for the integrators, with what depends on t alone (``TimeData``) computed
        once per time: RK4's two midpoint stages share it, and a step's last stage often the
        next step's first."""
        times = {}

        def f(t, y):
            at = times.get(t)
            if at is None:
                if len(times) > 8:
                    times.clear()
                at = times[t] = self.at(t)
            return self.rates(t, y, at)[0]

        return f

    def rates(self, t: float, s, at: TimeData | None = None) -> tuple:
        """``MotionReference._rates`` at (t, s); `at`: t's ``TimeData`` where the caller holds it."""
        ref = self.reference
        at = self.at(t) if at is None else at
        s = np.ascontiguousarray(s, dtype=float).reshape(-1)
        pos, rot = self.poses(s, at.offsets)
        rest_frames = ref.split_frames == "rest"
        wl = self.split(at, pos, self.rest_rotations if rest_frames else rot)
        ok = True
        if wl is None:
            wl, ok = ref._numpy_split_at_poses(at.com, at.ps.acceleration, pos, rot, t)
            wl = np.ascontiguousarray(wl, dtype=float)
            rest_frames = False
        scheduled = at.offset_rates is not None
        ds, d_rate, w_world, wl = compiled_rates.deflection_rates(
            s, rot, wl, self.rest_rotations, rest_frames, self.K_fp, self.K_fd_inv, self.K_tp, self.K_td_inv,
            at.offset_rates if scheduled else self._zeros, self.normals, scheduled, 2.0)
        return ds, d_rate, w_world, wl, ok, at.ps
