"""The controller stack of a closed loop, wired to a station (`station.add_station`).

    add_controller(builder, station, scenario, stabilizer=None)
      state -> StateEstimator -> stabilizer -> WholeBodyQP -> PassivityTorqueController
        [-> ControlHold] -> the station's actuation
      measured wrenches -> stabilizer, QP, torque layer (or InternalForceRegulator)

`make_stabilizer` builds the scenario's stabilizer: hold, balance-force (constrained
or not) or feet damping.

The stabilizer contract
-----------------------
`add_controller` accepts any System as the stabilizer (the scenario's one,
`make_stabilizer`, by default) that keeps this contract (docs/composing.md); n is the
number of contacts, in the scenario's order:

Inputs, connected by name, each optional (`SOURCES`):
    contact_states      18n  per contact p_rel, R_rel (row-major), v_rel, ω_rel: its
                             pose and velocity in the CoM frame (origin at the CoM,
                             axes of the estimated base; plant/kinematics.py, eq. 6)
    com_state           18   p_com, v_com (world), R_WB (row-major), ω_WB (world),
                             of the estimated state
    estimated_state     nx   the robot state (q, v) with the estimator's base bias
    measured_wrenches   6n   per contact (f, τ) applied by the environment on the
                             robot at the contact frame, in the contact frame (F/T)
Outputs:
    desired_contact_accelerations  6n  per contact (p̈_rel, ω̇_rel), CoM frame: the
                             QP's task (eq. 23); required
    desired_com_acceleration 3   world; required in the contact-force (baseline) mode
    desired_wrenches       6n  per contact, contact frame; the same
    log_<name>             any vector; logged at the control period as
                             `stabilizer_log_<name>` in log.npz
Other outputs are left unconnected. A port that breaks the contract raises a
ValueError (an unknown input name, a wrong size, a missing output) or a TypeError
(an abstract-valued port) naming it, before the diagram is built.
"""

import dataclasses as dc

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, OutputPort, PortDataType, System

from bfc_drake.bfc.friction_split import min_friction_wrenches
from bfc_drake.config.api_checks import validate_scenario
from bfc_drake.config.motion import MotionConfig
from bfc_drake.config.schema import (
    BalanceForceConfig,
    ConstrainedBalanceForceConfig,
    FeetDampingConfig,
    HoldConfig,
    HorizonBalanceForceConfig,
    Scenario,
)
from bfc_drake.loop.station import Station
from bfc_drake.plant.contacts import Contact
from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.systems.actuation_hold import ControlHold
from bfc_drake.systems.balance_force import BalanceForceController, single_rigid_body
from bfc_drake.systems.constrained_balance_force import ConstrainedBalanceForceController
from bfc_drake.systems.feet_damping import FeetDampingStabilizer
from bfc_drake.systems.hold_stabilizer import HoldStabilizer
from bfc_drake.systems.horizon_balance_force import HorizonBalanceForceController
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator
from bfc_drake.systems.motion_reference_source import MotionReferenceSource
from bfc_drake.systems.passivity import PassivityTorqueController
from bfc_drake.systems.sensors import COM_STATE_SIZE, CONTACT_STATE_SIZE, StateEstimator
from bfc_drake.systems.touch_down_detector import TouchDownDetector, TouchDownThresholds
from bfc_drake.systems.tracking_balance_force import (
    REFERENCE_INPUTS,
    TrackingBalanceForceController,
    reference_input_sizes,
)
from bfc_drake.systems.tracking_horizon_balance_force import TrackingHorizonBalanceForceController
from bfc_drake.systems.whole_body_qp import WholeBodyQP

SOURCES = ("contact_states", "com_state", "estimated_state", "measured_wrenches")
LOG_PREFIX = "log_"


