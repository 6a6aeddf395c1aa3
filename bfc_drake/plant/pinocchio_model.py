"""A Pinocchio model of the controller's robot, and its whole-body terms in Drake's coordinates.

`PinocchioRobotModel(plant, frame_names)` builds a `pinocchio.Model` of the robot in a
finalized Drake `MultibodyPlant` (the controller plant, `Robot.make_controller_plant`);
`evaluate(x)` takes a state x of that plant and returns, in the plant's own coordinates,
the terms `kinematics.PinocchioKinematics` serves the controllers: M, C v, Ṁ, the CoM
and each named frame's pose, world spatial Jacobian and bias acceleration (`ModelTerms`).

**Built from the plant, not from the file.** The `pin` wheels are built without SDFormat
(`pinocchio.WITH_SDFORMAT` is False and `buildModelFromSdf` is absent), and the robot's
model is an SDFormat file (`models/humanoid.sdf`). So the model is read off the plant
Drake parsed from that file: the same bodies and joints, with Drake's resolution of the
file's relative poses and its spatial inertias, and one source of truth for both. The
walk takes the joints the robot has: revolute (a Pinocchio revolute joint about Drake's
axis, placed at the joint's frame on the parent, X_PF), weld (the child's inertia and
frames merged into the parent's Pinocchio joint, at X_PF·X_FM·X_MC) and one quaternion
floating joint from the world (Drake's base, with F = W and M = B); another joint type
raises. A joint actuator's reflected inertia (Drake adds it to M's diagonal) is
Pinocchio's armature. Joint damping is in neither M nor Drake's bias term, so it is
left out.

**Coordinates.** Drake's floating joint has q = (q_w, q_x, q_y, q_z, x, y, z) and
v = (ω_WB, v_WBo), both in world; Pinocchio's free flyer has q = (x, y, z, q_x, q_y, q_z,
q_w) and v = (v_WBo, ω_WB), both in the base frame B. The Pinocchio joints are added in
the order of Drake's velocities (a depth-first order of the tree, so parents come first),
so every revolute joint has the same q and v index in both (checked at build), and

    v_P = T v_D,  T = diag(T_b, I),  T_b = [[0, Rᵀ], [Rᵀ, 0]],  R = R_WB   (T orthogonal).

With the power τ_Pᵀ v_P = τ_Dᵀ v_D and v̇_P = T v̇_D + Ṫ v_D, where Ṫ = −Ω T with
Ω = diag([ω_B]×, [ω_B]×, 0) (Ṙᵀ = −[ω_B]× Rᵀ, ω_B = Rᵀ ω_WB):

    M_D = Tᵀ M_P T,    C v_D = Tᵀ (M_P a_b + C_P v_P),   a_b = Ṫ v_D = (v_B × ω_B, 0, …, 0),
    J_D = S J_P T,     J̇_D v_D = S (J̇_P v_P + J_P a_b),
    Ṁ_D = Tᵀ (C_P + C_Pᵀ + Ω M_P − M_P Ω) T,

where J_P is Pinocchio's frame Jacobian in `LOCAL_WORLD_ALIGNED` (rows: the frame
origin's velocity, then ω, in world), S swaps those rows into Drake's (ω, v), and C_P is
Pinocchio's Coriolis matrix (`computeCoriolisMatrix`, with Ṁ_P − 2C_P skew, so
Ṁ_P = C_P + C_Pᵀ). J̇_D v_D is the frame's bias acceleration (classical, at v̇ = 0), as
Drake's `CalcBiasSpatialAcceleration` gives it. The quaternion is normalized for
Pinocchio (Drake's rotation of a quaternion divides by its norm too).

**One pass per state.** `evaluate` calls two Pinocchio algorithms: `crba` (M, whose base
block is the whole tree's spatial inertia, hence the CoM) and `computeCoriolisMatrix` (C_P,
and on the way the joints' world Jacobian and its time variation, `data.J` and `data.dJ`).
The bias term is C_P v_P (Pinocchio's C reproduces its nonlinear effects without gravity:
no `rnea`); the frames' poses are the product of their chains' joint transforms
(`_frame_poses`), and their Jacobians and time variations are formed from `data.J` and
`data.dJ` as `getFrameJacobian` and `getFrameJacobianTimeVariation` would
(`_frame_jacobians`). The maps to Drake's coordinates are compiled (numba) kernels: on
these small arrays each numpy call would cost more than its arithmetic. M and Ṁ come out
exactly symmetric and column-major, as Drake's, so the controllers' compiled kernels see
the argument layouts they were loaded for. `tests/test_pinocchio_model.py` compares every
term with Drake's at random states.
"""

