"""State estimation and F/T sensing (docs/composing.md).

`StateEstimator` turns the plant state into what the controllers read: the state
with a base-orientation bias (paper §V.B, scenario (b)), the CoM state and each
contact's pose and velocity in the CoM frame (the reduced model's x, eq. 6).

`ForceTorqueSensors` reads the reaction wrench at each sensor weld (the sole or palm
link is the weld's child, the weld frame is the contact frame) and reports the wrench
the environment applies to the robot at the contact frame, in the contact frame,
with seeded white noise.
"""

from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from bfc_drake.math.compiled_kernels import add_row, sensor_wrenches
from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.robot.record import ContactSpec
from bfc_drake.systems.context_memo import ContextMemo

COM_STATE_SIZE = 18  # p_com, v_com, R_base (row-major), ω_base (world)
CONTACT_STATE_SIZE = 18  # p_rel, R_rel (row-major), v_rel, ω_rel (CoM frame)


def bias_rotation(base_rpy_bias_deg) -> np.ndarray:
    """The estimation bias R_bias (3×3) of a base roll-pitch-yaw bias in degrees."""
    return RollPitchYaw(np.radians(base_rpy_bias_deg)).ToRotationMatrix().matrix()


def biased_positions(plant, q: np.ndarray, base_rpy_bias_deg, base_body: str) -> np.ndarray:
    """Positions q as the estimator sees them at rest (`biased_state` with v = 0);
    `base_body`: the robot's floating base."""
    x = np.concatenate([q, np.zeros(plant.num_velocities())])
    return biased_state(plant, x, bias_rotation(base_rpy_bias_deg),
                        base_state_indices(plant, base_body))[:plant.num_positions()]


def base_state_indices(plant, base_body: str) -> tuple[int, int]:
    """(first index of the base quaternion in x, first index of its velocities in x) of
    the floating body `base_body`."""
    base = plant.GetBodyByName(base_body)
    return base.floating_positions_start(), plant.num_positions() + base.floating_velocities_start_in_v()


def biased_state(plant, x: np.ndarray, R_bias: np.ndarray, indices: tuple[int, int]) -> np.ndarray:
    """The state as seen through an orientation bias: the world rotated about the base.

    The base orientation becomes R_bias·R and its world-frame velocities are
    rotated alike; the base position is kept. `indices`: `base_state_indices(plant,
    base_body)`, precomputed (the estimator's per-tick call).
    """
    iq, iv = indices
    x = x.copy()
    quat = x[iq:iq + 4]
    R = RotationMatrix(_quat(quat)).matrix()
    q_new = RotationMatrix(R_bias @ R).ToQuaternion()
    x[iq:iq + 4] = [q_new.w(), q_new.x(), q_new.y(), q_new.z()]
    x[iv:iv + 3] = R_bias @ x[iv:iv + 3]
    x[iv + 3:iv + 6] = R_bias @ x[iv + 3:iv + 6]
    return x


def _quat(q):
    q = np.asarray(q, float)
    return Quaternion(q / np.linalg.norm(q))


