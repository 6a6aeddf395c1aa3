"""`WholeBodyQP` (paper eq. 23): desired contact accelerations -> reference accelerations.

Decision variable ξ = q̈ (the joint accelerations). Objectives, stacked in
‖W_task (A_ob ξ − b_ob)‖²:

- one task per contact: J_rel,j q̈ = u_i − J̇_rel v (the contact's acceleration relative
  to the CoM frame, eq. 7), which depends on the joints alone (design.md point 4);
- a posture task: q̈ = k_p (q_0 − q) − k_d q̇;
- a small regularization.

Bounds: |q̈| ≤ max_joint_acceleration. The floating-base rows of eq. (2) with the
measured contact wrenches then give the base acceleration (design.md point 5), so
α̇_r is dynamically consistent: M_bb v̇_b = τ_g,b + (Jᵀ F)_b − (C v)_b − M_bj q̈.

Solved with the dense active-set solver DAQP. A solver failure or a NaN falls back
to the unconstrained least-squares solution (then to q̈ = 0), and is recorded in
`events`.
"""

import daqp
import numpy as np
from pydrake.systems.framework import LeafSystem

from bfc_drake.kinematics import RobotKinematics
from bfc_drake.systems.sensors import unpack_wrenches


def generalized_contact_forces(contacts, wrenches) -> np.ndarray:
    """F of eq. (3): Σ J_cᵀ w_c, with w_c = (f, τ) in the contact frame."""
    F = 0.0
    for k, (f, tau) in zip(contacts, unpack_wrenches(wrenches), strict=True):
        R = k.X_WC.rotation().matrix()
        F = F + k.J_W.T @ np.concatenate([R @ tau, R @ f])
    return F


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

    def __init__(self, controller_plant, contact_names, q0, config):
        super().__init__()
        self._kin = RobotKinematics(controller_plant, contact_names)
        self._cfg = config
        self._n = len(contact_names)
        nx = controller_plant.num_multibody_states()
        self._nq = controller_plant.num_positions()
        self._nv = controller_plant.num_velocities()
        self._iq, self._iv, self._q_ref = posture_reference(controller_plant, np.asarray(q0))
        assert np.array_equal(self._iv, self._kin.joint_v), "joints must fill the non-base v's"
        self.events = []
        self._last = np.zeros(len(self._iv))
        self._state_in = self.DeclareVectorInputPort("estimated_state", nx)
        self._accel_in = self.DeclareVectorInputPort("desired_contact_accelerations", 6 * self._n)
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * self._n)
        # Inputs only (not time): the loggers' evaluation after an update is then reused
        # by the next tick instead of solving the QP twice.
        self.DeclareVectorOutputPort("reference_acceleration", self._nv, self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _record(self, context, kind, detail):
        if len(self.events) < 1000:
            self.events.append({"time": context.get_time(), "system": "WholeBodyQP",
                                "kind": kind, "detail": detail})

    def solve(self, x, u_des, wrenches, time=0.0):
        """Returns (α̇_r, status) for a state, desired contact accelerations and wrenches."""
        cfg = self._cfg
        kin = self._kin
        kin.set_state(x)
        q, v = x[:self._nq], x[self._nq:]
        contacts = kin.contacts()
        jv = self._iv
        rows, rhs, w = [], [], []
        for k, c in enumerate(contacts):
            rows.append(c.J_rel[:, jv])
            rhs.append(u_des[6 * k:6 * k + 6] - c.bias_rel)
            w.append(np.full(6, cfg.contact_weight))
        nj = len(jv)
        qdd_post = cfg.posture_kp * (self._q_ref - q[self._iq]) - cfg.posture_kd * v[jv]
        rows.append(np.eye(nj))
        rhs.append(qdd_post)
        w.append(np.full(nj, cfg.posture_weight))
        A = np.vstack(rows)
        b = np.concatenate(rhs)
        Wt = np.concatenate(w)
        H = A.T @ (Wt[:, None] * A) + cfg.regularization * np.eye(nj)
        f = -A.T @ (Wt * b)
        status = "ok"
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(f))):
            qdd, status = np.zeros(nj), "nan_input"
        else:
            bound = np.full(nj, cfg.max_joint_acceleration)
            qdd, _, exitflag, _ = daqp.solve(H, f, np.zeros((0, nj)), bound, -bound)
            if exitflag < 1 or not np.all(np.isfinite(qdd)):
                status = f"qp_failed(exitflag={exitflag})"
                qdd = np.clip(np.linalg.lstsq(H, -f, rcond=None)[0], -bound, bound)
                if not np.all(np.isfinite(qdd)):
                    qdd = np.zeros(nj)
        M, Cv, tau_g = kin.dynamics()
        vdot = np.zeros(self._nv)
        vdot[jv] = qdd
        F = generalized_contact_forces(contacts, wrenches) if np.all(np.isfinite(wrenches)) else 0.0
        b_ = kin.base_v
        rhs_b = (tau_g + F - Cv)[b_] - M[b_][:, jv] @ qdd
        vdot[b_] = np.linalg.solve(M[b_, b_], rhs_b)
        return vdot, status

    def _calc(self, context, output):
        x = self._state_in.Eval(context)
        u = self._accel_in.Eval(context)
        wr = self._wrench_in.Eval(context)
        if not np.all(np.isfinite(x)) or not np.all(np.isfinite(u)):
            self._record(context, "nan_guard", "non-finite state or desired accelerations")
            output.SetFromVector(np.zeros(self._nv))
            return
        vdot, status = self.solve(x, u, wr, context.get_time())
        if status != "ok":
            self._record(context, "qp_fallback", status)
        output.SetFromVector(vdot)
