"""`WholeBodyQP` (paper eq. 23): desired contact accelerations -> reference accelerations.

Decision variable ξ = q̈ (the joint accelerations). Objectives, stacked in
‖W_task (A_ob ξ − b_ob)‖²:

- one task per contact: J_rel,j q̈ = u_i − J̇_rel v (the contact's acceleration relative
  to the CoM frame, eq. 7), which depends on the joints alone (docs/modelling_notes.md §4);
- a posture task: q̈ = k_p (q_0 − q) − k_d q̇;
- optionally (`qp.hinge_load_high` > 0), a tipping contact's hinge task blended in place
  of its contact task: its pivot at the measured CoP held, its roll about the edge free
  (`hinge_contact`);
- a small regularization.

Bounds: |q̈| ≤ max_joint_acceleration. The floating-base rows of eq. (2) with the
measured contact wrenches then give the base acceleration (docs/modelling_notes.md §5), so
α̇_r is dynamically consistent: M_bb v̇_b = τ_g,b + (Jᵀ F)_b − (C v)_b − M_bj q̈.

Contact-force mode (the feet-damping baseline, as in ref. [21]): ξ = (v̇, w), the
whole acceleration and the contact wrenches; see `solve_contact_force`.

Solved with the dense active-set solver DAQP. A solver failure or a NaN falls back
to the unconstrained least-squares solution (then to q̈ = 0), and is recorded in the
run's event log (`events(context)`).
"""

from collections.abc import Sequence

import daqp
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer

from bfc_drake.math.compiled_kernels import (
    all_finite,
    base_acceleration,
    finite_inputs,
    interior_box_qp,
    whole_body_qp_step,
    whole_body_qp_terms,
)
from bfc_drake.math.so3 import axis_sine
from bfc_drake.math.wrenches import contact_wrench_cone
from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.robot.record import ContactSpec
from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.hinge_contact import add_hinge_tasks, hinge_blend, joint_acceleration_map


def posture_reference(plant, q0: np.ndarray):
    """Joint rows: (q index, v index) pairs and the reference angles, in v order."""
    pairs = []
    for i in plant.GetJointIndices():
        j = plant.get_joint(i)
        if j.num_velocities() == 1 and j.num_positions() == 1:
            pairs.append((j.position_start(), j.velocity_start()))
    pairs.sort(key=lambda p: p[1])
    iq = np.array([p[0] for p in pairs])
    iv = np.array([p[1] for p in pairs])
    return iq, iv, q0[iq]