def make_stabilizer(scenario: Scenario, controller_plant, q0, contacts: dict[str, Contact]):
    """The scenario's stabilizer: hold, balance-force (constrained or not, or along the
    scenario's `motion`: `TrackingBalanceForceController`, and the MPC's
    `TrackingHorizonBalanceForceController`) or feet damping.

    `contacts`: the station's records (`Station.contacts`); each stabilizer's
    arguments (names, stiffness, friction, CoP box) are built from them, its contacts'
    specs and base body from the scenario's robot (`Scenario.robot`), whose model
    `controller_plant` holds.
    """
    st = scenario.stabilizer
    names = list(contacts)
    robot = scenario.robot.load()
    specs, base = robot.specs(names), robot.base_body
    if isinstance(st, HoldConfig):
        return HoldStabilizer(len(names), st.kp, st.kd, st.kp_rot, st.kd_rot)
    stiffness = {n: c.stiffness for n, c in contacts.items()}
    friction = {n: c.friction for n, c in contacts.items()}
    # The scenario's one split (x*, the preload, the regulator), with the regulator's limits.
    split = dict(split=scenario.split, split_cop_margin=scenario.internal_forces.split_region_margin,
                 split_min_normal_force=scenario.internal_forces.min_normal_force,
                 split_load=scenario.split_load)
    if isinstance(st, (BalanceForceConfig, HorizonBalanceForceConfig)) and scenario.motion is not None:
        from bfc_drake.config.motion import contact_schedule  # noqa: PLC0415

        tracking = dict(
            path=tracking_path(scenario.motion, controller_plant, q0, contacts, base,
                               scenario.estimation.base_rpy_bias_deg),
            gain_fraction_step=scenario.motion.gain_fraction_step, table_step=scenario.motion.table_step,
            base_rpy_bias_deg=scenario.estimation.base_rpy_bias_deg, split_weights=scenario.split_weights,
            schedule=contact_schedule(scenario.motion, names),
            free_contact_frequency=scenario.motion.free_contact_frequency,
            gain_time_step=scenario.motion.gain_time_step,
            **split,
        )
        if isinstance(st, HorizonBalanceForceConfig):
            return TrackingHorizonBalanceForceController(
                controller_plant, specs, base, q0, contact_stiffness=stiffness, contact_friction=friction,
                model_error=scenario.model_error, config=st, control_period=scenario.control_period,
                **tracking)
        return TrackingBalanceForceController(
            controller_plant, specs, base, q0, contact_stiffness=stiffness, contact_friction=friction,
            model_error=scenario.model_error, config=st, **tracking)
    if isinstance(st, BalanceForceConfig):
        return BalanceForceController(
            controller_plant, specs, base, q0, contact_stiffness=stiffness, contact_friction=friction,
            model_error=scenario.model_error, config=st,
            base_rpy_bias_deg=scenario.estimation.base_rpy_bias_deg, split_weights=scenario.split_weights,
            **split,
        )
    if isinstance(st, HorizonBalanceForceConfig):
        return HorizonBalanceForceController(
            controller_plant, specs, base, q0, contact_stiffness=stiffness, contact_friction=friction,
            model_error=scenario.model_error, config=st, control_period=scenario.control_period,
            base_rpy_bias_deg=scenario.estimation.base_rpy_bias_deg, split_weights=scenario.split_weights,
            **split,
        )
    if isinstance(st, ConstrainedBalanceForceConfig):
        return ConstrainedBalanceForceController(
            controller_plant, specs, base, q0, contact_stiffness=stiffness, contact_friction=friction,
            model_error=scenario.model_error, config=st, control_period=scenario.control_period,
            base_rpy_bias_deg=scenario.estimation.base_rpy_bias_deg, **split,
        )
    if isinstance(st, FeetDampingConfig):
        mass, _, p_com, _, _ = single_rigid_body(controller_plant, q0, base)
        limits = {n: c.limits for n, c in contacts.items()}
        # (k_z, c_z, k_pitch, c_pitch) of each contact, for its ZMP lag
        normal_pitch = {n: (k.linear_stiffness[2], k.linear_damping[2], k.angular_stiffness[1],
                            k.angular_damping[1]) for n, k in stiffness.items()}
        return FeetDampingStabilizer(names, mass, p_com, limits, st, scenario.control_period,
                                     contact_kinds={c.name: c.kind for c in specs},
                                     contact_stiffness=normal_pitch)
    raise TypeError(f"unsupported stabilizer {type(st).__name__}")