import dataclasses as dc
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BodyIndex


class ModelTerms(NamedTuple):
    """The whole-body terms at one state, in Drake's coordinates (the plant's q and v)."""

    M: np.ndarray  # (nv, nv) mass matrix
    Cv: np.ndarray  # (nv,) bias term C(q, v) v (Drake's CalcBiasTerm)
    tau_g: np.ndarray  # (nv,) gravity's generalized force, (m J_com)ᵀ g
    Mdot: np.ndarray  # (nv, nv) d/dt M along the state's velocity
    R_WB: np.ndarray  # (3, 3) the base's rotation
    w_WB: np.ndarray  # (3,) its angular velocity, in world
    p_com: np.ndarray  # (3,) CoM in world
    v_com: np.ndarray  # (3,) its velocity, J_com v
    J_com: np.ndarray  # (3, nv) its Jacobian: M's base translational rows / m
    a_com: np.ndarray  # (3,) its bias acceleration J̇_com v: those rows of C v / m
    poses: Sequence  # RigidTransform X_WF per named frame (`RigidTransforms`)
    X: np.ndarray  # (n, 3, 4): [R_WF | p_WF] per named frame
    J_W: np.ndarray  # (n, 6, nv) spatial velocity Jacobian [ω; v] of each frame, in world
    A: np.ndarray  # (n, 6) bias spatial acceleration [α; a] of each frame, in world


@dc.dataclass(frozen=True)
class _Attachment:
    """Where a Drake body sits in the Pinocchio model: its joint, and its pose there."""

    joint: int
    X_JB: pin.SE3


def _se3(X: RigidTransform) -> pin.SE3:
    return pin.SE3(X.rotation().matrix(), X.translation())


class PinocchioRobotModel:
    """A Pinocchio model of the robot of a finalized Drake plant (module docstring), and
    its per-state terms in the plant's coordinates (`evaluate`).

    Args:
        plant: a finalized MultibodyPlant with one floating base (a quaternion floating
            joint from the world), revolute and weld joints.
        frame_names: the plant frames whose poses, Jacobians and bias accelerations
            `evaluate` returns, in this order.
    """

    def __init__(self, plant, frame_names):
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.frame_names = list(frame_names)
        self.model = _build_model(plant, self.frame_names)
        self.data = self.model.createData()
        self.frame_ids = [self.model.getFrameId(name) for name in self.frame_names]
        self._chains = _FrameChains(self.model, self.frame_ids)
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), float)
        # Load (or compile) the kernels now, not at the first tick.
        self.evaluate(plant.GetPositionsAndVelocities(plant.CreateDefaultContext()))

    def evaluate(self, x: np.ndarray) -> ModelTerms:
        """All the terms at Drake's state x = (q, v) (module docstring: one pass)."""
        model, data = self.model, self.data
        q_p, v_p, R = pinocchio_state(x, self.nq)
        upper = pin.crba(model, data, q_p, pin.Convention.WORLD)  # M_P's upper triangle
        C_p = pin.computeCoriolisMatrix(model, data, q_p, v_p)
        c = self._chains
        terms = _drake_terms(x, q_p, v_p, R, upper, C_p, data.J, data.dJ, c.length, c.placements, c.axes,
                             c.q_index, c.frame_placements, c.support, self._gravity)
        return ModelTerms(*terms[:-3], poses=RigidTransforms(terms[-3]), X=terms[-3], J_W=terms[-2],
                          A=terms[-1])


