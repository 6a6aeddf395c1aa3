"""Whole-body quantities the controllers need, from a controller plant and its context.

Relative contact kinematics (docs/modelling_notes.md §4): the reduced model's state holds each
contact's pose in the CoM frame (origin at the CoM, orientation of the base), so

    p_rel = Rᵀ (p_c − p_com),            R_rel = Rᵀ R_c,
    ṗ_rel = Rᵀ (ṗ_c − ṗ_com − ω × r),    ω_rel = Rᵀ (ω_c − ω),     r = p_c − p_com,

and the BFC's outputs u_i = (p̈_rel, ω̇_rel) (eq. 7) map to accelerations through

    u_i = J_rel v̇ + J̇_rel v,

    J_rel,lin = Rᵀ (J_v,c − J_v,com + S(r) J_ω),    J_rel,ang = Rᵀ (J_ω,c − J_ω),
    bias_lin  = Rᵀ (a_c − a_com − ω̇ × r − 2 ω × ṙ + ω × (ω × r)) at v̇ = 0,
    bias_ang  = Rᵀ (α_c − α_b − ω × (ω_c − ω)) at v̇ = 0.

These depend on the joints alone: the base columns of J_rel vanish (tested).

**Computed once per tick** (docs/results/performance.md, "Performance: compiled kernels"):
`RobotKinematics.shared(plant, contacts, base_body)` is one instance per controller plant
and contact list, which every system of a closed loop uses. Its results are
memoized per state: `set_state(x)` with the state of the last call (bit for bit)
keeps them, another state clears them. So the
estimator, the QP and the torque layer of one tick share one mass matrix, one set
of Jacobians and bias terms and one relative contact kinematics; the Coriolis
matrix's Ṁ is taken in a scratch context, which leaves the shared one's Drake
caches intact. The returned arrays are shared: callers must not modify them.

**Two backends, one set of numbers** (the scenario's `controller_model`): `drake`
(`RobotKinematics`) takes M, C v, the CoM, the contact frames' poses, Jacobians and bias
accelerations from the controller plant, and Ṁ by central differences;
`pinocchio` (`PinocchioKinematics`) takes them from a Pinocchio model of the same plant
(`plant/pinocchio_model.py`) in one pass per state, with Ṁ analytic, all mapped to the
plant's coordinates; that pass also forms, by the same formulas, the base's pose and
velocity, the CoM's velocity, Jacobian and bias and τ_g. The relative kinematics, Jᵀ F,
the memo and the Coriolis matrix's skew correction are the same code on either's terms,
so the two agree to round-off (`tests/test_pinocchio_model.py`). The backend is one per
controller plant (`set_backend`): every shared instance of a controller, hence its
estimator, QP and torque layer, uses the same.
"""

import dataclasses as dc
import weakref
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from bfc_drake.config.schema import CONTROLLER_MODELS
from bfc_drake.math.compiled_kernels import (
    base_rotation_and_rate,
    base_rows_over_mass,
    central_difference,
    contact_and_com_states,
    perturbed_positions,
)
from bfc_drake.math.compiled_kernels import generalized_contact_forces as compiled_generalized_contact_forces
from bfc_drake.robot.record import ContactSpec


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


class StackedContacts(NamedTuple):
    """All contacts' kinematics at one state, stacked along the first axis; the per-contact
    p_rel, R_rel, v_rel and ω_rel are views of `flat` (formed when read: a tick reads `flat`)."""

    poses: list  # RigidTransform X_WC per contact
    X: np.ndarray  # (n, 3, 4): [R_WC | p_WC]
    J_W: np.ndarray  # (n, 6, nv)
    J_rel: np.ndarray  # (n, 6, nv)
    bias: np.ndarray  # (n, 6)
    flat: np.ndarray  # the estimator's contact_states (n·18): p_rel, R_rel row-major, v_rel, ω_rel each
    com_state: np.ndarray  # the estimator's com_state (18): p_com, v_com, R_WB row-major, ω_WB

    @property
    def p_rel(self) -> np.ndarray:  # (n, 3)
        return self.flat.reshape(-1, 18)[:, 0:3]

    @property
    def R_rel(self) -> np.ndarray:  # (n, 3, 3)
        return self.flat.reshape(-1, 18)[:, 3:12].reshape(-1, 3, 3)

    @property
    def v_rel(self) -> np.ndarray:  # (n, 3)
        return self.flat.reshape(-1, 18)[:, 12:15]

    @property
    def w_rel(self) -> np.ndarray:  # (n, 3)
        return self.flat.reshape(-1, 18)[:, 15:18]


