"""The closed loop (docs/composing.md), composed from a station and a controller.

    build_diagram(scenario) = add_station + add_controller + RunLogger (+ ReplayMarkers)

    station (`station.add_station`, a sub-Diagram: the simulated hardware)
      MultibodyPlant (hydroelastic, SAP) <-> SceneGraph [-> MeshcatVisualizer]
      reaction forces -> ForceTorqueSensors (seeded noise);  PushGenerator -> plant
    controller (`controller.add_controller`)
      state -> StateEstimator -> stabilizer -> WholeBodyQP -> PassivityTorqueController
        [-> ControlHold] -> the station's actuation
      measured wrenches -> stabilizer, QP, torque layer (or InternalForceRegulator)
    logger: RunLogger at the control period; with a Meshcat, ReplayMarkers (CoM,
      CoPs, supports, contact forces, pushes) at the recording rate

The stabilizer a controller accepts, and what it is checked for: `controller.py`
("The stabilizer contract").

`set_initial_state` puts the plant at the station's initial posture, at rest.
"""

import dataclasses as dc

import numpy as np
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, System

from bfc_drake.config.schema import Scenario
from bfc_drake.loop.controller import Controller, add_controller
from bfc_drake.loop.station import Station, add_station
from bfc_drake.math import compiled_kernels
from bfc_drake.plant.contacts import Contact
from bfc_drake.systems.actuation_hold import ControlHold
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator
from bfc_drake.systems.logger import RunLogger
from bfc_drake.systems.motion_reference_source import MotionReferenceSource
from bfc_drake.systems.passivity import PassivityTorqueController
from bfc_drake.systems.push import PushGenerator
from bfc_drake.systems.replay_markers import ReplayMarkers
from bfc_drake.systems.sensors import ForceTorqueSensors, StateEstimator
from bfc_drake.systems.whole_body_qp import WholeBodyQP