class _FrameChains:
    """The revolute joints from the base to each frame, as arrays `_frame_poses` reads:
    per frame, the joints' placements X_PJ (3 × 4), axes and q indices (padded to the
    longest chain), the frame's placement on its joint, and the velocities that move it
    (its joint's and its ancestors', for `_frame_jacobians`)."""

    def __init__(self, model: pin.Model, frame_ids):
        frames = [model.frames[i] for i in frame_ids]
        for f in frames:
            if f.parentJoint == 0:
                raise ValueError(f"frame {f.name}: fixed to the world, not on the robot")
        # model.supports[j]: the joints from the universe (0) and the free flyer (1) to j.
        chains = [list(model.supports[f.parentJoint])[2:] for f in frames]
        n, longest = len(frames), max((len(c) for c in chains), default=0)
        self.length = np.array([len(c) for c in chains], np.int64)
        self.placements = np.zeros((n, longest, 3, 4))
        self.axes = np.zeros((n, longest, 3))
        self.q_index = np.zeros((n, longest), np.int64)
        self.support = np.zeros((n, model.nv), bool)
        for k, chain in enumerate(chains):
            for link, j in enumerate(chain):
                self.placements[k, link] = model.jointPlacements[j].homogeneous[:3]
                self.axes[k, link] = model.joints[j].extract().axis
                self.q_index[k, link] = model.idx_qs[j]
            for j in list(model.supports[frames[k].parentJoint])[1:]:
                self.support[k, model.idx_vs[j]:model.idx_vs[j] + model.nvs[j]] = True
        self.frame_placements = np.array([f.placement.homogeneous[:3] for f in frames]).reshape(n, 3, 4)


class RigidTransforms(Sequence):
    """The poses [R | p] of an (n, 3, 4) array as Drake RigidTransforms, made on first
    access (the controllers' per-tick kernels read the array; the objects are for
    the callers that want them)."""

    def __init__(self, X: np.ndarray):
        self._X = X
        self._poses = None

    def _all(self) -> list:
        if self._poses is None:
            self._poses = [RigidTransform(X_k) for X_k in self._X]
        return self._poses

    def __getitem__(self, i):
        return self._all()[i]

    def __len__(self) -> int:
        return len(self._X)


