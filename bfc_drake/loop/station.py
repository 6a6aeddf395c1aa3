"""The station: a scenario's simulated hardware, as one sub-Diagram (cf. Drake's
examples/hardware_sim `MakeHardwareStation` and the manipulation course's station).

`add_station(builder, scenario)` adds a Diagram named `station` that holds

    MultibodyPlant `plant` (hydroelastic, discrete SAP or lagged) <-> SceneGraph `scene_graph`
      the scenario's robot (`Scenario.robot`, a `robot.record.Robot`), the visible
      supports, one compliant half space per contact
      (and, with `plant.friction_model: compliant_shear`, the shear pads)
    ForceTorqueSensors `ft_sensors`: the weld reactions as contact wrenches, seeded noise
    PushGenerator `push` -> the plant's applied spatial forces
    MeshcatVisualizer (with a Meshcat), at the recording rate

and exports what a controller reads and drives (`Station`'s port fields):

    input   actuation          robot joint torques (nu), the plant's actuation input
    output  state              robot state x = (q, v) (the plant's, no bias or noise)
            measured_wrenches  6n: F/T readings (f, τ) per contact, contact frame, with noise
            true_wrenches      6n: the same without noise
            body_poses         the plant's body poses (abstract)
            contact_results    the plant's contact results (abstract)
            query_object       the SceneGraph's QueryObject (abstract; e.g. ContactVisualizer)
            push_forces        the push's ExternallyAppliedSpatialForce list (abstract)
            push_total_force   3: the sum of the active pushes, world (N)

Nested diagrams cost nothing per step (Drake forwards the exported ports); a closed
loop built on the station is the same as one built flat (metrics equal bit for bit).

The plant is `plant.assembly.assemble_plant`'s (the plant's one assembly sequence),
the initial posture `plant.posture.initial_posture`'s.
"""

import dataclasses as dc

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from bfc_drake.config.api_checks import validate_scenario
from bfc_drake.config.schema import Scenario
from bfc_drake.plant import compliant_shear
from bfc_drake.plant.assembly import assemble_plant
from bfc_drake.plant.contacts import Contact
from bfc_drake.plant.posture import initial_posture
from bfc_drake.robot.posture import InitialPosture
from bfc_drake.robot.record import Robot
from bfc_drake.systems.push import PushGenerator
from bfc_drake.systems.replay_markers import RECORDING_FPS, camera_pose
from bfc_drake.systems.sensors import ForceTorqueSensors

STATION_NAME = "station"


@dc.dataclass
class Station:
    """Handles of the station sub-Diagram (module docstring): its systems and ports.

    The port fields are the station Diagram's exported ports: connect them in the
    outer builder. `posture` is the initial state (`diagram.set_initial_state`);
    `robot_spec` the robot (its model is `robot`, its contacts' specs those of `contacts`).
    """

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: ModelInstanceIndex
    robot_spec: Robot
    contacts: dict[str, Contact]  # one record per contact, in the scenario's order
    sensors: ForceTorqueSensors
    push: PushGenerator
    posture: InitialPosture
    actuation_input: InputPort
    state_output: OutputPort
    measured_wrenches: OutputPort
    true_wrenches: OutputPort
    body_poses: OutputPort
    contact_results: OutputPort
    query_object: OutputPort
    push_forces: OutputPort
    push_total_force: OutputPort
    meshcat: Meshcat | None = None
    visualizer: MeshcatVisualizer | None = None
    shear_pads: compliant_shear.ShearPads | None = None

    @property
    def contact_names(self) -> list[str]:
        return list(self.contacts)

    @property
    def q0(self) -> np.ndarray:
        """The robot's initial positions (IK, `initial_posture`)."""
        return self.posture.q


def add_station(builder: DiagramBuilder, scenario: Scenario, meshcat: Meshcat | None = None,
                camera: str = "three_quarter") -> Station:
    """Add the station of `scenario` (module docstring) to `builder`, as a Diagram.

    The robot is the scenario's (`Scenario.robot`, loaded from its preset). The initial
    posture is solved here (IK on a robot-only plant, `initial_posture`).
    With a `meshcat`: a `MeshcatVisualizer` (robot, supports) at the recording rate,
    and the camera set to `camera` (`three_quarter`, `side` or `front`,
    `replay_markers.camera_pose`).

    Raises, before any work: `ScenarioError` for a scenario a file would be refused for
    (`config.api_checks.validate_scenario`), naming the field; `ValueError` when
    `builder` already has a system named `station` (Drake would end the process at
    `Build`, as a `SystemExit`).
    """
    validate_scenario(scenario)
    if any(system.get_name() == STATION_NAME for system in builder.GetSystems()):
        raise ValueError(f"this builder already has a system named '{STATION_NAME}': one station per "
                         "builder (build another diagram for another scenario)")
    inner = DiagramBuilder()
    parts = assemble_plant(inner, scenario)
    plant, robot, robot_spec = parts.plant, parts.robot, parts.robot_spec
    posture = initial_posture(scenario, robot_spec.make_controller_plant())
    noise = scenario.sensor_noise
    sensors = inner.AddNamedSystem(
        "ft_sensors",
        ForceTorqueSensors(plant, robot_spec.specs(parts.contacts), scenario.control_period,
                           noise.force_std, noise.torque_std, noise.seed),
    )
    push = inner.AddNamedSystem("push", PushGenerator(plant, scenario.pushes))
    inner.Connect(plant.get_reaction_forces_output_port(), sensors.GetInputPort("reaction_forces"))
    inner.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
    inner.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            inner, parts.scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / RECORDING_FPS)
        )
        contact_points = [g.X_WC.translation() for g in parts.contacts.values()]
        meshcat.SetCameraPose(*camera_pose(camera, [posture.com, *contact_points]))
    inner.ExportInput(plant.get_actuation_input_port(robot), "actuation")
    for name, port in (
        ("state", plant.get_state_output_port(robot)),
        ("measured_wrenches", sensors.GetOutputPort("measured_wrenches")),
        ("true_wrenches", sensors.GetOutputPort("true_wrenches")),
        ("body_poses", plant.get_body_poses_output_port()),
        ("contact_results", plant.get_contact_results_output_port()),
        ("query_object", parts.scene_graph.get_query_output_port()),
        ("push_forces", push.GetOutputPort("spatial_forces")),
        ("push_total_force", push.GetOutputPort("total_force")),
    ):
        inner.ExportOutput(port, name)
    diagram = inner.Build()
    builder.AddNamedSystem(STATION_NAME, diagram)
    out = diagram.GetOutputPort
    return Station(
        diagram=diagram, plant=plant, scene_graph=parts.scene_graph, robot=robot, robot_spec=robot_spec,
        contacts=parts.contacts, sensors=sensors, push=push, posture=posture,
        actuation_input=diagram.GetInputPort("actuation"), state_output=out("state"),
        measured_wrenches=out("measured_wrenches"), true_wrenches=out("true_wrenches"),
        body_poses=out("body_poses"), contact_results=out("contact_results"),
        query_object=out("query_object"),
        push_forces=out("push_forces"), push_total_force=out("push_total_force"),
        meshcat=meshcat, visualizer=visualizer, shear_pads=parts.shear_pads,
    )
