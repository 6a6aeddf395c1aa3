"""The scenario's schema: the typed dataclasses of one closed-loop run, and their constants.

A scenario is a diagram configuration: which contacts are active and where, how
stiff the environment is and what the controller believes, the pushes, the sensor
noise, the stabilizer and its gains. `Scenario` is the top; every block is a
dataclass with defaults, read with Drake's `yaml_load_typed` (the pattern of Drake's
`hardware_sim.py` and the manipulation course's `station.py`) by `loading`, after a
schema check of our own that names the file and the field of any bad input. The
value checks are `validation`'s; the constrained BFC's own fields are `constrained`'s.
"""

import dataclasses as dc
import typing

from bfc_drake.bfc.internal_forces import InternalForceConfig
from bfc_drake.bfc.load_weighted_split import LoadWeighting
from bfc_drake.config.constrained import ConstraintQpConfig
from bfc_drake.config.horizon import HorizonQpConfig
from bfc_drake.config.motion import MotionConfig

if typing.TYPE_CHECKING:
    from bfc_drake.robot.record import Robot

SUPPORT_KINDS = ("floor", "table", "panel")
LAYOUTS = ("corners", "corners_1x1_patches", "corners_2x1", "corners_2x2", "corners_2x2_merged", "flat")
FRICTION_MODELS = ("stiction", "regularized", "compliant_shear")
# Where the controller's whole-body terms come from (`Scenario.controller_model`).
CONTROLLER_MODELS = ("drake", "pinocchio")
# v_s of the regularized friction when a scenario gives none (m/s); docs/results/contacts.md.
DEFAULT_STICTION_TOLERANCE = 1.0e-4


@dc.dataclass
class RobotConfig:
    """The robot of a scenario (`robot:`): a preset, `bfc_drake/robots/<preset>.yaml`, or a
    robot file of one's own in the same format.

    Args:
        preset: the preset's name (`robot.presets.preset_names`; `humanoid`, the model of
            `models/humanoid.sdf`, by default).
        file: a robot file (the presets' format, `robot.presets.PresetFile`: the model, its
            packages, the floating base, the contacts, the posture seed, the joints), a path
            relative to the scenario file that names it; when given it replaces `preset`.
    """

    preset: str = "humanoid"
    file: str = ""

    def load(self) -> "Robot":
        """The `robot.record.Robot` of the file or the preset (once per process,
        `robot.presets.load_robot_file`). Raises ValueError for an unknown preset and a file
        that cannot be read (a loaded scenario has neither)."""
        from bfc_drake.robot.presets import load_preset, load_robot_file  # noqa: PLC0415 - needs Drake

        return load_robot_file(self.file) if self.file else load_preset(self.preset)


@dc.dataclass
class ContactConfig:
    """One active contact (paper §V, Table I).

    Args:
        name: one of the robot's contacts (the humanoid's: RF, LF, RH or LH).
        support: name of the visible support it rests on (see `SupportConfig`).
        position: world position of the contact frame origin on the undeformed
            support surface (m).
        rpy_deg: orientation of the contact frame; its z axis is the support's
            outward normal (from the environment into the limb).
        stiffness: normal stiffness K_f,p of the environment (N/m), Table I.
        damping: normal damping K_f,d of the environment (N·s/m), Table I.
        friction: Coulomb friction coefficient.
        free_yaw: only the normal of the limb is set by `rpy_deg`; its rotation
            about the normal is left to the inverse kinematics (for hands).
    """

    name: str = "RF"
    support: str = "floor"
    position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    stiffness: float = 3.0e4
    damping: float = 1.0e3
    friction: float = 1.0
    free_yaw: bool = False


@dc.dataclass
class SupportConfig:
    """A visible support with ordinary collision geometry (floor, table, panel).

    Its frame is the centre of the support surface, z the outward normal.
    """

    name: str = "floor"
    kind: str = "floor"
    position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dc.dataclass
class ModelErrorConfig:
    """What the controller believes: the identified value × (1 − error) (paper §V).

    Args:
        stiffness: relative error on the linear stiffness (0.2 = 20 % low).
        damping: relative error on the linear damping.
        rotational_stiffness: relative error on the angular stiffness; None = same
            as `stiffness` (Fig. 5 lowers both together).
        rotational_damping: None = same as `damping`.
    """

    stiffness: float = 0.0
    damping: float = 0.0
    rotational_stiffness: float | None = None
    rotational_damping: float | None = None


@dc.dataclass
class PushConfig:
    """An external force on a body, in world coordinates, applied at its origin."""

    body: str = "pelvis"
    force: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    start: float = 0.5
    duration: float = 0.1