def _build_model(plant, frame_names) -> pin.Model:
    """The Pinocchio model of `plant`'s robot: its joints in the order of Drake's
    velocities, a BODY frame per body and an OP_FRAME per name of `frame_names`."""
    context = plant.CreateDefaultContext()
    model = pin.Model()
    model.name = "controller_plant"
    g = np.asarray(plant.gravity_field().gravity_vector(), float)
    model.gravity = pin.Motion(g, np.zeros(3))  # unused by `evaluate` (τ_g from M's base rows and g)
    attached = {int(plant.world_body().index()): _Attachment(0, pin.SE3.Identity())}
    remaining = [plant.get_joint(i) for i in plant.GetJointIndices()]
    floating = [j for j in remaining if j.type_name() == "quaternion_floating"]
    if len(floating) != 1 or floating[0].parent_body().index() != plant.world_body().index():
        raise TypeError(f"the Pinocchio model takes one floating base (a quaternion floating joint "
                        f"from the world), not {[j.name() for j in floating]}")
    while remaining:
        ready = [j for j in remaining if int(j.parent_body().index()) in attached]
        if not ready:
            raise TypeError(f"joints {[j.name() for j in remaining]} are not connected to the world")
        # Welds first (they add no coordinates), then the joint that comes first in v.
        welds = [j for j in ready if j.num_velocities() == 0]
        joint = welds[0] if welds else min(ready, key=lambda j: j.velocity_start())
        remaining.remove(joint)
        _add_joint(model, plant, joint, attached)
    armature = np.zeros(model.nv)
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        joint = actuator.joint()
        armature[joint.velocity_start():joint.velocity_start() + joint.num_velocities()] += \
            actuator.default_reflected_inertia()
    model.armature = armature
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() == plant.world_body().index():
            continue
        place = attached[int(body.index())]
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        p_BoBcm = M_BBo_B.get_com()
        I_Bcm = M_BBo_B.Shift(p_BoBcm).CalcRotationalInertia().CopyToFullMatrix3()
        model.appendBodyToJoint(place.joint, pin.Inertia(M_BBo_B.get_mass(), p_BoBcm, I_Bcm), place.X_JB)
        model.addFrame(pin.Frame(body.name(), place.joint, place.X_JB, pin.FrameType.BODY), False)
    for name in frame_names:
        frame = plant.GetFrameByName(name)
        place = attached[int(frame.body().index())]
        X_JF = place.X_JB * _se3(frame.GetFixedPoseInBodyFrame())
        model.addFrame(pin.Frame(name, place.joint, X_JF, pin.FrameType.OP_FRAME), False)
    if (model.nq, model.nv) != (plant.num_positions(), plant.num_velocities()):
        raise TypeError(f"the Pinocchio model has nq, nv = {model.nq}, {model.nv}; the plant "
                        f"{plant.num_positions()}, {plant.num_velocities()}")
    return model


def _add_joint(model: pin.Model, plant, joint, attached: dict) -> None:
    """Add one Drake joint to `model`: a Pinocchio joint (revolute, free flyer) at the same
    q and v indices as Drake's, or a weld merged into its parent's joint; its child body's
    `_Attachment` goes into `attached`."""
    parent = attached[int(joint.parent_body().index())]
    X_JF = parent.X_JB * _se3(joint.frame_on_parent().GetFixedPoseInBodyFrame())
    X_MC = _se3(joint.frame_on_child().GetFixedPoseInBodyFrame()).inverse()
    kind = joint.type_name()
    child = int(joint.child_body().index())
    if kind == "weld":
        attached[child] = _Attachment(parent.joint, X_JF * _se3(joint.X_FM()) * X_MC)
        return
    if kind == "revolute":
        axis = np.asarray(joint.revolute_axis(), float)
        j = model.addJoint(parent.joint, pin.JointModelRevoluteUnaligned(axis), X_JF, joint.name())
    elif kind == "quaternion_floating":
        if not (X_JF.isIdentity() and X_MC.isIdentity()):
            raise TypeError(f"floating joint {joint.name()}: its frames must be the world's and the "
                            "base body's")
        j = model.addJoint(parent.joint, pin.JointModelFreeFlyer(), X_JF, joint.name())
        if j != 1:
            raise TypeError(f"floating joint {joint.name()}: it must be the first joint of the tree")
    else:
        raise TypeError(f"joint {joint.name()} ({kind}): the Pinocchio model takes revolute, weld "
                        "and quaternion floating joints only")
    if (model.idx_qs[j], model.idx_vs[j]) != (joint.position_start(), joint.velocity_start()):
        raise TypeError(f"joint {joint.name()}: Pinocchio's q, v indices {model.idx_qs[j]}, "
                        f"{model.idx_vs[j]} differ from Drake's {joint.position_start()}, "
                        f"{joint.velocity_start()}: Drake's velocities are not in the tree's order")
    attached[child] = _Attachment(j, X_MC)


# ---------------------------------------------------------------------------
# The coordinate maps (module docstring), compiled: on these small arrays every numpy call
# would cost more than its arithmetic (`math/compiled_kernels.py`).