def tracking_path(motion: MotionConfig, controller_plant, q0, contacts: dict[str, Contact], base_body: str,
                  base_rpy_bias_deg=(0.0, 0.0, 0.0)):
    """The CoM path of `motion` from the CoM the controller designs at (its initial
    posture, with the estimator's bias), toward the contacts' frames at that posture;
    `base_body`: the robot's floating base."""
    from bfc_drake.config.motion import motion_path  # noqa: PLC0415
    from bfc_drake.systems.sensors import biased_positions  # noqa: PLC0415

    q = biased_positions(controller_plant, q0, base_rpy_bias_deg, base_body)
    _, _, p_com, _, ctx = single_rigid_body(controller_plant, q, base_body)
    positions = {n: controller_plant.GetFrameByName(c.frame).CalcPoseInWorld(ctx).translation()
                 for n, c in contacts.items()}
    return motion_path(motion, p_com, positions)


def split_anchor(scenario: Scenario, stabilizer, controller_plant, q0, contacts: dict[str, Contact],
                 base_body: str):
    """The internal-force regulator's anchor: None with `split: least_norm` (the least
    internal wrench); with `min_friction`, the static min_friction split (n, 6): the
    stabilizer's own x* wrenches where it has them (`gains.wrenches_local`, the BFC's),
    else `friction_split.min_friction_wrenches` at the initial posture (`base_body`: the
    robot's floating base)."""
    if scenario.split != "min_friction":
        return None
    gains = getattr(stabilizer, "gains", None)
    if gains is not None and getattr(gains, "wrenches_local", None) is not None:
        return np.asarray(gains.wrenches_local, float)
    mass, _, p_com, _, ctx = single_rigid_body(controller_plant, q0, base_body)
    poses = [controller_plant.GetFrameByName(c.frame).CalcPoseInWorld(ctx) for c in contacts.values()]
    fc = scenario.internal_forces
    return min_friction_wrenches(
        mass, p_com, [X.translation() for X in poses], [X.rotation().matrix() for X in poses],
        [c.friction for c in contacts.values()], [c.half_size for c in contacts.values()],
        cop_margin=fc.split_region_margin, min_normal_force=fc.min_normal_force)


def stabilizer_outputs(num_contacts: int, contact_force_mode: bool) -> dict[str, int]:
    """The outputs a stabilizer must have (module docstring), with their sizes."""
    out = {"desired_contact_accelerations": 6 * num_contacts}
    if contact_force_mode:
        out.update(desired_com_acceleration=3, desired_wrenches=6 * num_contacts)
    return out


def check_stabilizer(stabilizer, source_sizes: dict[str, int], required: dict[str, int]) -> None:
    """Raise if `stabilizer` breaks the contract (module docstring).

    `source_sizes`: {input name: size} it may read; `required`: {output: size}.
    """
    if not isinstance(stabilizer, System):
        raise TypeError(f"stabilizer: a pydrake System expected, not {type(stabilizer).__name__}")
    label = f"stabilizer {type(stabilizer).__name__}"
    for i in range(stabilizer.num_input_ports()):
        port = stabilizer.get_input_port(i)
        name = port.get_name()
        if name not in source_sizes:
            raise ValueError(f"{label}: input port '{name}' is none of the sources "
                             f"({', '.join(source_sizes)})")
        _check_size(label, "input", port, source_sizes[name])
    for name, size in required.items():
        if not stabilizer.HasOutputPort(name):
            raise ValueError(f"{label}: output port '{name}' ({size}) is missing")
        _check_size(label, "output", stabilizer.GetOutputPort(name), size)
    for name in log_outputs(stabilizer):
        _check_size(label, "output", stabilizer.GetOutputPort(name), None)


def _check_size(label, kind, port, size) -> None:
    if port.get_data_type() != PortDataType.kVectorValued:
        raise TypeError(f"{label}: {kind} port '{port.get_name()}' must be vector-valued")
    if size is not None and port.size() != size:
        raise ValueError(f"{label}: {kind} port '{port.get_name()}' has size {port.size()}, "
                         f"expected {size}")