_SHARED = weakref.WeakKeyDictionary()  # plant -> {(contacts, base body): RobotKinematics}
_BACKENDS = weakref.WeakKeyDictionary()  # plant -> its backend (`set_backend`), "drake" if unset


class RobotKinematics:
    """Per-tick kinematics of the robot in a controller plant (one context, reused),
    memoized per state (module docstring)."""

    backend = "drake"

    @classmethod
    def shared(cls, plant, contacts: Sequence[ContactSpec], base_body: str) -> "RobotKinematics":
        """The one instance for `plant`, these contacts and this base (created on first
        use), of the plant's backend (`set_backend`; whichever class this is called on)."""
        per_plant = _SHARED.setdefault(plant, {})
        key = (tuple(contacts), base_body)
        if key not in per_plant:
            per_plant[key] = make_kinematics(plant, *key, _BACKENDS.get(plant, "drake"))
        return per_plant[key]

    @staticmethod
    def set_backend(plant, backend: str) -> None:
        """Make `backend` (`CONTROLLER_MODELS`) the one of every shared instance of
        `plant`. Raises ValueError for an unknown name, or when `plant` already has
        shared instances of another backend (one controller, one model)."""
        if backend not in CONTROLLER_MODELS:
            raise ValueError(f"unknown controller model '{backend}', allowed: {list(CONTROLLER_MODELS)}")
        others = [k for k in _SHARED.get(plant, {}).values() if k.backend != backend]
        if others:
            raise ValueError(f"the controller plant's kinematics already use the '{others[0].backend}' "
                             f"model, not '{backend}': set the backend before the systems are built")
        _BACKENDS[plant] = backend

    def __init__(self, plant, contacts: Sequence[ContactSpec], base_body: str):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order (their frames);
        `base_body`: the robot's floating base body."""
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self._scratch = plant.CreateDefaultContext()  # Ṁ's perturbed positions
        self._x = None  # the state of the memo, a private copy
        self._x_bytes = b""
        self._memo = {}
        self.contact_specs = tuple(contacts)
        self.contact_names = [c.name for c in self.contact_specs]
        self.frames = [plant.GetFrameByName(c.frame) for c in self.contact_specs]
        self.base = plant.GetBodyByName(base_body)
        self.base_frame = self.base.body_frame()
        self.world = plant.world_frame()
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.base_v = slice(self.base.floating_velocities_start_in_v(),
                            self.base.floating_velocities_start_in_v() + 6)
        mask = np.ones(self.nv, bool)
        mask[self.base_v] = False
        self.joint_v = np.flatnonzero(mask)
        # The floating joint's velocities are (ω_WB, v_WBo), both in world; its
        # positions start with the quaternion q_WB (w, x, y, z).
        self._base_q = self.base.floating_positions_start()
        self._base_lin = slice(self.base_v.start + 3, self.base_v.start + 6)
        self.mass = plant.CalcTotalMass(self.context)
        self._zero3 = np.zeros(3)
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), float)
        self._base_angular = self._constant_base_angular_terms()

    def _constant_base_angular_terms(self):
        """(J_ω of the base, its bias α) when they do not depend on the state: for a
        floating joint whose velocities start with ω_WB in world, J_ω selects them and
        J̇_ω v = 0. Checked against Drake at a few states (else (None, None): Drake's,
        per tick)."""
        p, W, kV = self.plant, self.world, JacobianWrtVariable.kV
        J = np.zeros((3, self.nv))
        J[:, self.base_v.start:self.base_v.start + 3] = np.eye(3)
        alpha = np.zeros(3)
        ctx = p.CreateDefaultContext()
        rng = np.random.default_rng(0)
        for _ in range(3):
            x = p.GetPositionsAndVelocities(ctx)
            x[:p.num_positions()] += 0.1 * rng.standard_normal(p.num_positions())
            x[p.num_positions():] = rng.standard_normal(self.nv)
            p.SetPositionsAndVelocities(ctx, x)
            J_B = p.CalcJacobianSpatialVelocity(ctx, kV, self.base_frame, np.zeros(3), W, W)[:3]
            a_B = p.CalcBiasSpatialAcceleration(ctx, kV, self.base_frame, np.zeros(3), W, W).rotational()
            if not (np.array_equal(J_B, J) and np.array_equal(a_B, alpha)):
                return None, None
        return J, alpha

    def set_state(self, x: np.ndarray) -> None:
        """Move to state x; the memo survives when x is the memo's state bit for bit."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if self._x is not None and key == self._x_bytes:
            return
        self._set_context_state(x)
        self._x = x.copy()
        self._x_bytes = key
        self._memo.clear()

    def _set_context_state(self, x: np.ndarray) -> None:
        self.plant.SetPositionsAndVelocities(self.context, x)

    def _memoized(self, key, compute):
        value = self._memo.get(key)
        if value is None:
            value = compute()
            if self._x is not None:  # a context set by hand (tests) is not memoized
                self._memo[key] = value
        return value

    def _state(self) -> np.ndarray:
        """The state of the memo, or the context's when it was set by hand."""
        return self._x if self._x is not None else self.plant.GetPositionsAndVelocities(self.context)

    def com(self):
        """(p_com, v_com), world. v_com = J_com v, with `com_jacobian_bias`'s J_com."""
        def compute():
            v = self._state()[self.nq:]
            return self.plant.CalcCenterOfMassPositionInWorld(self.context), self.com_jacobian_bias()[0] @ v
        return self._memoized("com", compute)

    def base_pose_velocity(self):
        """(R_WB as a 3×3 array, ω_WB in world), from the floating joint's state: its
        quaternion (as Drake's RotationMatrix of a quaternion, 2/‖q‖² scaled) and its
        angular velocity, which is ω_WB in world."""
        return self._memoized("base", lambda: base_rotation_and_rate(self._state(), self._base_q,
                                                                     self.nq + self.base_v.start))

    def com_state(self) -> np.ndarray:
        """The estimator's `com_state` vector: p_com, v_com (world), R_WB (row-major), ω_WB
        (world). At a memoized state it comes with the contacts' (`_stacked`: the
        estimator's two outputs from one kernel call)."""
        if self._x is not None:
            return self._stacked().com_state
        p, v = self.com()
        R, w = self.base_pose_velocity()
        return np.concatenate([p, v, R.ravel(), w])

    def world_jacobians(self) -> list:
        """(X_WC, J_W) per contact: enough for Jᵀ F (eq. 3). The same numbers as
        `contacts()`'s, and taken from it when it was computed at this state."""
        full = self._memo.get("contacts_J")
        if full is not None:
            return full
        return self._memoized("world_J", self._world_jacobians)

    def _world_jacobians(self) -> list:
        p, c, W = self.plant, self.context, self.world
        out = []
        for frame in self.frames:
            J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)
            out.append(ContactKinematics(frame.CalcPoseInWorld(c), *([None] * 6), J))
        return out

    def contacts(self, with_jacobians: bool = True) -> list[ContactKinematics]:
        """Each contact's relative kinematics; with Jacobians and bias terms on request
        (the positions and velocities are the same numbers either way)."""
        def build(jacobians):
            k = self._stacked()
            p_rel, R_rel, v_rel, w_rel = k.p_rel, k.R_rel, k.v_rel, k.w_rel
            return [ContactKinematics(k.poses[i], p_rel[i], R_rel[i], v_rel[i], w_rel[i],
                                      *((k.J_rel[i], k.bias[i], k.J_W[i]) if jacobians else (None,) * 3))
                    for i in range(len(self.frames))]
        if self._x is None:  # a context set by hand: as asked, not memoized
            return build(with_jacobians)
        # Memoized: with Jacobians always, since the QP needs them at the same state.
        return self._memoized("contacts_J", lambda: build(True))

    def _stacked(self) -> StackedContacts:
        """All contacts at once, memoized (`_compute_stacked`)."""
        return self._memoized("stacked", self._compute_stacked)

    def _compute_stacked(self) -> StackedContacts:
        """Module docstring's formulas, for all contacts at once
        (`compiled_kernels.contact_and_com_states`: `relative_contact_kinematics`' terms and
        the CoM state; the per-contact p_rel, R_rel, v_rel, ω_rel are slices of the stacked
        contact states, the kernel's own copies of them).

        The CoM's Jacobian and bias acceleration come from the floating base's
        translational rows of M and C v (`com_jacobian_bias`), which are needed anyway.
        """
        R, w = self.base_pose_velocity()
        p_com, v_com = self.com()
        poses, X, J_W, A = self._contact_frames()
        J_com, a_com = self.com_jacobian_bias()
        J_B, alpha_B = self._base_angular
        if J_B is None:  # the Drake context only then (Pinocchio's terms do not need it)
            p, c, W = self.plant, self.context, self.world
            kV, zero = JacobianWrtVariable.kV, self._zero3
            J_B = p.CalcJacobianSpatialVelocity(c, kV, self.base_frame, zero, W, W)[:3]
            alpha_B = p.CalcBiasSpatialAcceleration(c, kV, self.base_frame, zero, W, W).rotational()
        v = self._state()[self.nq:]
        return StackedContacts(poses, X, J_W, *contact_and_com_states(X, v, J_W, A, J_B, alpha_B, R, w, p_com,
                                                                      v_com, J_com, a_com))

    def _contact_frames(self):
        """(poses X_WC, X (n, 3, 4): [R_WC | p_WC], J_W (n, 6, nv), bias accelerations A (n, 6))."""
        p, c, W = self.plant, self.context, self.world
        kV, zero = JacobianWrtVariable.kV, self._zero3
        poses = [frame.CalcPoseInWorld(c) for frame in self.frames]
        X = np.array([x.GetAsMatrix34() for x in poses])
        J_W = np.array([p.CalcJacobianSpatialVelocity(c, kV, f, zero, W, W) for f in self.frames])
        A = np.array([p.CalcBiasSpatialAcceleration(c, kV, f, zero, W, W).get_coeffs() for f in self.frames])
        return poses, X, J_W, A

    def relative_jacobians(self):
        """(J_rel (n, 6, nv), bias (n, 6)), stacked: `contacts()`'s."""
        k = self._stacked()
        return k.J_rel, k.bias

    def generalized_contact_forces(self, wrenches: np.ndarray) -> np.ndarray:
        """F of eq. (3), Σ J_cᵀ (R_c τ, R_c f), for wrenches (f, τ) per contact in the
        contact frames; memoized per state and wrench vector (the QP and the torque
        layer use the same measured wrenches)."""
        wrenches = np.asarray(wrenches, float)
        key = ("F", wrenches.tobytes())
        F = self._memo.get(key)
        if F is None:
            if self._x is not None:
                k = self._stacked()
                F = compiled_generalized_contact_forces(k.J_W, k.X, wrenches)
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
            return self._stacked().flat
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
            return base_rows_over_mass(M, Cv, self._base_lin.start, self.mass)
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
        """A C(q, v) with C v = bias and Ṁ − 2C skew (docs/modelling_notes.md §6).

        Ṁ by central differences along q̇ (in a scratch context, `_mdot`); r = Cv − ½Ṁv has
        vᵀr = 0, and C = ½Ṁ + (r vᵀ − v rᵀ)/‖v‖² adds the skew part that restores
        C v = bias. Memoized per state for the default `eps` (M and Cv are then the
        state's own, from `dynamics()`).
        """
        if eps == 1e-6 and self._x is not None and M is self._memo.get("dynamics", (None,))[0]:
            return self._memoized("coriolis", lambda: self._coriolis(M, Cv, eps))
        return self._coriolis(M, Cv, eps)

    def mass_matrix_derivative(self) -> np.ndarray:
        """Ṁ at the state (`_mdot`: central differences along q̇; Pinocchio's is analytic),
        memoized."""
        return self._memoized("Mdot", lambda: self._mdot(1e-6))

    def _mdot(self, eps):
        """Ṁ by central differences along q̇, in the scratch context. (A forward
        difference would save a mass matrix a tick, but its O(ε) error breaks
        C v = bias at 1e-6: `tests/test_kinematics.py`.)"""
        p, c, s = self.plant, self.context, self._scratch
        x = self._state()
        q_plus, q_minus = perturbed_positions(x[:self.nq], p.MapVelocityToQDot(c, x[self.nq:]), eps)
        p.SetPositions(s, q_plus)
        M_plus = p.CalcMassMatrix(s)
        p.SetPositions(s, q_minus)
        return central_difference(M_plus, p.CalcMassMatrix(s), eps)

    def _coriolis(self, M, Cv, eps):
        v = self.plant.GetVelocities(self.context)
        Mdot = self._mdot(eps)
        C = 0.5 * Mdot
        vv = float(v @ v)
        if vv > 1e-12:
            r = Cv - 0.5 * Mdot @ v
            C = C + (np.outer(r, v) - np.outer(v, r)) / vv
        return C