@dc.dataclass
class SensorNoiseConfig:
    """White noise on the F/T readings (seeded)."""

    force_std: float = 0.0
    torque_std: float = 0.0
    seed: int = 0


@dc.dataclass
class EstimationConfig:
    """State-estimation errors: a constant bias on the base orientation."""

    base_rpy_bias_deg: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dc.dataclass
class InitialConfig:
    """Initial posture, found by inverse kinematics from the contact placements.

    Args:
        com: target CoM position in world (m).
        base_rpy_deg: target base orientation.
        preload: start with each contact pressed by its static deflection, so the
            run starts close to static equilibrium (paper §V).
    """

    com: list[float] = dc.field(default_factory=lambda: [0.02, 0.0, 0.78])
    base_rpy_deg: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    preload: bool = True


@dc.dataclass
class HoldConfig:
    """`HoldStabilizer`: PD of each contact's pose in the CoM frame to its initial value."""

    kp: float = 400.0
    kd: float = 40.0
    kp_rot: float = 400.0
    kd_rot: float = 40.0


@dc.dataclass
class WholeBodyQpConfig:
    """Weights and gains of the whole-body QP (eq. 23)."""

    contact_weight: float = 1.0e3
    posture_weight: float = 1.0
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    regularization: float = 1.0e-6
    max_joint_acceleration: float = 500.0
    # Contact-force mode (the feet-damping baseline) only:
    com_weight: float = 1.0e3
    wrench_weight: float = 1.0e-3
    base_weight: float = 100.0
    base_kp: float = 10.0
    base_kd: float = 6.3
    min_normal_force: float = 15.0
    # A tipping contact's hinge task (`systems/hinge_contact.py`): below the measured
    # normal force hinge_load_high (N; fully from hinge_load_low down) with its CoP at
    # an edge (|c| / h from hinge_edge_low to hinge_edge_high), a contact's task of eq. (23)
    # blends to a pinned pivot at its CoP (a_P = −hinge_damping·v_P), its yaw and
    # cross-tilt damped and its roll about the edge weighed hinge_roll_weight; 0 = off.
    hinge_load_high: float = 0.0
    hinge_load_low: float = 100.0
    hinge_edge_low: float = 0.6
    hinge_edge_high: float = 0.85
    hinge_damping: float = 100.0
    hinge_roll_weight: float = 0.0


@dc.dataclass
class TorqueConfig:
    """Passivity torque layer (eq. 2 with eq. 24)."""

    passivity_lambda: float = 50.0
    use_measured_wrenches: bool = True
    reset_base_reference: bool = True
    reference_leak: float = 0.0
    # μ_s of a hinge contact's friction limit (`systems/hinge_contact.py`): the wrenches the
    # torques assume keep ‖f_t‖ ≤ hinge_friction·f_z,measured on a contact the qp.hinge_*
    # blend takes; 0 = off.
    hinge_friction: float = 0.0



@dc.dataclass
class PlantConfig:
    """The plant's tangential contact model (the normal springs are Table I's either way).

    Args:
        friction_model: `stiction`: discrete SAP; friction holds x, y and yaw
            near-rigidly, and the normal damping is linear Kelvin–Voigt (relaxation
            times). `regularized`: the paper's simulator as closely as Drake allows:
            Drake's `lagged` approximation, regularized Coulomb friction (creep
            v_t = v_s·s with s/√(1 + s²) = ‖f_t‖/(μ f_n)) and Hunt–Crossley normal
            dissipation calibrated per contact so that the linearized damping at
            its static load is Table I's K_f,d (`robot/contact_model.py`).
            `compliant_shear`: the reduced model's isotropic spring made physical, a
            rubber sole: SAP stiction in series with a tangential spring-damper in x, y
            (Table I's K_f,p, K_f,d) and yaw (the mean of the plant's roll and pitch
            values), a 0.1 kg pad on implicit PD joints under each sole or palm
            (`plant/compliant_shear.py`).
        stiction_tolerance: v_s (m/s) of the regularized friction; `regularized`
            only; None = DEFAULT_STICTION_TOLERANCE.
    """

    friction_model: str = "stiction"
    stiction_tolerance: typing.Optional[float] = None

    def resolved_stiction_tolerance(self) -> float | None:
        """v_s in m/s for `regularized`, None for a model without it."""
        if self.friction_model != "regularized":
            return None
        return DEFAULT_STICTION_TOLERANCE if self.stiction_tolerance is None else self.stiction_tolerance