def log_outputs(system) -> list[str]:
    """Output ports a stabilizer offers for logging (`log_*`, e.g. the BFC's y^Δ)."""
    return [
        system.get_output_port(i).get_name()
        for i in range(system.num_output_ports())
        if system.get_output_port(i).get_name().startswith(LOG_PREFIX)
    ]


def check_station_free(builder: DiagramBuilder, station: Station) -> None:
    """Raise `ValueError` unless `station` is a system of `builder` with its `actuation`
    input not yet connected: otherwise Drake would refuse the wiring only halfway through
    adding a controller (a second one on the same station ends the process from
    `ThrowIfInputAlreadyWired`, as a `SystemExit`)."""
    if not any(system is station.diagram for system in builder.GetSystems()):
        raise ValueError(f"station '{station.diagram.get_name()}' is not in this builder: add the "
                         "controller to the builder the station was added to (`add_station`)")
    if builder.IsConnectedOrExported(station.actuation_input):
        raise ValueError(f"station '{station.diagram.get_name()}': its 'actuation' input already has a "
                         "controller (or another source) connected; add_controller wires one controller "
                         "per station")


@dc.dataclass
class Controller:
    """Handles of the controller `add_controller` added (systems in the outer builder)."""

    controller_plant: MultibodyPlant
    estimator: StateEstimator
    stabilizer: System
    qp: WholeBodyQP
    torque: PassivityTorqueController
    contact_force_mode: bool
    regulator: InternalForceRegulator | None = None  # internal_forces.mode: regulated
    hold: ControlHold | None = None  # when the control period is longer than the time step
    reference: MotionReferenceSource | None = None  # with a `motion:` block
    touch_down: TouchDownDetector | None = None  # with contact additions in the motion

    @property
    def actuation(self) -> OutputPort:
        """The torque layer's actuation (before the hold), as logged."""
        return self.torque.GetOutputPort("actuation")

    def stabilizer_logs(self) -> dict[str, OutputPort]:
        """{`stabilizer_log_<name>`: port} of the stabilizer's `log_*` outputs."""
        return {f"stabilizer_{n}": self.stabilizer.GetOutputPort(n) for n in log_outputs(self.stabilizer)}