class StateEstimator(LeafSystem):
    """Estimated state, CoM state and contact states in the CoM frame."""

    def __init__(self, controller_plant, contacts: Sequence[ContactSpec], base_body: str,
                 base_rpy_bias_deg=(0.0, 0.0, 0.0)):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order; `base_body`:
        its floating base."""
        super().__init__()
        self._plant = controller_plant
        self._kin = RobotKinematics.shared(controller_plant, contacts, base_body)
        self._R_bias = bias_rotation(base_rpy_bias_deg)
        self._biased = bool(np.any(np.asarray(base_rpy_bias_deg) != 0.0))
        self._base_indices = base_state_indices(controller_plant, base_body)
        nx = controller_plant.num_multibody_states()
        self._state_in = self.DeclareVectorInputPort("plant_state", nx)
        state = {self.input_port_ticket(self._state_in.get_index())}
        # Output ports are cached: com_state and contact_states read this one's value.
        self._est_port = self.DeclareVectorOutputPort(
            "estimated_state", nx, self._calc_estimate, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "com_state", COM_STATE_SIZE, self._calc_com_state, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "contact_states", CONTACT_STATE_SIZE * len(contacts), self._calc_contact_states,
            prerequisites_of_calc=state,
        )

    def _calc_estimate(self, context, output: BasicVector):
        x = self._state_in.Eval(context)
        output.SetFromVector(biased_state(self._plant, x, self._R_bias, self._base_indices)
                             if self._biased else x)

    def _calc_com_state(self, context, output: BasicVector):
        self._kin.set_state(self._est_port.Eval(context))
        output.SetFromVector(self._kin.com_state())

    def _calc_contact_states(self, context, output: BasicVector):
        self._kin.set_state(self._est_port.Eval(context))
        output.SetFromVector(self._kin.contact_states())


def unpack_com_state(x: np.ndarray):
    return x[0:3], x[3:6], x[6:15].reshape(3, 3), x[15:18]


def unpack_contact_states(x: np.ndarray):
    """[(p_rel, R_rel, v_rel, w_rel), ...] from a `contact_states` vector."""
    out = []
    for k in range(len(x) // CONTACT_STATE_SIZE):
        s = x[k * CONTACT_STATE_SIZE:(k + 1) * CONTACT_STATE_SIZE]
        out.append((s[0:3], s[3:12].reshape(3, 3), s[12:15], s[15:18]))
    return out


NOISE_BLOCK = 250  # ticks whose noise is drawn at once


def tick_noise(seed: int, tick: int, size: int) -> np.ndarray:
    """Unit white noise of one tick: `default_rng([seed, tick])`'s first `size` normals."""
    return np.random.default_rng([seed, tick]).standard_normal(size)


class _NoiseBlock:
    """The noise of NOISE_BLOCK consecutive ticks, from tick `start` (a memo): each row is
    `tick_noise` times the standard deviations, the product `noise` returns."""

    def __init__(self, size: int):
        self.start = 0
        self.block = np.zeros((0, size))