@dc.dataclass
class MonitorConfig:
    """Fall detection."""

    com_height_min: float = 0.45
    com_error_max: float = 0.25


@dc.dataclass
class BalanceForceConfig:
    """`BalanceForceController` (paper §IV): LQR weights (eq. 22) and blending (eqs. 16–18).

    Args:
        q_com: diagonal weights of Q_com on (p_com, ṗ_com, Ω, ω), each times I3.
        q_contact: diagonal weights of Q_c on (p_c, Ω_c, ṗ_c, ω_c), each times I3.
        p_contact: P = p_contact·I6 per contact.
        w_f, w_t: force and torque blending weights of W (eq. 18).
        tangential_stiffness_ratio: the model's stiffness in the directions held by
            friction (x, y, yaw), relative to the normal (1 = isotropic, Table I).
    """

    q_com: list[float] = dc.field(default_factory=lambda: [1.0e4, 1.0, 3.0e4, 1.0])
    q_contact: list[float] = dc.field(default_factory=lambda: [3.0e4, 1.0, 3.0e4, 1.0])
    p_contact: float = 1.0
    w_f: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.5])
    w_t: list[float] = dc.field(default_factory=lambda: [0.5, 0.5, 0.0])
    tangential_stiffness_ratio: float = 1.0


@dc.dataclass
class FeetDampingConfig:
    """`FeetDampingStabilizer`: the feet damping baseline (docs/modelling_notes.md §12–§14, §17).

    Args:
        gains_mode: "explicit" (use k_p, k_i, k_d) or "pole_placement" (place the
            poles alpha, beta, gamma of the LIP + first-order ZMP-lag model,
            lipm_walking "DCM pole placement", `dcm.pole_placement_gains`).
        k_p, k_i, k_d: DCM gains in explicit mode (mc_rtc JVRC1 module: 5, 10, 0.5).
        alpha, beta, gamma: closed-loop poles [rad/s] for pole placement
            (lipm_walking: -10, -5, -1).
        omega_z: ZMP-lag corner frequency [rad/s] for pole placement; <= 0 picks it
            automatically: from the contacts' stiffness and damping with
            `zmp_lag.zmp_lag_from_contact` if the stabilizer is given them, else 10.
        clamp_gains: clip the gains to mc_rtc's limits (P <= 20, I <= 100, D <= 2) as
            its `checkGains` does.
        k_cdot: CoM velocity error gain (mc_rtc `comdErrorGain`, 1).
        T_i: time constant of the DCM integral EMA [s] (10).
        T_d: period of the derivative's stationary-offset filter [s] (1).
        integral_saturation: bound of the DCM integral [m] (0.05, mc_rtc
            `MAX_AVERAGE_DCM_ERROR`).
        zmp_height: world height of the ZMP plane [m] (the floor); also sets the LIP
            omega = sqrt(g / (c_ref,z - zmp_height)).
        kp_z, kd_z: vertical PD of the desired CoM acceleration [1/s², 1/s].
        A_cop: CoP admittances [A_x, A_y] [rad/(s·N·m)]: omega_y = A_x (tau_y,m - tau_y,d),
            omega_x = A_y (tau_x,m - tau_x,d) (0.01 for HRP-4/JVRC1).
        max_angular_velocity: clamp of the foot-damping angular velocity [rad/s] (0.3).
        max_linear_velocity: clamp of the force-difference vertical velocity [m/s] (0.1).
        vel_filter_gain: low-pass v <- g v + (1 - g) v_new of the foot damping
            velocity (mc_rtc `copVelFilterGain`, 0.8); 0 disables it.
        A_dfz: foot force difference admittance [m/(s·N)] (1e-4); 0 disables it.
        D_dfz: foot height difference damping [1/s] (0).
        f_vdc: vertical drift compensation frequency [Hz] (1).
        min_normal_force: lower bound of each contact's normal force in the QP, and
            the "in the air" threshold on the total measured normal force [N] (15).
        w_net, w_ankle, w_pressure: distribution QP weights (mc_rtc `FDQPWeights`:
            1e4, 100, 1).
        contact_task_stiffness: K_c of a_i* = K_c (X_i,0 (-) X_i) + D_c (V_ref - V) [1/s²] (1).
        contact_task_damping: D_c [1/s] (300, mc_rtc's foot task damping).
        com_task_stiffness: K (per axis, world) of the CoM output
            a_c* = K (c_ref - c) - 2 sqrt(K) cdot (+ cddot_d); 0: none (mc_rtc's CoM
            task uses [1000, 1000, 100] on the reference, docs/modelling_notes.md §16).
        com_add_dcm: add the DCM law's cddot_d to the CoM output (True; with
            com_task_stiffness = 0 the output is exactly cddot_d).
        damp_hands: apply CoP damping to the hand contacts too (True); False holds
            the hands with the contact task only (omega_ref = 0).
        passivity_lambda: λ of the torque layer (eq. 24) when this baseline runs;
            None keeps the scenario's `torque.passivity_lambda`. Each controller is
            compared at its own tuned λ (docs/results/paper_scenarios.md, "Torque-layer λ").
    """

    gains_mode: str = "explicit"
    k_p: float = 5.0
    k_i: float = 10.0
    k_d: float = 0.5
    alpha: float = -10.0
    beta: float = -5.0
    gamma: float = -1.0
    omega_z: float = 0.0
    clamp_gains: bool = True
    k_cdot: float = 1.0
    T_i: float = 10.0
    T_d: float = 1.0
    integral_saturation: float = 0.05
    zmp_height: float = 0.0
    kp_z: float = 25.0
    kd_z: float = 10.0
    A_cop: list[float] = dc.field(default_factory=lambda: [0.01, 0.01])
    max_angular_velocity: float = 0.3
    max_linear_velocity: float = 0.1
    vel_filter_gain: float = 0.8
    A_dfz: float = 1.0e-4
    D_dfz: float = 0.0
    f_vdc: float = 1.0
    min_normal_force: float = 15.0
    w_net: float = 1.0e4
    w_ankle: float = 100.0
    w_pressure: float = 1.0
    contact_task_stiffness: float = 1.0
    contact_task_damping: float = 300.0
    com_task_stiffness: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    com_add_dcm: bool = True
    damp_hands: bool = True
    passivity_lambda: typing.Optional[float] = None