@njit(cache=True)
def pinocchio_state(x, nq):
    """(q_P, v_P, R_WB) of Drake's state x = (q, v): the free flyer's (x, y, z, q_x, q_y, q_z,
    q_w) with the quaternion normalized, v_P = T v, and the base's rotation."""
    q_p = np.empty(nq)
    norm = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
    w, a, b, c = x[0] / norm, x[1] / norm, x[2] / norm, x[3] / norm
    q_p[0:3] = x[4:7]
    q_p[3], q_p[4], q_p[5], q_p[6] = a, b, c, w
    q_p[7:] = x[7:nq]
    R = np.array([[1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b - w * c), 2.0 * (a * c + w * b)],
                  [2.0 * (a * b + w * c), 1.0 - 2.0 * (a * a + c * c), 2.0 * (b * c - w * a)],
                  [2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b)]])
    v_p = x[nq:].copy()
    for i in range(3):
        v_p[i] = R[0, i] * x[nq + 3] + R[1, i] * x[nq + 4] + R[2, i] * x[nq + 5]  # Rᵀ v_WBo
        v_p[3 + i] = R[0, i] * x[nq] + R[1, i] * x[nq + 1] + R[2, i] * x[nq + 2]  # Rᵀ ω_WB
    return q_p, v_p, R


@njit(cache=True)
def _to_drake_symmetric(A, R):
    """Tᵀ A T of a symmetric A (Pinocchio's coordinates) in Drake's: exactly symmetric,
    column-major like Drake's matrices (the kernels downstream take one layout)."""
    nv = A.shape[0]
    B = np.empty((6, nv))  # the base rows of Tᵀ A: (R A[3:6], R A[0:3])
    for i in range(3):
        for j in range(nv):
            s_ang = 0.0
            s_lin = 0.0
            for k in range(3):
                s_ang += R[i, k] * A[3 + k, j]
                s_lin += R[i, k] * A[k, j]
            B[i, j] = s_ang
            B[3 + i, j] = s_lin
    D = np.empty((nv, nv))
    for i in range(6, nv):
        for j in range(6, nv):
            D[i, j] = A[i, j]
        for j in range(6):
            D[i, j] = B[j, i]
            D[j, i] = B[j, i]
    for i in range(6):  # the base block, B T_b: (B[:, 3:6] Rᵀ, B[:, 0:3] Rᵀ)
        for j in range(3):
            s_ang = 0.0
            s_lin = 0.0
            for k in range(3):
                s_ang += B[i, 3 + k] * R[j, k]
                s_lin += B[i, k] * R[j, k]
            D[i, j] = s_ang
            D[i, 3 + j] = s_lin
    for i in range(6):
        for j in range(i + 1, 6):
            D[i, j] = D[j, i] = 0.5 * (D[i, j] + D[j, i])
    return D.T


@njit(cache=True)
def _compose(A, B):
    """The affine product [R_A R_B | R_A p_B + p_A] of two 3 × 4 poses."""
    out = np.empty((3, 4))
    for i in range(3):
        for j in range(4):
            s = A[i, 3] if j == 3 else 0.0
            for k in range(3):
                s += A[i, k] * B[k, j]
            out[i, j] = s
    return out


@njit(cache=True)
def _frame_poses(q_p, R, length, placements, axes, q_index, frame_placements):
    """Each frame's pose X_WF (n, 3, 4): the base's pose (q_P's position, R), then along
    the frame's chain each joint's placement X_PJ and its rotation exp(q [axis]×)
    (Rodrigues), then the frame's placement on its joint (`_FrameChains`)."""
    n = length.shape[0]
    X = np.empty((n, 3, 4))
    for f in range(n):
        H = np.empty((3, 4))
        H[:, 0:3] = R
        H[:, 3] = q_p[0:3]
        for link in range(length[f]):
            H = _compose(H, placements[f, link])
            ux, uy, uz = axes[f, link, 0], axes[f, link, 1], axes[f, link, 2]
            angle = q_p[q_index[f, link]]
            s, c = np.sin(angle), np.cos(angle)
            t = 1.0 - c
            Rj = np.array([[c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy, 0.0],
                           [t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux, 0.0],
                           [t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz, 0.0]])
            H = _compose(H, Rj)
        X[f] = _compose(H, frame_placements[f])
    return X