class WholeBodyQP(LeafSystem):
    """Reference accelerations α̇_r from desired contact accelerations (eq. 23)."""

    def __init__(self, controller_plant, contacts: Sequence[ContactSpec], base_body: str, q0, config,
                 contact_force_mode=False, contact_limits=None):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order; `base_body`: its
        floating base."""
        super().__init__()
        self._kin = RobotKinematics.shared(controller_plant, contacts, base_body)
        self._force_mode = contact_force_mode
        self._cfg = config
        self._n = len(contacts)
        nx = controller_plant.num_multibody_states()
        self._nq = controller_plant.num_positions()
        self._nv = controller_plant.num_velocities()
        self._iq, self._iv, self._q_ref = posture_reference(controller_plant, np.asarray(q0))
        assert np.array_equal(self._iv, self._kin.joint_v), "joints must fill the non-base v's"
        nj = len(self._iv)
        self._base_v = np.arange(self._kin.base_v.start, self._kin.base_v.stop)
        self._zero_v = np.zeros(self._nv)
        self._bound = np.full(nj, config.max_joint_acceleration)
        self._no_rows = np.zeros((0, nj))
        self._limits = contact_limits
        self._log = SystemEventLog(self, "WholeBodyQP")
        self._state_in = self.DeclareVectorInputPort("estimated_state", nx)
        self._accel_in = self.DeclareVectorInputPort("desired_contact_accelerations", 6 * self._n)
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * self._n)
        # Inputs only (not time): the loggers' evaluation after an update is then reused
        # by the next tick instead of solving the QP twice.
        inputs = {self.all_input_ports_ticket()}
        if not contact_force_mode:
            self.DeclareVectorOutputPort("reference_acceleration", self._nv, self._calc,
                                         prerequisites_of_calc=inputs)
            return
        # Contact-force mode (the baseline, ref. [21]): ξ = (v̇, contact wrenches).
        self._com_in = self.DeclareVectorInputPort("desired_com_acceleration", 3)
        self._target_in = self.DeclareVectorInputPort("desired_wrenches", 6 * self._n)
        self._cones = [contact_wrench_cone(mu, hx, hy) for (hx, hy, mu) in contact_limits]
        # The base orientation task's reference: [captured, R_WB (row-major)] at
        # initialization (the first tick's estimated state).
        self._base_R0 = self.DeclareDiscreteState(10)
        self.DeclareInitializationDiscreteUpdateEvent(self._capture_base_rotation)
        self._solution = self.DeclareCacheEntry(
            "solution",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(self._nv + 6 * self._n)),
                          calc=self._calc_solution),
            prerequisites_of_calc=inputs | {self.discrete_state_ticket(self._base_R0)},
        )
        ticket = {self._solution.ticket()}
        self.DeclareVectorOutputPort(
            "reference_acceleration", self._nv,
            lambda c, o: o.SetFromVector(self._solution.Eval(c)[:self._nv]), prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "contact_wrenches", 6 * self._n,
            lambda c, o: o.SetFromVector(self._solution.Eval(c)[self._nv:]), prerequisites_of_calc=ticket)

    def events(self, context) -> list[dict]:
        """The run's events (QP fallbacks, NaN guards) in `context` (this system's)."""
        return self._log.events(context)

    def base_rotation_reference(self, context) -> np.ndarray | None:
        """Contact-force mode: the base rotation R_WB captured at initialization (None
        before, or if the estimated state was not finite then)."""
        x = context.get_discrete_state(self._base_R0).value()
        return x[1:].reshape(3, 3).copy() if x[0] != 0.0 else None

    def _capture_base_rotation(self, context, discrete_state):
        x = self._state_in.Eval(context)
        value = np.zeros(10)
        if all_finite(x):
            self._kin.set_state(x)
            value[0] = 1.0
            value[1:] = self._kin.base.EvalPoseInWorld(self._kin.context).rotation().matrix().ravel()
        discrete_state.set_value(self._base_R0, value)

    def solve(self, x, u_des, wrenches, time=0.0):
        """Returns (α̇_r, status) for a state, desired contact accelerations and wrenches
        (`compiled_kernels.whole_body_qp_terms` and `base_acceleration`).

        The common tick, a finite QP whose minimizer lies inside the box, is one kernel
        call (`compiled_kernels.whole_body_qp_step`); any other takes the steps one by
        one, from the same terms."""
        return self._solve(x, u_des, wrenches, all_finite(wrenches))

    def _solve(self, x, u_des, wrenches, wrenches_finite: bool):
        """`solve`, with the wrenches' finiteness known (non-finite ones are left out of the
        base's rows)."""
        cfg = self._cfg
        kin = self._kin
        kin.set_state(x)
        q, v = x[:self._nq], x[self._nq:]
        J_rel, bias = kin.relative_jacobians()
        M, Cv, tau_g = kin.dynamics()
        F = kin.generalized_contact_forces(wrenches) if wrenches_finite else self._zero_v
        if cfg.hinge_load_high > 0.0 and wrenches_finite and self._limits is not None:
            blend, cops, axes = hinge_blend(wrenches, self._limits, cfg.hinge_load_high, cfg.hinge_load_low,
                                            cfg.hinge_edge_low, cfg.hinge_edge_high)
            if np.any(blend > 0.0):
                H, f = whole_body_qp_terms(J_rel, bias, u_des, q, v, self._iq, self._iv, self._q_ref,
                                           cfg.posture_kp, cfg.posture_kd, cfg.contact_weight,
                                           cfg.posture_weight, cfg.regularization)
                E, e = joint_acceleration_map(M, tau_g, F, Cv, self._base_v, self._iv)
                H, f = add_hinge_tasks(H, f, kin, J_rel, bias, u_des, v, blend, cops, axes, cfg.hinge_damping,
                                       cfg.hinge_roll_weight, cfg.contact_weight, E, e, self._iv)
                return self._solve_terms(H, f, M, tau_g, F, Cv)
        vdot, done = whole_body_qp_step(J_rel, bias, u_des, q, v, self._iq, self._iv, self._q_ref,
                                        cfg.posture_kp, cfg.posture_kd, cfg.contact_weight,
                                        cfg.posture_weight, cfg.regularization, self._bound, M, tau_g, F, Cv,
                                        self._base_v)
        if done:
            return vdot, "ok"
        H, f = whole_body_qp_terms(J_rel, bias, u_des, q, v, self._iq, self._iv, self._q_ref,
                                   cfg.posture_kp, cfg.posture_kd, cfg.contact_weight,
                                   cfg.posture_weight, cfg.regularization)
        return self._solve_terms(H, f, M, tau_g, F, Cv)

    def _solve_terms(self, H, f, M, tau_g, F, Cv):
        """The box QP of H, f (with its fallbacks) and the base acceleration of its q̈."""
        status = "ok"
        bound = self._bound
        if not (all_finite(H) and all_finite(f)):
            qdd, status = np.zeros(len(self._iv)), "nan_input"
        else:
            # The box is seldom active: then the QP's solution is H's own (DAQP's to
            # round-off), and DAQP is only called when a bound binds.
            qdd, inside = interior_box_qp(H, f, bound)
            exitflag = 1
            if not inside:
                qdd, _, exitflag, _ = daqp.solve(H, f, self._no_rows, bound, -bound)
            if exitflag < 1 or not all_finite(qdd):
                status = f"qp_failed(exitflag={exitflag})"
                qdd = np.clip(np.linalg.lstsq(H, -f, rcond=None)[0], -bound, bound)
                if not np.isfinite(qdd).all():
                    qdd = np.zeros(len(self._iv))
        return base_acceleration(M, tau_g, F, Cv, qdd, self._base_v, self._iv), status

    def solve_contact_force(self, x, a_des, com_acc_des, wrench_des, base_R0=None):
        """Contact-force mode: min Σ‖tasks‖² over ξ = (v̇, w) subject to eq. (2)'s base rows.

        Tasks: CoM acceleration, each contact's world spatial acceleration (the foot
        damping tasks), wrench tracking, base orientation (toward `base_R0`, the
        initial R_WB; None: the current one, no orientation error) and posture.
        Constraints: M_b v̇ + (C v)_b − τ_g,b = (Σ J_cᵀ F_c(w))_b, each wrench in its
        contact cone (friction pyramid, CoP in the sole, yaw torque), f_z ≥ f_min.
        Returns (v̇, w, status).
        """
        cfg, kin, n, nv = self._cfg, self._kin, self._n, self._nv
        kin.set_state(x)
        q, v = x[:self._nq], x[self._nq:]
        contacts = kin.contacts()
        M, Cv, tau_g = kin.dynamics()
        p, c, W = kin.plant, kin.context, kin.world
        J_com = p.CalcJacobianCenterOfMassTranslationalVelocity(c, JacobianWrtVariable.kV, W, W)
        a_com = p.CalcBiasCenterOfMassTranslationalAcceleration(c, JacobianWrtVariable.kV, W, W)
        nx = nv + 6 * n
        rows, rhs, wts = [], [], []

        def task(A_v, b, weight, A_w=None):
            A = np.zeros((A_v.shape[0], nx))
            A[:, :nv] = A_v
            if A_w is not None:
                A[:, nv:] = A_w
            rows.append(A)
            rhs.append(b)
            wts.append(np.full(A.shape[0], weight))

        task(J_com, com_acc_des - a_com, cfg.com_weight)
        kV = JacobianWrtVariable.kV
        for k, ck in enumerate(contacts):
            bias = p.CalcBiasSpatialAcceleration(c, kV, kin.frames[k], np.zeros(3), W, W)
            J = np.vstack([ck.J_W[3:], ck.J_W[:3]])  # (linear, angular)
            b = np.concatenate([bias.translational(), bias.rotational()])
            task(J, a_des[6 * k:6 * k + 6] - b, cfg.contact_weight)
        R = kin.base.EvalPoseInWorld(c).rotation().matrix()
        R0 = R if base_R0 is None else base_R0
        w_B = kin.base.EvalSpatialVelocityInWorld(c).rotational()
        J_B = p.CalcJacobianSpatialVelocity(c, kV, kin.base_frame, np.zeros(3), W, W)
        A_B = p.CalcBiasSpatialAcceleration(c, kV, kin.base_frame, np.zeros(3), W, W)
        wdot_B = cfg.base_kp * axis_sine(R0 @ R.T) - cfg.base_kd * w_B
        task(J_B[:3], wdot_B - A_B.rotational(), cfg.base_weight)
        jv = self._iv
        S = np.zeros((len(jv), nv))
        S[np.arange(len(jv)), jv] = 1.0
        qdd_post = cfg.posture_kp * (self._q_ref - q[self._iq]) - cfg.posture_kd * v[jv]
        task(S, qdd_post, cfg.posture_weight)
        Aw = np.zeros((6 * n, nx))
        Aw[:, nv:] = np.eye(6 * n)
        rows.append(Aw)
        rhs.append(wrench_des)
        wts.append(np.full(6 * n, cfg.wrench_weight))
        A = np.vstack(rows)
        b = np.concatenate(rhs)
        Wt = np.concatenate(wts)
        H = A.T @ (Wt[:, None] * A) + cfg.regularization * np.eye(nx)
        f = -A.T @ (Wt * b)
        # Equality: the floating-base rows of eq. (2), with the decision wrenches.
        G = np.zeros((nv, 6 * n))  # generalized force per unit local wrench
        for k, ck in enumerate(contacts):
            Rc = ck.X_WC.rotation().matrix()
            G[:, 6 * k:6 * k + 3] = ck.J_W[3:].T @ Rc
            G[:, 6 * k + 3:6 * k + 6] = ck.J_W[:3].T @ Rc
        bv = kin.base_v
        A_eq = np.hstack([M[bv], -G[bv]])
        b_eq = (tau_g - Cv)[bv]
        cone_rows = []
        for k, cone in enumerate(self._cones):
            blk = np.zeros((cone.shape[0] + 1, nx))
            blk[:-1, nv + 6 * k:nv + 6 * k + 6] = cone
            blk[-1, nv + 6 * k + 2] = -1.0  # −f_z ≤ −f_min
            cone_rows.append(blk)
        A_in = np.vstack(cone_rows)
        b_in = np.concatenate([np.append(np.zeros(cone.shape[0]), -cfg.min_normal_force)
                               for cone in self._cones])
        A_all = np.vstack([A_eq, A_in])
        upper = np.concatenate([b_eq, b_in])
        lower = np.concatenate([b_eq, np.full(len(b_in), -1e30)])
        sense = np.concatenate([np.full(len(b_eq), 5), np.zeros(len(b_in))]).astype(np.int32)
        sol, _, exitflag, _ = daqp.solve(H, f, A_all, upper, lower, sense)
        if exitflag < 1 or not np.isfinite(sol).all():
            return None, None, f"qp_failed(exitflag={exitflag})"
        return sol[:nv], sol[nv:], "ok"

    def _calc_solution(self, context, value):
        x = self._state_in.Eval(context)
        a = self._accel_in.Eval(context)
        com = self._com_in.Eval(context)
        wd = self._target_in.Eval(context)
        finite = all(np.isfinite(z).all() for z in (x, a, com, wd))
        vdot = w = None
        status = "nan_input"
        if finite:
            vdot, w, status = self.solve_contact_force(x, a, com, wd, self.base_rotation_reference(context))
        if vdot is None:
            # Fallback: the kinematic QP with the measured wrenches (always feasible).
            self._log.record(context, "qp_fallback", status)
            wr = self._wrench_in.Eval(context)
            if finite:
                vdot, _ = self.solve(x, np.zeros(6 * self._n), wr)
            else:
                vdot = np.zeros(self._nv)
            w = wr if np.isfinite(wr).all() else np.zeros(6 * self._n)
        value.set_value(np.concatenate([vdot, w]))

    def _calc(self, context, output):
        x = self._state_in.Eval(context)
        u = self._accel_in.Eval(context)
        wr = self._wrench_in.Eval(context)
        inputs_finite, wrenches_finite = finite_inputs(x, u, wr)
        if not inputs_finite:
            self._log.record(context, "nan_guard", "non-finite state or desired accelerations")
            output.SetFromVector(np.zeros(self._nv))
            return
        vdot, status = self._solve(x, u, wr, wrenches_finite)
        if status != "ok":
            self._log.record(context, "qp_fallback", status)
        output.SetFromVector(vdot)