@dc.dataclass
class ConstrainedBalanceForceConfig(ConstraintQpConfig):
    """`ConstrainedBalanceForceController`: the paper's BFC (`bfc`) and a constraint QP around it."""

    bfc: BalanceForceConfig = dc.field(default_factory=BalanceForceConfig)


@dc.dataclass
class HorizonBalanceForceConfig(HorizonQpConfig):
    """`HorizonBalanceForceController`: the paper's BFC (`bfc`) and a linear MPC over a horizon
    around it (`config.horizon.HorizonQpConfig`, `bfc_drake.bfc.mpc`)."""

    bfc: BalanceForceConfig = dc.field(default_factory=BalanceForceConfig)


StabilizerConfig = typing.Union[HoldConfig, BalanceForceConfig, FeetDampingConfig,
                                ConstrainedBalanceForceConfig, HorizonBalanceForceConfig]


@dc.dataclass
class Scenario:
    """One closed-loop run, as a diagram configuration.

    Args:
        name: short name, used for the run folder.
        description: free text.
        robot: the robot (`RobotConfig`: a preset; the humanoid by default).
        duration: simulated time (s).
        time_step: plant time step (s); discrete SAP.
        control_period: controller period (s); a multiple of `time_step`.
        controller_model: what computes the controller's whole-body terms (M, C v, Ṁ,
            the CoM, the contact frames' poses, Jacobians and bias accelerations) from its
            model of the robot (`plant/kinematics.py`): `drake`, the controller plant
            itself, or `pinocchio`, a Pinocchio model built from that plant
            (`plant/pinocchio_model.py`), in one pass per tick with Ṁ analytic (the
            default: a tick costs about a fifth less; docs/results/performance.md).
            The two agree to round-off (1e-15 relative, `tests/test_pinocchio_model.py`),
            so a run's metrics differ between them at the 1e-11 level, more where a
            controller amplifies round-off (the constrained BFC's friction QP: up to 4e-4
            over (a)) or a scenario is chaotic at it (scenario (e)).
        contact_layout: `corners` (four 2 × 2 cm patches at the corners, like the
            paper's corner spheres, 2 triangles each, in one mesh per face) or `flat`
            (the whole face, tessellated); `corners_2x2` is the finer corner layout
            used before `corners` (8 triangles a patch), `corners_1x1_patches`,
            `corners_2x1` and `corners_2x2_merged` the other tessellations tried
            (`robot/contact_model.py`, docs/results/performance.md "Contact tessellation").
        contact_surface_representation: `polygon` or `triangle`.
        plant: the tangential contact model (`PlantConfig`).
        static_stability_note: must be non-empty if the stance is not statically
            stable for a rigid robot about each axis.
        record: record to Meshcat and write recording.html.
        baseline: the feet-damping baseline that `bfc-drake compare` runs in place
            of the scenario's stabilizer (its tuned gains).
        internal_forces: what eq. (2)'s −Jᵀ F uses for the internal contact wrenches
            (`internal_forces.InternalForceConfig`; not used by the baseline, whose
            torque layer takes its QP's wrenches).
        split: how a net wrench is split over the contacts, the same everywhere it is:
            the BFC's equilibrium wrenches (x*, eq. 14), the initial preload and the
            internal-force regulator's desired distribution. `least_norm` (the
            paper's: the BFC's weighted least norm, the preload's least-squares normal
            forces, the regulator's least internal wrench) or `min_friction` (the
            least largest friction utilization, `bfc.friction_split`, with the CoP
            regions shrunk by `internal_forces.split_cop_margin` (0.02 m by default) and f_z ≥
            `internal_forces.min_normal_force`; docs/modelling_notes.md §18).
            Measured: `min_friction` lowers the feet's friction with the measured
            internal forces, but with `internal_forces.mode=regulated` in (b) the
            hands slide (docs/results/internal_forces.md, "The friction-optimal split in the loop"),
            so the default stays `least_norm`.
        split_weights: the `least_norm` split's weights on (f_x, f_y, f_z, τ_x, τ_y, τ_z)
            of each contact, in its frame: the BFC's x* (eq. 14) and, with a `motion`, its
            reference along the path (`bfc.equilibrium.DEFAULT_WRENCH_WEIGHTS`, the
            paper's x*, by default: cheap ankle torques). Torque weights of 1e4 carry a
            CoM offset on the normal forces, the CoPs near the soles' centres
            (scenario (d), docs/results/scenario_d.md).
        split_load: the `least_norm` split's tangential weights follow the contacts'
            normal loads (`bfc.load_weighted_split.LoadWeighting`): a contact loaded below
            `threshold` times the mean normal load is asked less tangential force, as the
            square of its load, and with `friction_margin` the split keeps every contact
            that far inside its friction cone where a split can. Everywhere the split is
            taken (x*, a motion's x*(t) and u*(t), the regulator's anchor along it, the
            MPC's reference wrenches), in the internal-force regulator's split of the
            measured net wrench, and with `input_power` in the LQR's tangential input
            weights along a motion; the preload is normal forces only. `threshold: 0` (the
            default) is the least-norm split everywhere.
        motion: a moving CoM reference the BFC follows (`motion.MotionConfig`, paper
            §VI); none: the static reference of the paper.
    """

    name: str = "stand_two_feet"
    description: str = ""
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    duration: float = 5.0
    time_step: float = 1.0e-3
    control_period: float = 1.0e-3
    controller_model: str = "pinocchio"
    contact_layout: str = "corners"
    contact_surface_representation: str = "polygon"
    plant: PlantConfig = dc.field(default_factory=PlantConfig)
    supports: list[SupportConfig] = dc.field(default_factory=lambda: [SupportConfig()])
    contacts: list[ContactConfig] = dc.field(
        default_factory=lambda: [
            ContactConfig(name="RF", position=[0.02, -0.1, 0.0]),
            ContactConfig(name="LF", position=[0.02, 0.1, 0.0]),
        ]
    )
    initial: InitialConfig = dc.field(default_factory=InitialConfig)
    model_error: ModelErrorConfig = dc.field(default_factory=ModelErrorConfig)
    pushes: list[PushConfig] = dc.field(default_factory=list)
    sensor_noise: SensorNoiseConfig = dc.field(default_factory=SensorNoiseConfig)
    estimation: EstimationConfig = dc.field(default_factory=EstimationConfig)
    stabilizer: StabilizerConfig = dc.field(default_factory=HoldConfig)
    baseline: FeetDampingConfig = dc.field(default_factory=FeetDampingConfig)
    qp: WholeBodyQpConfig = dc.field(default_factory=WholeBodyQpConfig)
    torque: TorqueConfig = dc.field(default_factory=TorqueConfig)
    internal_forces: InternalForceConfig = dc.field(default_factory=InternalForceConfig)
    split: str = "least_norm"
    split_weights: list[float] = dc.field(default_factory=lambda: [1.0e4, 1.0e4, 1.0, 1.0, 1.0, 1.0])
    split_load: LoadWeighting = dc.field(default_factory=LoadWeighting)
    motion: typing.Optional[MotionConfig] = None
    monitor: MonitorConfig = dc.field(default_factory=MonitorConfig)
    static_stability_note: str = ""
    record: bool = True
