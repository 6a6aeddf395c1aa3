#!/usr/bin/env python3
"""Stand on two feet under the hold stabilizer: the closed loop, built by hand.

No scenario file: the contacts come from `Scenario()`'s defaults (both feet on the
floor, Table I (a) stiffness 3e4 N/m and damping 1e3 N·s/m, corner patches), and
every system of the loop is created and wired here, as `bfc_drake.diagram.
build_diagram` does for a scenario:

    MultibodyPlant (SAP, hydroelastic) <-> SceneGraph [-> Meshcat]
      state -> StateEstimator -> HoldStabilizer -> WholeBodyQP -> PassivityTorqueController
      reaction forces -> ForceTorqueSensors (measured wrenches) -^-----------^     |
      PushGenerator -> applied spatial forces                  actuation <---------+

    python diagrams/hold_two_feet.py [--duration 1.0] [--push 60] [--html out.html]

Prints the CoM error; exits 1 if the robot fell (CoM below 0.45 m).
"""

import argparse
import sys

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from bfc_drake.environment import (
    add_contacts,
    add_supports,
    apply_collision_filters,
    scene_graph_config,
)
from bfc_drake.robot import add_robot, contact_pose_target, make_controller_plant, solve_initial_posture
from bfc_drake.scenario import PushConfig, Scenario, WholeBodyQpConfig
from bfc_drake.systems.hold import HoldStabilizer
from bfc_drake.systems.passivity import PassivityTorqueController
from bfc_drake.systems.push import PushGenerator
from bfc_drake.systems.sensors import ForceTorqueSensors, StateEstimator
from bfc_drake.systems.whole_body_qp import WholeBodyQP

TIME_STEP = 1e-3  # plant and controller period (s)
COM_TARGET = np.array([0.02, 0.0, 0.78])
COM_HEIGHT_MIN = 0.45


def build(push_force: float = 0.0, meshcat=None):
    """The plant, the controller stack and their connections; returns (diagram, parts)."""
    # The environment's description: two feet on the floor (Scenario() defaults).
    scenario = Scenario(time_step=TIME_STEP, control_period=TIME_STEP)
    names = [c.name for c in scenario.contacts]

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=TIME_STEP,
            contact_model="hydroelastic_with_fallback",
            discrete_contact_approximation="sap",
            contact_surface_representation="polygon",
        ),
        scene_graph_config(),
        builder,
    )
    plant.set_name("plant")
    robot = add_robot(plant)
    add_supports(plant, scenario)  # the visible floor
    contacts = add_contacts(plant, scenario)  # rigid sole patches + one half space per foot
    plant.Finalize()
    apply_collision_filters(plant, scene_graph, robot, contacts)

    # The controller's own model, and an initial posture with each foot pressed by
    # its share of the weight (the CoM is above the middle of the feet).
    controller_plant = make_controller_plant()
    mass = controller_plant.CalcTotalMass(controller_plant.CreateDefaultContext())
    targets = {}
    for c in scenario.contacts:
        X = contact_pose_target(c.position, c.rpy_deg)
        depth = 0.5 * mass * 9.81 / c.stiffness
        targets[c.name] = RigidTransform(X.rotation(), X.translation() - depth * X.rotation().col(2))
    posture = solve_initial_posture(controller_plant, targets, COM_TARGET)

    estimator = builder.AddNamedSystem("state_estimator", StateEstimator(controller_plant, names))
    sensors = builder.AddNamedSystem("ft_sensors", ForceTorqueSensors(plant, names, TIME_STEP))
    stabilizer = builder.AddNamedSystem(
        "stabilizer", HoldStabilizer(len(names), kp=400.0, kd=40.0, kp_rot=400.0, kd_rot=40.0)
    )
    qp = builder.AddNamedSystem(
        "whole_body_qp", WholeBodyQP(controller_plant, names, posture.q, WholeBodyQpConfig())
    )
    torque = builder.AddNamedSystem(
        "passivity_torque",
        PassivityTorqueController(controller_plant, names, TIME_STEP, passivity_lambda=50.0),
    )
    pushes = [PushConfig(body="pelvis", force=[push_force, 0.0, 0.0], start=0.2, duration=0.1)]
    push = builder.AddNamedSystem("push", PushGenerator(plant, pushes if push_force else []))

    builder.Connect(plant.get_state_output_port(robot), estimator.GetInputPort("plant_state"))
    builder.Connect(plant.get_reaction_forces_output_port(), sensors.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
    builder.Connect(estimator.GetOutputPort("contact_states"), stabilizer.GetInputPort("contact_states"))
    for system in (qp, torque):
        builder.Connect(estimator.GetOutputPort("estimated_state"), system.GetInputPort("estimated_state"))
    # Both the QP's base rows (design.md point 5) and the torques' Jᵀ F use the measured wrenches.
    builder.Connect(sensors.GetOutputPort("measured_wrenches"), qp.GetInputPort("measured_wrenches"))
    builder.Connect(sensors.GetOutputPort("measured_wrenches"), torque.GetInputPort("contact_wrenches"))
    builder.Connect(stabilizer.GetOutputPort("desired_contact_accelerations"),
                    qp.GetInputPort("desired_contact_accelerations"))
    builder.Connect(qp.GetOutputPort("reference_acceleration"),
                    torque.GetInputPort("reference_acceleration"))
    builder.Connect(torque.GetOutputPort("actuation"), plant.get_actuation_input_port(robot))
    builder.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    com_log = LogVectorOutput(estimator.GetOutputPort("com_state"), builder, TIME_STEP)

    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 32))
    diagram = builder.Build()
    diagram.set_name("hold_two_feet")
    parts = dict(plant=plant, robot=robot, estimator=estimator, com_log=com_log, posture=posture)
    return diagram, parts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated time (s)")
    parser.add_argument("--push", type=float, default=0.0,
                        help="push on the pelvis along x at 0.2 s for 0.1 s (N)")
    parser.add_argument("--html", default=None, help="write a Meshcat recording to this file")
    args = parser.parse_args(argv)

    meshcat = Meshcat(MeshcatParams(host="localhost", port=0)) if args.html else None
    diagram, parts = build(args.push, meshcat)
    plant, robot, estimator = parts["plant"], parts["robot"], parts["estimator"]

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, robot, parts["posture"].q)
    plant.SetVelocities(plant_context, robot, np.zeros(plant.num_velocities(robot)))

    def monitor(root_context):
        com = estimator.GetOutputPort("com_state").Eval(estimator.GetMyContextFromRoot(root_context))
        if com[2] < COM_HEIGHT_MIN:
            return EventStatus.ReachedTermination(None, "CoM too low")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=32.0)
    simulator.AdvanceTo(args.duration)
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        with open(args.html, "w") as f:
            f.write(meshcat.StaticHtml())

    log = parts["com_log"].FindLog(context)
    com = log.data()[:3].T
    error = np.linalg.norm(com - parts["posture"].com, axis=1)
    t_end = context.get_time()
    fell = t_end < args.duration - 1e-9
    print(f"hold_two_feet: {'FELL at' if fell else 'stood'} {t_end:.2f} s, "
          f"CoM error max {1000 * error.max():.1f} mm, final {1000 * error[-1]:.1f} mm")
    return 1 if fell else 0


if __name__ == "__main__":
    sys.exit(main())