def add_controller(builder: DiagramBuilder, station: Station, scenario: Scenario,
                   stabilizer: System | None = None,
                   contact_force_mode: bool | None = None) -> Controller:
    """Add the controller stack of `scenario` and wire it to `station`:

    state estimator -> stabilizer -> (internal-force regulator) -> whole-body QP ->
    passivity torque layer -> (control hold) -> the station's actuation.

    `stabilizer`: None = the scenario's (`make_stabilizer`); else any System that
    keeps the stabilizer contract (module docstring), checked here; it is added as
    `stabilizer`. `contact_force_mode`: the QP also produces the contact wrenches the
    torque layer assumes (the feet-damping baseline); None = when the scenario's
    stabilizer is `FeetDampingConfig`. The systems' contact arguments come from the
    station's records (`Station.contacts`, in the scenario's order) and its robot
    (`Station.robot_spec`: the contacts' specs, the base body). The estimator, the QP and
    the torque layer share one `RobotKinematics` of a new controller plant of that robot,
    on the scenario's `controller_model`.

    Raises, before adding anything: `ScenarioError` for a scenario a file would be
    refused for (`config.api_checks.validate_scenario`); `ValueError` for a station that
    is not in `builder` or whose `actuation` input is already driven (a second
    controller on one station).
    """
    validate_scenario(scenario)
    contacts = station.contacts
    names = list(contacts)
    n = len(names)
    force_mode = (isinstance(scenario.stabilizer, FeetDampingConfig)
                  if contact_force_mode is None else contact_force_mode)
    robot = station.robot_spec
    specs, base = robot.specs(names), robot.base_body
    controller_plant = robot.make_controller_plant()
    # The estimator, the QP and the torque layer share this plant's kinematics, on the
    # scenario's model (`controller_model`).
    RobotKinematics.set_backend(controller_plant, scenario.controller_model)
    q0 = station.q0
    if stabilizer is not None:
        sizes = {"contact_states": CONTACT_STATE_SIZE * n, "com_state": COM_STATE_SIZE,
                 "estimated_state": controller_plant.num_multibody_states(), "measured_wrenches": 6 * n}
        if scenario.motion is not None:
            sizes.update(reference_input_sizes(n), reference_time=1)
        check_stabilizer(stabilizer, sizes, stabilizer_outputs(n, force_mode))
    check_station_free(builder, station)

    estimator = builder.AddNamedSystem(
        "state_estimator",
        StateEstimator(controller_plant, specs, base, scenario.estimation.base_rpy_bias_deg),
    )
    if stabilizer is None:
        stabilizer = make_stabilizer(scenario, controller_plant, q0, contacts)
    stabilizer = builder.AddNamedSystem("stabilizer", stabilizer)
    reference = None
    if scenario.motion is not None:
        table = getattr(stabilizer, "table", None)
        if table is None:
            raise ValueError(f"a scenario with a motion needs a stabilizer that tracks it (its `table`: "
                             f"TrackingBalanceForceController), not {type(stabilizer).__name__}")
        reference = builder.AddNamedSystem("motion_reference", MotionReferenceSource(
            table, scenario.control_period, scenario.motion.touch_down.timeout, names))
    limits = [c.limits for c in contacts.values()]
    qp = builder.AddNamedSystem(
        "whole_body_qp",
        WholeBodyQP(controller_plant, specs, base, q0, scenario.qp, contact_force_mode=force_mode,
                    contact_limits=limits),
    )
    torque = builder.AddNamedSystem(
        "passivity_torque",
        PassivityTorqueController(
            controller_plant, specs, base, scenario.control_period, scenario.torque.passivity_lambda,
            scenario.torque.use_measured_wrenches, scenario.torque.reset_base_reference,
            scenario.torque.reference_leak, hinge_friction=_hinge_friction(scenario, limits),
        ),
    )

    builder.Connect(station.state_output, estimator.get_input_port(0))
    measured = station.measured_wrenches
    sources = {
        "contact_states": estimator.GetOutputPort("contact_states"),
        "com_state": estimator.GetOutputPort("com_state"),
        "estimated_state": estimator.GetOutputPort("estimated_state"),
        "measured_wrenches": measured,
    }
    touch_down = None
    if reference is not None:
        # reference_time: the MPC's horizon reads the reference ahead of it.
        for name in (*REFERENCE_INPUTS, "reference_time"):
            sources[name] = reference.GetOutputPort(name)
        if reference.waits_for_touch_down:
            touch_down = add_touch_down_detector(builder, scenario, contacts, estimator, measured, reference)
    for i in range(stabilizer.num_input_ports()):
        port = stabilizer.get_input_port(i)
        builder.Connect(sources[port.get_name()], port)
    for sys in (qp, torque):
        builder.Connect(estimator.GetOutputPort("estimated_state"), sys.GetInputPort("estimated_state"))
    builder.Connect(measured, qp.GetInputPort("measured_wrenches"))
    if scenario.torque.hinge_friction > 0.0:
        builder.Connect(measured, torque.GetInputPort("measured_wrenches"))
    builder.Connect(stabilizer.GetOutputPort("desired_contact_accelerations"),
                    qp.GetInputPort("desired_contact_accelerations"))
    regulator = None
    if force_mode:
        # The baseline: the QP also produces the contact wrenches the torques assume.
        builder.Connect(stabilizer.GetOutputPort("desired_com_acceleration"),
                        qp.GetInputPort("desired_com_acceleration"))
        builder.Connect(stabilizer.GetOutputPort("desired_wrenches"), qp.GetInputPort("desired_wrenches"))
        builder.Connect(qp.GetOutputPort("contact_wrenches"), torque.GetInputPort("contact_wrenches"))
    elif scenario.internal_forces.mode == "regulated":
        # Beyond the paper: eq. (2) with the measured net wrench and a distributed
        # internal wrench (InternalForceRegulator).
        # Along a motion the anchor moves, whatever the split: the reference's wrenches at t
        # (the split the reference was built with, `split_weights` included).
        moving = reference is not None
        anchor = (reference.table.at(0.0).wrenches_local if moving
                  else split_anchor(scenario, stabilizer, controller_plant, q0, contacts, base))
        regulator = builder.AddNamedSystem("internal_force_regulator", InternalForceRegulator(
            specs, {n: c.friction for n, c in contacts.items()}, scenario.control_period,
            scenario.internal_forces, anchor=anchor, moving_anchor=moving,
            load_weighting=scenario.split_load))
        if moving:
            builder.Connect(reference.GetOutputPort("reference_wrenches"),
                            regulator.GetInputPort("anchor_wrenches"))
        builder.Connect(measured, regulator.GetInputPort("measured_wrenches"))
        builder.Connect(estimator.GetOutputPort("contact_states"), regulator.GetInputPort("contact_states"))
        builder.Connect(regulator.GetOutputPort("regulated_wrenches"),
                        torque.GetInputPort("contact_wrenches"))
    else:
        builder.Connect(measured, torque.GetInputPort("contact_wrenches"))
    builder.Connect(qp.GetOutputPort("reference_acceleration"),
                    torque.GetInputPort("reference_acceleration"))
    hold = None
    if int(round(scenario.control_period / scenario.time_step)) > 1:
        # Control slower than the plant: the torques are held between ticks.
        hold = builder.AddNamedSystem("control_hold", ControlHold(
            torque.GetOutputPort("actuation").size(), scenario.control_period))
        builder.Connect(torque.GetOutputPort("actuation"), hold.GetInputPort("actuation_in"))
        builder.Connect(hold.GetOutputPort("actuation"), station.actuation_input)
    else:
        builder.Connect(torque.GetOutputPort("actuation"), station.actuation_input)
    return Controller(controller_plant=controller_plant, estimator=estimator, stabilizer=stabilizer,
                      qp=qp, torque=torque, contact_force_mode=force_mode, regulator=regulator,
                      hold=hold, reference=reference, touch_down=touch_down)