@dc.dataclass
class DiagramHandles:
    """Named parts of the built closed loop (`build_diagram`)."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    controller_plant: MultibodyPlant
    robot: ModelInstanceIndex
    contact_names: list[str]
    contacts: dict[str, Contact]  # the station's
    q0: np.ndarray
    estimator: StateEstimator
    sensors: ForceTorqueSensors
    stabilizer: System
    qp: WholeBodyQP
    torque: PassivityTorqueController
    push: PushGenerator
    logger: RunLogger
    meshcat: Meshcat | None = None
    markers: ReplayMarkers | None = None  # with a meshcat
    info: dict = dc.field(default_factory=dict)
    regulator: InternalForceRegulator | None = None  # with internal_forces.mode: regulated
    hold: ControlHold | None = None  # when the control period is longer than the time step
    station: Station | None = None
    controller: Controller | None = None
    reference: MotionReferenceSource | None = None  # with a `motion:` block

    def com_reference(self, t: float, root_context=None) -> np.ndarray:
        """The CoM reference at time t (world): the moving reference's p(t), else the initial CoM.
        A reference that waits for touch-downs runs on its own time τ: pass the diagram's
        `root_context` (the reference's output there)."""
        if self.reference is not None:
            if self.reference.waits_for_touch_down and root_context is not None:
                return self.reference.GetOutputPort("reference_com").Eval(
                    self.reference.GetMyContextFromRoot(root_context))
            return self.reference.table.com_at(t)
        return np.asarray(self.info["initial_com"], float)


def add_logger(builder: DiagramBuilder, station: Station, controller: Controller,
               period: float) -> RunLogger:
    """The `RunLogger` of a closed loop (log.npz's series), connected."""
    est = controller.estimator
    logged = {
        "plant_state": station.state_output,
        "com_state": est.GetOutputPort("com_state"),
        "contact_states": est.GetOutputPort("contact_states"),
        "true_wrenches": station.true_wrenches,
        "measured_wrenches": station.measured_wrenches,
        "desired_contact_accelerations": controller.stabilizer.GetOutputPort("desired_contact_accelerations"),
        "actuation": controller.actuation,
        "reference_velocity_error": controller.torque.GetOutputPort("reference_velocity_error"),
        "push_force": station.push_total_force,
    }
    if controller.contact_force_mode:
        logged["qp_wrenches"] = controller.qp.GetOutputPort("contact_wrenches")
    if controller.regulator is not None:
        logged["regulated_wrenches"] = controller.regulator.GetOutputPort("regulated_wrenches")
    if controller.reference is not None:
        for name in ("reference_com", "static_normal_forces", "active_contacts", "reference_time"):
            logged[name] = controller.reference.GetOutputPort(name)
    logged.update(controller.stabilizer_logs())
    logger = builder.AddNamedSystem("logger", RunLogger({k: p.size() for k, p in logged.items()}, period))
    for name, port in logged.items():
        builder.Connect(port, logger.GetInputPort(name))
    return logger


def add_replay_markers(builder: DiagramBuilder, scenario: Scenario, meshcat: Meshcat, station: Station,
                       controller: Controller) -> ReplayMarkers:
    """The `ReplayMarkers` of a closed loop, connected: estimated CoM, measured wrenches, and a
    moving reference's CoM and path (with a `motion:` block)."""
    events = controller.reference is not None and controller.reference.table.reference.schedule is not None
    markers = builder.AddNamedSystem("replay_markers", ReplayMarkers(
        meshcat, station.plant, station.robot_spec.specs(station.contacts),
        supports={n: c.X_WC for n, c in station.contacts.items()},
        friction={n: c.friction for n, c in station.contacts.items()},
        com_reference=station.posture.com, push_bodies=[p.body for p in scenario.pushes],
        reference_path=(None if controller.reference is None
                        else controller.reference.table.column("p_com")[::10]),
        contact_events=events,
    ))
    if controller.reference is not None:
        builder.Connect(controller.reference.GetOutputPort("reference_com"),
                        markers.GetInputPort("reference_com"))
    if events:
        builder.Connect(controller.reference.GetOutputPort("active_contacts"),
                        markers.GetInputPort("active_contacts"))
    builder.Connect(controller.estimator.GetOutputPort("com_state"), markers.GetInputPort("com_state"))
    builder.Connect(station.measured_wrenches, markers.GetInputPort("wrenches"))
    builder.Connect(station.body_poses, markers.GetInputPort("body_poses"))
    builder.Connect(station.push_forces, markers.GetInputPort("push_forces"))
    return markers


def build_diagram(scenario: Scenario, meshcat: Meshcat | None = None,
                  camera: str = "three_quarter", stabilizer: System | None = None) -> DiagramHandles:
    """The closed loop of `scenario`: station, controller, logger (module docstring).

    With a `meshcat`: the robot and the environment (the station's
    `MeshcatVisualizer`), the controller's markers (`ReplayMarkers`: CoM, CoPs,
    supports, contact forces, pushes), both published at the recording rate, and a
    camera pose (`camera`: `three_quarter`, `side` or `front`,
    `replay_markers.camera_pose`). `stabilizer`: see `add_controller`.

    Raises `ScenarioError` before any work for a scenario a file would be refused for
    (`config.api_checks.validate_scenario`, which `add_station` runs first thing).
    """
    builder = DiagramBuilder()
    station = add_station(builder, scenario, meshcat, camera=camera)
    controller = add_controller(builder, station, scenario, stabilizer)
    logger = add_logger(builder, station, controller, scenario.control_period)
    markers = None
    if meshcat is not None:
        markers = add_replay_markers(builder, scenario, meshcat, station, controller)
    diagram = builder.Build()
    diagram.set_name("bfc_drake_closed_loop")
    compiled_kernels.warm_up()  # the kernels' loading is part of the build, not of the first tick
    contacts = station.contacts
    info = {
        "initial_com": station.posture.com.tolist(),
        "ik_contact_errors": station.posture.contact_errors,
        "contact_stiffness": {n: g.stiffness.as_dict() for n, g in contacts.items()},
        "hydroelastic": {n: dc.asdict(g.params) for n, g in contacts.items()},
    }
    return DiagramHandles(
        diagram=diagram, plant=station.plant, scene_graph=station.scene_graph,
        controller_plant=controller.controller_plant, robot=station.robot,
        contact_names=list(contacts), contacts=contacts, q0=station.q0,
        estimator=controller.estimator, sensors=station.sensors, stabilizer=controller.stabilizer,
        qp=controller.qp, torque=controller.torque, push=station.push, logger=logger,
        meshcat=meshcat, markers=markers, info=info, regulator=controller.regulator,
        hold=controller.hold, station=station, controller=controller, reference=controller.reference,
    )


def set_initial_state(station, root_context) -> None:
    """The plant starts at the IK posture, at rest. `station`: a `Station` or anything
    with its `plant`, `robot` and `q0` (`DiagramHandles`)."""
    plant_context = station.plant.GetMyMutableContextFromRoot(root_context)
    station.plant.SetPositions(plant_context, station.robot, station.q0)
    station.plant.SetVelocities(plant_context, station.robot,
                                np.zeros(station.plant.num_velocities(station.robot)))