class ForceTorqueSensors(LeafSystem):
    """6-axis F/T sensors at the ankle and wrist welds, with seeded white noise.

    Output wrenches are (f, τ) per contact, applied by the environment on the robot,
    at the contact frame origin, in the contact frame. The weld's reaction wrench is
    the one on its child (sole/palm) at the weld frame; the child's weight (and that
    of anything below it, such as a compliant_shear pad) is removed statically, so
    the reading is the contact wrench itself.
    """

    def __init__(self, plant, contacts: Sequence[ContactSpec], period, force_std=0.0, torque_std=0.0,
                 seed=0):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order (their welds and
        links)."""
        super().__init__()
        self._names = [c.name for c in contacts]
        n = len(self._names)
        self._joint_index = [int(plant.GetJointByName(c.weld).index()) for c in contacts]
        self._body_index = [int(plant.GetBodyByName(c.body).index()) for c in contacts]
        g = plant.gravity_field().gravity_vector()
        self._weight = [self._child_weight(plant, c.body, g) for c in contacts]
        self._mg_W = np.array([w[0] for w in self._weight])  # (n, 3)
        self._p_CScm = np.array([w[1] for w in self._weight])  # (n, 3)
        self._std = np.concatenate([np.full(3, force_std), np.full(3, torque_std)] * n)
        self._noisy = bool(np.any(self._std > 0))
        self._seed = seed
        self._period = period
        self._noise_block = ContextMemo(self, "noise_block", _NoiseBlock(6 * n))
        self._no_noise = np.zeros(6 * n)
        self._reaction_in = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()])
        )
        self._poses_in = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        # Output ports are cached: measured_wrenches reads this one's value.
        self._true_port = self.DeclareVectorOutputPort(
            "true_wrenches", 6 * n, lambda c, o: o.SetFromVector(self.true_wrenches(c)),
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )
        self.DeclareVectorOutputPort(
            "measured_wrenches", 6 * n, self._calc_measured,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.time_ticket()},
        )

    @staticmethod
    def _child_weight(plant, body: str, g):
        """(m·g in world, CoM in the link frame) of everything below the sensor weld.

        The sole or palm link, and whatever hangs from it (the pads of
        `compliant_shear`, at rest): a real sensor is tared with its foot attached.
        """
        link = plant.GetBodyByName(body)
        joints = [plant.get_joint(j) for j in plant.GetJointIndices()]
        below, frontier = [], [link.index()]
        while frontier:  # the subtree of the link: bodies whose parent joint hangs from it
            parent = frontier.pop()
            children = [j.child_body().index() for j in joints if j.parent_body().index() == parent]
            below += children
            frontier += children
        M = link.default_spatial_inertia()
        if not below:
            return link.default_mass() * g, M.get_com()
        ctx = plant.CreateDefaultContext()
        M_all = plant.CalcSpatialInertia(ctx, link.body_frame(), [link.index(), *below])
        return M_all.get_mass() * g, M_all.get_com()

    def noise(self, time: float, context=None) -> np.ndarray:
        """The noise of the sample at `time`: white, seeded, a pure function of the tick.

        Keyed by (seed, tick) rather than drawn in a discrete update: the value is the
        same however often it is evaluated, and re-running a run reproduces it. With
        `context` (this system's), the generators of NOISE_BLOCK ticks are drawn
        together into that context's memo (one generator per tick costs
        ~60 µs inside the loop, where nothing is in the CPU's caches, and ~11 µs a
        tick in a tight loop); the values are those of `tick_noise` either way.
        """
        if not self._noisy:
            return np.zeros(len(self._std))
        tick = int(round(time / self._period))
        if context is None:
            return tick_noise(self._seed, tick, len(self._std)) * self._std
        block, row = self._noise_row(tick, context)
        return block[row].copy()

    def _noise_row(self, tick: int, context):
        """(the memo's block, the row of `tick`) in `context`, the block drawn anew when
        `tick` is outside it (`noise`)."""
        memo = self._noise_block.get(context)
        if not memo.start <= tick < memo.start + len(memo.block):
            memo.start = tick
            size = len(self._std)
            unit = np.array([tick_noise(self._seed, k, size) for k in range(tick, tick + NOISE_BLOCK)])
            memo.block = unit * self._std
        return memo.block, tick - memo.start

    def true_wrenches(self, context) -> np.ndarray:
        reactions = self._reaction_in.Eval(context)
        poses = self._poses_in.Eval(context)
        n = len(self._names)
        if not reactions:
            return np.zeros(6 * n)
        # Per contact: F on the child at the weld (contact) frame, in that frame; the
        # child's statics F_contact + F_weld + weight = 0 (`compiled_kernels.sensor_wrenches`).
        F = np.array([reactions[ji].get_coeffs() for ji in self._joint_index])  # (τ, f)
        X = np.array([poses[bi].GetAsMatrix34() for bi in self._body_index])
        return sensor_wrenches(F, X, self._mg_W, self._p_CScm)

    def _calc_measured(self, context, output):
        """The true wrenches plus the tick's noise (`noise`). Without noise it is still a sum,
        with zeros: a −0.0 of the true wrenches reads +0.0, as it always has."""
        true = self._true_port.Eval(context)
        if not self._noisy:
            output.SetFromVector(true + self._no_noise)
            return
        block, row = self._noise_row(round(context.get_time() / self._period), context)
        output.SetFromVector(add_row(true, block, row))


def unpack_wrenches(w: np.ndarray):
    """[(f, τ), ...] from a wrench vector."""
    return [(w[6 * k:6 * k + 3], w[6 * k + 3:6 * k + 6]) for k in range(len(w) // 6)]
