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

**Computed once per tick** (issue 9): `RobotKinematics.shared(plant, contact_names)`
is one instance per controller plant and contact list, which every system of a
closed loop uses. Its results are memoized per state: `set_state(x)` with the
state of the last call (bit for bit) keeps them, another state clears them. So the
estimator, the QP and the torque layer of one tick share one mass matrix, one set
of Jacobians and bias terms and one relative contact kinematics; the Coriolis
matrix's Ṁ is taken in a scratch context, which leaves the shared one's Drake
caches intact. The returned arrays are shared: callers must not modify them.
"""

import dataclasses as dc
import weakref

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


_SHARED = weakref.WeakKeyDictionary()  # plant -> {contact names: RobotKinematics}


class RobotKinematics:
    """Per-tick kinematics of the robot in a controller plant (one context, reused),
    memoized per state (module docstring)."""

    @classmethod
    def shared(cls, plant, contact_names) -> "RobotKinematics":
        """The one instance for `plant` and these contacts (created on first use)."""
        per_plant = _SHARED.setdefault(plant, {})
        key = tuple(contact_names)
        if key not in per_plant:
            per_plant[key] = cls(plant, key)
        return per_plant[key]

    def __init__(self, plant, contact_names):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self._scratch = plant.CreateDefaultContext()  # Ṁ's perturbed positions
        self._x = None  # the state of the memo, a private copy
        self._x_bytes = b""
        self._memo = {}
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
        # The floating joint's velocities are (ω_WB, v_WBo), both in world.
        self._base_lin = slice(self.base_v.start + 3, self.base_v.start + 6)
        self.mass = plant.CalcTotalMass(self.context)
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), float)

    def set_state(self, x: np.ndarray) -> None:
        """Move to state x; the memo survives when x is the memo's state bit for bit."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if self._x is not None and key == self._x_bytes:
            return
        self.plant.SetPositionsAndVelocities(self.context, x)
        self._x = x.copy()
        self._x_bytes = key
        self._memo.clear()

    def _memoized(self, key, compute):
        value = self._memo.get(key)
        if value is None:
            value = compute()
            if self._x is not None:  # a context set by hand (tests) is not memoized
                self._memo[key] = value
        return value

    def com(self):
        """(p_com, v_com), world."""
        def compute():
            p, c = self.plant, self.context
            return (p.CalcCenterOfMassPositionInWorld(c),
                    p.CalcCenterOfMassTranslationalVelocityInWorld(c))
        return self._memoized("com", compute)

    def base_pose_velocity(self):
        """(R_WB as a 3×3 array, ω_WB in world)."""
        def compute():
            c = self.context
            return (self.base.EvalPoseInWorld(c).rotation().matrix(),
                    self.base.EvalSpatialVelocityInWorld(c).rotational())
        return self._memoized("base", compute)

    def world_jacobians(self) -> list:
        """(X_WC, J_W) per contact: enough for Jᵀ F (eq. 3). The same numbers as
        `contacts()`'s, and taken from it when it was computed at this state."""
        full = self._memo.get("contacts_J")
        if full is not None:
            return full
        def compute():
            p, c, W = self.plant, self.context, self.world
            out = []
            for frame in self.frames:
                J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)
                out.append(ContactKinematics(frame.CalcPoseInWorld(c), *([None] * 6), J))
            return out
        return self._memoized("world_J", compute)

    def contacts(self, with_jacobians: bool = True) -> list[ContactKinematics]:
        """Each contact's relative kinematics; with Jacobians and bias terms on request
        (the positions and velocities are the same numbers either way)."""
        if self._x is None:  # a context set by hand: as asked, not memoized
            return self._contacts(with_jacobians)
        # Memoized: with Jacobians always, since the QP needs them at the same state.
        return self._memoized("contacts_J", lambda: self._contacts(True))

    def _contacts(self, with_jacobians: bool) -> list[ContactKinematics]:
        """Module docstring's formulas, for all contacts at once (n × 3 arrays).

        The CoM's Jacobian and bias acceleration come from the floating base's
        translational rows of M and C v (`com_jacobian_bias`), which are needed anyway.
        """
        p, c, W = self.plant, self.context, self.world
        kV = JacobianWrtVariable.kV
        R, w = self.base_pose_velocity()
        RT = R.T
        p_com, v_com = self.com()
        n = len(self.frames)
        X = [frame.CalcPoseInWorld(c) for frame in self.frames]
        V = [frame.CalcSpatialVelocityInWorld(c) for frame in self.frames]
        r = np.array([x.translation() for x in X]) - p_com  # (n, 3)
        w_c = np.array([v.rotational() for v in V])
        rdot = np.array([v.translational() for v in V]) - v_com
        R_WC = np.array([x.rotation().matrix() for x in X])  # (n, 3, 3)
        p_rel = r @ R  # rows: Rᵀ r
        Sw_T = skew(w).T  # rows @ Sw_T: ω × each row
        w_x_r = r @ Sw_T
        v_rel = (rdot - w_x_r) @ R
        R_rel = RT @ R_WC
        dw = w_c - w
        w_rel = dw @ R
        if not with_jacobians:
            return [ContactKinematics(X[k], p_rel[k], R_rel[k], v_rel[k], w_rel[k], None, None, None)
                    for k in range(n)]
        J_com, a_com = self.com_jacobian_bias()
        J_B = p.CalcJacobianSpatialVelocity(c, kV, self.base_frame, np.zeros(3), W, W)
        alpha_B = p.CalcBiasSpatialAcceleration(c, kV, self.base_frame, np.zeros(3), W, W).rotational()
        J_wB = J_B[:3]
        J_W = np.array([p.CalcJacobianSpatialVelocity(c, kV, f, np.zeros(3), W, W) for f in self.frames])
        A = [p.CalcBiasSpatialAcceleration(c, kV, f, np.zeros(3), W, W) for f in self.frames]
        a_c = np.array([a.translational() for a in A])
        alpha_c = np.array([a.rotational() for a in A])
        J_rel = np.empty((n, 6, self.nv))
        # S(r) J_ω, row by row: (r × J_ω columns).
        Sr = np.empty((n, 3, self.nv))
        Sr[:, 0] = r[:, 1, None] * J_wB[2] - r[:, 2, None] * J_wB[1]
        Sr[:, 1] = r[:, 2, None] * J_wB[0] - r[:, 0, None] * J_wB[2]
        Sr[:, 2] = r[:, 0, None] * J_wB[1] - r[:, 1, None] * J_wB[0]
        J_rel[:, :3] = RT @ (J_W[:, 3:] - J_com + Sr)
        J_rel[:, 3:] = RT @ (J_W[:, :3] - J_wB)
        bias = np.empty((n, 6))
        bias[:, :3] = (a_c - a_com - r @ skew(alpha_B).T - 2 * (rdot @ Sw_T) + w_x_r @ Sw_T) @ R
        bias[:, 3:] = (alpha_c - alpha_B - dw @ Sw_T) @ R
        if self._x is not None:
            # Stacked, for Jᵀ F and the estimator's contact_states.
            flat = np.concatenate([p_rel, R_rel.reshape(n, 9), v_rel, w_rel], axis=1).reshape(-1)
            self._memo["stacked"] = (J_W, R_WC, flat)
        return [ContactKinematics(X[k], p_rel[k], R_rel[k], v_rel[k], w_rel[k], J_rel[k], bias[k], J_W[k])
                for k in range(n)]

    def generalized_contact_forces(self, wrenches: np.ndarray) -> np.ndarray:
        """F of eq. (3), Σ J_cᵀ (R_c τ, R_c f), for wrenches (f, τ) per contact in the
        contact frames; memoized per state and wrench vector (the QP and the torque
        layer use the same measured wrenches)."""
        wrenches = np.asarray(wrenches, float)
        key = ("F", wrenches.tobytes())
        F = self._memo.get(key)
        if F is None:
            if self._x is not None:
                self.contacts()  # memoizes the stacked Jacobians
                J_W, R_WC, _ = self._memo["stacked"]
                w = wrenches.reshape(-1, 6)
                G = np.empty_like(w)  # (R τ, R f) per contact: world, angular first
                G[:, :3] = np.einsum("kij,kj->ki", R_WC, w[:, 3:])
                G[:, 3:] = np.einsum("kij,kj->ki", R_WC, w[:, :3])
                F = np.einsum("kij,ki->j", J_W, G)
                self._memo[key] = F
            else:
                F = 0.0
                for k, c in enumerate(self.world_jacobians()):
                    R = c.X_WC.rotation().matrix()
                    f, tau = wrenches[6 * k:6 * k + 3], wrenches[6 * k + 3:6 * k + 6]
                    F = F + c.J_W.T @ np.concatenate([R @ tau, R @ f])
        return F

    def contact_states(self) -> np.ndarray:
        """The estimator's `contact_states` vector: per contact p_rel, R_rel (row-major),
        v_rel, ω_rel, stacked."""
        if self._x is not None:
            self.contacts()
            return self._memo["stacked"][2]
        out = []
        for k in self.contacts(with_jacobians=False):
            out += [k.p_rel, k.R_rel.ravel(), k.v_rel, k.w_rel]
        return np.concatenate(out)

    def com_jacobian_bias(self):
        """(J_com (3 × nv), its bias acceleration J̇_com v), world, from the dynamics.

        The floating base's translational velocity is v_WBo in world, so its
        generalized momentum is the linear momentum: those rows of M are m·J_com, and
        those of C v (inverse dynamics at v̇ = 0, no gravity) are m·J̇_com v. Equal to
        Drake's CalcJacobianCenterOfMassTranslationalVelocity and
        CalcBiasCenterOfMassTranslationalAcceleration to round-off (tested), at a
        fraction of the cost (the latter takes ~85 µs).
        """
        def compute():
            M, Cv, _ = self.dynamics()
            lin = self._base_lin
            return M[lin] / self.mass, Cv[lin] / self.mass
        return self._memoized("com_J", compute)

    def dynamics(self):
        """M, C v, τ_g (Drake: M v̇ + C v = τ_g + τ + Jᵀ F).

        τ_g = Σ_b m_b J_b,cmᵀ g = (m J_com)ᵀ g = (the floating base's translational rows
        of M)ᵀ g: uniform gravity acts on the CoM (`com_jacobian_bias`). Equal to
        Drake's CalcGravityGeneralizedForces to round-off (tested), at a fraction of
        its cost.
        """
        def compute():
            p, c = self.plant, self.context
            M = p.CalcMassMatrix(c)
            return M, p.CalcBiasTerm(c), M[self._base_lin].T @ self._gravity
        return self._memoized("dynamics", compute)

    def coriolis_matrix(self, M: np.ndarray, Cv: np.ndarray, eps: float = 1e-6) -> np.ndarray:
        """A C(q, v) with C v = bias and Ṁ − 2C skew (drake_idioms.md §3).

        Ṁ by central differences along q̇ (in a scratch context); r = Cv − ½Ṁv has
        vᵀr = 0, and C = ½Ṁ + (r vᵀ − v rᵀ)/‖v‖² adds the skew part that restores
        C v = bias. Memoized per state for the default `eps` (M and Cv are then the
        state's own, from `dynamics()`).
        """
        if eps == 1e-6 and self._x is not None and M is self._memo.get("dynamics", (None,))[0]:
            return self._memoized("coriolis", lambda: self._coriolis(M, Cv, eps))
        return self._coriolis(M, Cv, eps)

    def coriolis_product(self, M: np.ndarray, Cv: np.ndarray, e: np.ndarray) -> np.ndarray:
        """C e for the `coriolis_matrix` C, without forming C: ½Ṁe + (r (v·e) − v (r·e))/‖v‖²
        (Ṁ memoized per state, as M and Cv are the state's own from `dynamics()`)."""
        if not (self._x is not None and M is self._memo.get("dynamics", (None,))[0]):
            return self.coriolis_matrix(M, Cv) @ e
        Mdot = self._memoized("Mdot", lambda: self._mdot(1e-6))
        v = self._x[self.plant.num_positions():]
        out = 0.5 * (Mdot @ e)
        vv = float(v @ v)
        if vv > 1e-12:
            r = Cv - 0.5 * (Mdot @ v)
            out += (r * float(v @ e) - v * float(r @ e)) / vv
        return out

    def _mdot(self, eps):
        p, c, s = self.plant, self.context, self._scratch
        q = p.GetPositions(c)
        qd = p.MapVelocityToQDot(c, p.GetVelocities(c))
        p.SetPositions(s, q + eps * qd)
        M_plus = p.CalcMassMatrix(s)
        p.SetPositions(s, q - eps * qd)
        return (M_plus - p.CalcMassMatrix(s)) / (2 * eps)

    def _coriolis(self, M, Cv, eps):
        p, c, s = self.plant, self.context, self._scratch
        q = p.GetPositions(c)
        v = p.GetVelocities(c)
        qd = p.MapVelocityToQDot(c, v)
        p.SetPositions(s, q + eps * qd)
        M_plus = p.CalcMassMatrix(s)
        p.SetPositions(s, q - eps * qd)
        M_minus = p.CalcMassMatrix(s)
        Mdot = (M_plus - M_minus) / (2 * eps)
        C = 0.5 * Mdot
        vv = float(v @ v)
        if vv > 1e-12:
            r = Cv - 0.5 * Mdot @ v
            C = C + (np.outer(r, v) - np.outer(v, r)) / vv
        return C