@njit(cache=True)
def _frame_jacobians(J0, dJ0, X, support, v_p):
    """Each frame's `LOCAL_WORLD_ALIGNED` Jacobian J and time variation J̇ (n, 6, nv;
    rows: the origin's velocity, then ω, in world), as Pinocchio's `getFrameJacobian` and
    `getFrameJacobianTimeVariation` form them, from the joints' world Jacobian J0 and its
    time variation J̇0 (`data.J`, `data.dJ`: spatial, at the world origin), the frames'
    poses X and the velocities that move them: J_v = J0_v + J0_ω × p,
    J̇_v = J̇0_v + J̇0_ω × p + J0_ω × ṗ, with p the frame's origin and ṗ = J_v v."""
    n, nv = X.shape[0], J0.shape[1]
    J = np.zeros((n, 6, nv))
    dJ = np.zeros((n, 6, nv))
    for f in range(n):
        px, py, pz = X[f, 0, 3], X[f, 1, 3], X[f, 2, 3]
        pdx, pdy, pdz = 0.0, 0.0, 0.0
        for c in range(nv):
            if support[f, c]:
                wx, wy, wz = J0[3, c], J0[4, c], J0[5, c]
                J[f, 0, c] = J0[0, c] + (wy * pz - wz * py)
                J[f, 1, c] = J0[1, c] + (wz * px - wx * pz)
                J[f, 2, c] = J0[2, c] + (wx * py - wy * px)
                J[f, 3, c], J[f, 4, c], J[f, 5, c] = wx, wy, wz
                pdx += J[f, 0, c] * v_p[c]
                pdy += J[f, 1, c] * v_p[c]
                pdz += J[f, 2, c] * v_p[c]
        for c in range(nv):
            if support[f, c]:
                wx, wy, wz = J0[3, c], J0[4, c], J0[5, c]
                ax, ay, az = dJ0[3, c], dJ0[4, c], dJ0[5, c]
                dJ[f, 0, c] = dJ0[0, c] + (ay * pz - az * py) + (wy * pdz - wz * pdy)
                dJ[f, 1, c] = dJ0[1, c] + (az * px - ax * pz) + (wz * pdx - wx * pdz)
                dJ[f, 2, c] = dJ0[2, c] + (ax * py - ay * px) + (wx * pdy - wy * pdx)
                dJ[f, 3, c], dJ[f, 4, c], dJ[f, 5, c] = ax, ay, az
    return J, dJ