def _hinge_friction(scenario: Scenario, limits):
    """The torque layer's hinge friction limit (`PassivityTorqueController`'s
    `hinge_friction`): None when `torque.hinge_friction` is 0."""
    if scenario.torque.hinge_friction <= 0.0:
        return None
    qp = scenario.qp
    return (scenario.torque.hinge_friction, limits, qp.hinge_load_high, qp.hinge_load_low, qp.hinge_edge_low,
            qp.hinge_edge_high)


def add_touch_down_detector(builder, scenario: Scenario, contacts: dict[str, Contact], estimator, measured,
                            reference) -> TouchDownDetector:
    """The `TouchDownDetector` of a motion with contact additions, wired to the estimator, the
    F/T readings and the reference's `in_contact`/`touch_down_time` inputs. Its sites are the
    supports' undeformed surfaces under the contacts (`Contact.X_WC`, z the outward normal):
    a contact touching lightly has its frame there (loaded, it is pressed below: 12.6 mm
    under a foot's half weight on scenario (a))."""
    from bfc_drake.config.motion import initially_free_contacts  # noqa: PLC0415

    poses = [c.X_WC for c in contacts.values()]
    td = scenario.motion.touch_down
    free = initially_free_contacts(scenario.motion)
    detector = builder.AddNamedSystem("touch_down_detector", TouchDownDetector(
        list(contacts), [X.translation() for X in poses], [X.rotation().matrix()[:, 2] for X in poses],
        scenario.control_period, TouchDownThresholds(td.touch_force, td.release_force, td.height_tolerance,
                                                     td.lateral_tolerance, td.debounce),
        initially_in_contact=[name not in free for name in contacts]))
    for name in ("com_state", "contact_states"):
        builder.Connect(estimator.GetOutputPort(name), detector.GetInputPort(name))
        builder.Connect(estimator.GetOutputPort(name), reference.GetInputPort(name))
    builder.Connect(measured, detector.GetInputPort("measured_wrenches"))
    for name in ("in_contact", "touch_down_time"):
        builder.Connect(detector.GetOutputPort(name), reference.GetInputPort(name))
    return detector