class PinocchioKinematics(RobotKinematics):
    """`RobotKinematics` on a Pinocchio model of the controller plant (module docstring):
    the same methods, memo and formulas; M, C v, Ṁ, the CoM and the contact frames'
    poses, Jacobians and bias accelerations come from one `PinocchioRobotModel.evaluate`
    per state, in the plant's coordinates. The Drake context (`context`) follows the
    state too, but only when it is read (the contact-force QP's extra Drake terms, the
    Coriolis matrix, a test): the per-tick terms do not need it."""

    backend = "pinocchio"

    def __init__(self, plant, contacts: Sequence[ContactSpec], base_body: str):
        super().__init__(plant, contacts, base_body)
        # Imported here: a Drake-model controller does not load Pinocchio.
        from bfc_drake.plant.pinocchio_model import PinocchioRobotModel  # noqa: PLC0415

        self.model = PinocchioRobotModel(plant, [c.frame for c in self.contact_specs])

    @property
    def context(self):
        """The Drake context, at the memo's state (set when first read after `set_state`)."""
        if self._context_behind:
            self._context_behind = False
            self.plant.SetPositionsAndVelocities(self._drake_context, self._x)
        return self._drake_context

    @context.setter
    def context(self, value) -> None:
        self._drake_context = value
        self._context_behind = False

    def _set_context_state(self, x: np.ndarray) -> None:
        self._context_behind = True  # `context` sets it on demand

    def _terms(self):
        """The state's `pinocchio_model.ModelTerms` (memoized with the rest)."""
        terms = self._memo.get("model_terms")
        if terms is None:
            terms = self._memoized("model_terms", lambda: self.model.evaluate(self._state()))
        return terms

    def com(self):
        """`RobotKinematics.com`'s (p_com, v_com = J_com v), from the state's one pass."""
        t = self._terms()
        return t.p_com, t.v_com

    def base_pose_velocity(self):
        """`RobotKinematics.base_pose_velocity`'s (R_WB of the normalized quaternion, ω_WB)."""
        t = self._terms()
        return t.R_WB, t.w_WB

    def com_jacobian_bias(self):
        """`RobotKinematics.com_jacobian_bias`'s (J_com, J̇_com v): M's and C v's base
        translational rows over the mass, from the state's one pass."""
        t = self._terms()
        return t.J_com, t.a_com

    def dynamics(self):
        """`RobotKinematics.dynamics`' (M, C v, τ_g), from the state's one pass (memoized as
        the Drake backend's: `coriolis_matrix` recognizes the state's own M)."""
        def compute():
            t = self._terms()
            return t.M, t.Cv, t.tau_g
        return self._memoized("dynamics", compute)

    def _world_jacobians(self) -> list:
        t = self._terms()
        return [ContactKinematics(t.poses[k], *([None] * 6), t.J_W[k]) for k in range(len(self.frames))]

    def _contact_frames(self):
        t = self._terms()
        return t.poses, t.X, t.J_W, t.A

    def _mdot(self, eps):
        """Ṁ, analytic: Pinocchio's C + Cᵀ in the plant's coordinates (`eps` is the Drake
        backend's difference step, unused)."""
        return self._terms().Mdot


def make_kinematics(plant, contacts: Sequence[ContactSpec], base_body: str,
                    backend: str = "drake") -> RobotKinematics:
    """A new (not shared) kinematics of `plant` on `backend` (`CONTROLLER_MODELS`)."""
    if backend not in CONTROLLER_MODELS:
        raise ValueError(f"unknown controller model '{backend}', allowed: {list(CONTROLLER_MODELS)}")
    return (PinocchioKinematics if backend == "pinocchio" else RobotKinematics)(plant, contacts, base_body)
