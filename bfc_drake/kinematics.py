"""Whole-body quantities the controllers need, from a controller plant and its context.

Relative contact kinematics (design.md point 4): the reduced model's state holds each
contact's pose in the CoM frame (origin at the CoM, orientation of the base), so

    p_rel = Rᵀ (p_c − p_com),            R_rel = Rᵀ R_c,
    ṗ_rel = Rᵀ (ṗ_c − ṗ_com − ω × r),    ω_rel = Rᵀ (ω_c − ω),     r = p_c − p_com,

and the BFC's outputs u_i = (p̈_rel, ω̇_rel) (eq. 7) map to accelerations through

    u_i = J_rel v̇ + J̇_rel v,

    J_rel,lin = Rᵀ (J_v,c − J_v,com + S(r) J_ω),    J_rel,ang = Rᵀ (J_ω,c − J_ω),
    bias_lin  = Rᵀ (a_c − a_com − ω̇ × r − 2 ω × ṙ + ω × (ω × r)) at v̇ = 0,
    bias_ang  = Rᵀ (α_c − α_b − ω × (ω_c − ω)) at v̇ = 0.

These depend on the joints alone: the base columns of J_rel vanish (tested).
"""

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from bfc_drake.robot import BASE_BODY, CONTACTS


def cross(a, b) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~50 µs a call here: too slow per tick)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@dc.dataclass
class ContactKinematics:
    """One contact, at the current state."""

    X_WC: object  # RigidTransform of the contact frame in world
    p_rel: np.ndarray  # contact position in the CoM frame
    R_rel: np.ndarray  # contact orientation relative to the base
    v_rel: np.ndarray  # d/dt p_rel
    w_rel: np.ndarray  # ω_c,b in the base frame
    J_rel: np.ndarray  # (6, nv): rows (p̈_rel, ω̇_rel)
    bias_rel: np.ndarray  # (6,)
    J_W: np.ndarray  # (6, nv) spatial velocity Jacobian [ω; v] of the contact frame, in world


class RobotKinematics:
    """Per-tick kinematics of the robot in a controller plant (one context, reused)."""

    def __init__(self, plant, contact_names):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.contact_names = list(contact_names)
        self.frames = [plant.GetFrameByName(CONTACTS[n].frame) for n in self.contact_names]
        self.base = plant.GetBodyByName(BASE_BODY)
        self.base_frame = self.base.body_frame()
        self.world = plant.world_frame()
        self.nv = plant.num_velocities()
        self.base_v = slice(self.base.floating_velocities_start_in_v(),
                            self.base.floating_velocities_start_in_v() + 6)
        mask = np.ones(self.nv, bool)
        mask[self.base_v] = False
        self.joint_v = np.flatnonzero(mask)

    def set_state(self, x: np.ndarray) -> None:
        self.plant.SetPositionsAndVelocities(self.context, x)

    def com(self):
        p, c = self.plant, self.context
        return p.CalcCenterOfMassPositionInWorld(c), p.CalcCenterOfMassTranslationalVelocityInWorld(c)

    def world_jacobians(self) -> list:
        """(X_WC, J_W) per contact: enough for Jᵀ F (eq. 3)."""
        p, c, W = self.plant, self.context, self.world
        out = []
        for frame in self.frames:
            J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)
            out.append(ContactKinematics(frame.CalcPoseInWorld(c), *([None] * 6), J))
        return out

    def contacts(self, with_jacobians: bool = True) -> list[ContactKinematics]:
        p, c, W = self.plant, self.context, self.world
        kV = JacobianWrtVariable.kV
        X_WB = self.base.EvalPoseInWorld(c)
        R = X_WB.rotation().matrix()
        V_WB = self.base.EvalSpatialVelocityInWorld(c)
        w = V_WB.rotational()
        p_com = p.CalcCenterOfMassPositionInWorld(c)
        v_com = p.CalcCenterOfMassTranslationalVelocityInWorld(c)
        if with_jacobians:
            J_com = p.CalcJacobianCenterOfMassTranslationalVelocity(c, kV, W, W)
            a_com = p.CalcBiasCenterOfMassTranslationalAcceleration(c, kV, W, W)
            J_B = p.CalcJacobianSpatialVelocity(c, kV, self.base_frame, np.zeros(3), W, W)
            A_B = p.CalcBiasSpatialAcceleration(c, kV, self.base_frame, np.zeros(3), W, W)
            J_wB = J_B[:3]
            alpha_B = A_B.rotational()
        out = []
        for frame in self.frames:
            X_WC = frame.CalcPoseInWorld(c)
            V_WC = frame.CalcSpatialVelocityInWorld(c)
            w_c, v_c = V_WC.rotational(), V_WC.translational()
            r = X_WC.translation() - p_com
            rdot = v_c - v_com
            p_rel = R.T @ r
            v_rel = R.T @ (rdot - cross(w, r))
            R_rel = R.T @ X_WC.rotation().matrix()
            w_rel = R.T @ (w_c - w)
            J_rel = bias = J_W = None
            if with_jacobians:
                J_W = p.CalcJacobianSpatialVelocity(c, kV, frame, np.zeros(3), W, W)
                A_C = p.CalcBiasSpatialAcceleration(c, kV, frame, np.zeros(3), W, W)
                J_lin = R.T @ (J_W[3:] - J_com + skew(r) @ J_wB)
                J_ang = R.T @ (J_W[:3] - J_wB)
                J_rel = np.vstack([J_lin, J_ang])
                b_lin = R.T @ (
                    A_C.translational() - a_com - cross(alpha_B, r)
                    - 2 * cross(w, rdot) + cross(w, cross(w, r))
                )
                b_ang = R.T @ (A_C.rotational() - alpha_B - cross(w, w_c - w))
                bias = np.concatenate([b_lin, b_ang])
            out.append(ContactKinematics(X_WC, p_rel, R_rel, v_rel, w_rel, J_rel, bias, J_W))
        return out

    def dynamics(self):
        """M, C v, τ_g (Drake: M v̇ + C v = τ_g + τ + Jᵀ F)."""
        p, c = self.plant, self.context
        return p.CalcMassMatrix(c), p.CalcBiasTerm(c), p.CalcGravityGeneralizedForces(c)

    def coriolis_matrix(self, M: np.ndarray, Cv: np.ndarray, eps: float = 1e-6) -> np.ndarray:
        """A C(q, v) with C v = bias and Ṁ − 2C skew (drake_idioms.md §3).

        Ṁ by central differences along q̇; r = Cv − ½Ṁv has vᵀr = 0, and
        C = ½Ṁ + (r vᵀ − v rᵀ)/‖v‖² adds the skew part that restores C v = bias.
        """
        p, c = self.plant, self.context
        q = p.GetPositions(c)
        v = p.GetVelocities(c)
        qd = p.MapVelocityToQDot(c, v)
        p.SetPositions(c, q + eps * qd)
        M_plus = p.CalcMassMatrix(c)
        p.SetPositions(c, q - eps * qd)
        M_minus = p.CalcMassMatrix(c)
        p.SetPositions(c, q)
        Mdot = (M_plus - M_minus) / (2 * eps)
        C = 0.5 * Mdot
        vv = float(v @ v)
        if vv > 1e-12:
            r = Cv - 0.5 * Mdot @ v
            C = C + (np.outer(r, v) - np.outer(v, r)) / vv
        return C