@njit(cache=True)
def _drake_terms(x, q_p, v_p, R, upper, C, J0, dJ0, length, placements, axes, q_index, frame_placements,
                 support, g):
    """`ModelTerms`' arrays, in its order (the poses' array X before J_W and A), in Drake's
    coordinates, from Drake's state x, Pinocchio's q_P, v_P, M (its upper triangle) and
    Coriolis matrix, the frames' poses (`_frame_poses`), Jacobians and bias accelerations
    (`_frame_jacobians`), and gravity g (module docstring's formulas).

    The CoM is read off M_P's base block, the whole tree's spatial inertia in the base
    frame: [[m I, m [c]×ᵀ], [m [c]×, ·]], with c the CoM in B; p_com = p_WBo + R c. Its
    Jacobian, bias and gravity's generalized force come from M's and C v's base
    translational rows, as `RobotKinematics.com_jacobian_bias` and `dynamics` take them."""
    X = _frame_poses(q_p, R, length, placements, axes, q_index, frame_placements)
    J, dJ = _frame_jacobians(J0, dJ0, X, support, v_p)
    nv = upper.shape[0]
    M = np.empty((nv, nv))
    for i in range(nv):
        for j in range(i, nv):
            M[i, j] = M[j, i] = upper[i, j]
    vx, vy, vz, wx, wy, wz = v_p[0], v_p[1], v_p[2], v_p[3], v_p[4], v_p[5]
    a_b = np.array([vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx])  # Ṫ v_D = (v_B × ω_B, 0)
    S = np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])  # [ω_B]×
    tau = np.empty(nv)  # C_P v_P + M_P Ṫ v_D
    for i in range(nv):
        s = M[i, 0] * a_b[0] + M[i, 1] * a_b[1] + M[i, 2] * a_b[2]
        for j in range(nv):
            s += C[i, j] * v_p[j]
        tau[i] = s
    Cv = tau.copy()
    for i in range(3):
        Cv[i] = R[i, 0] * tau[3] + R[i, 1] * tau[4] + R[i, 2] * tau[5]
        Cv[3 + i] = R[i, 0] * tau[0] + R[i, 1] * tau[1] + R[i, 2] * tau[2]
    K = C + C.T  # Ṁ_P, then + Ω M_P − M_P Ω
    for blk in range(2):
        o = 3 * blk
        for i in range(3):
            for j in range(nv):
                s = 0.0
                for k in range(3):
                    s += S[i, k] * M[o + k, j]
                K[o + i, j] += s
        for i in range(nv):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    s += M[i, o + k] * S[k, j]
                K[i, o + j] -= s
    n = J.shape[0]
    J_W = np.empty((n, 6, nv))
    A = np.empty((n, 6))
    a = np.empty(6)
    for f in range(n):
        for i in range(6):
            s = J[f, i, 0] * a_b[0] + J[f, i, 1] * a_b[1] + J[f, i, 2] * a_b[2]
            for j in range(nv):
                s += dJ[f, i, j] * v_p[j]
            a[i] = s
        for i in range(3):
            A[f, i] = a[3 + i]  # Drake's (α, a)
            A[f, 3 + i] = a[i]
            for j in range(6, nv):
                J_W[f, i, j] = J[f, 3 + i, j]
                J_W[f, 3 + i, j] = J[f, i, j]
        for i in range(6):  # the base columns, J T_b: (J[:, 3:6] Rᵀ, J[:, 0:3] Rᵀ)
            src = 3 + i if i < 3 else i - 3  # the row of Pinocchio's J for Drake's row i
            for j in range(3):
                J_W[f, i, j] = J[f, src, 3] * R[j, 0] + J[f, src, 4] * R[j, 1] + J[f, src, 5] * R[j, 2]
                J_W[f, i, 3 + j] = J[f, src, 0] * R[j, 0] + J[f, src, 1] * R[j, 1] + J[f, src, 2] * R[j, 2]
    m = M[0, 0]
    c = np.array([M[1, 5] - M[2, 4], M[2, 3] - M[0, 5], M[0, 4] - M[1, 3]]) / (2.0 * m)
    p_com = q_p[0:3] + R @ c
    M_d = _to_drake_symmetric(M, R)
    nq = x.shape[0] - nv
    J_com_t = np.empty((nv, 3))  # J_comᵀ: J_com column-major, as Drake's M's rows
    tau_g = np.empty(nv)
    v_com = np.zeros(3)
    for j in range(nv):
        for i in range(3):
            J_com_t[j, i] = M_d[3 + i, j] / m
            v_com[i] += J_com_t[j, i] * x[nq + j]
        tau_g[j] = M_d[3, j] * g[0] + M_d[4, j] * g[1] + M_d[5, j] * g[2]
    return (M_d, Cv, tau_g, _to_drake_symmetric(K, R), R, x[nq:nq + 3].copy(), p_com, v_com, J_com_t.T,
            Cv[3:6] / m, X, J_W, A)
