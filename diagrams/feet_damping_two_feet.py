"""The feet-damping baseline's closed loop on two feet, built by hand (paper ref. [23]).

Builds the Diagram from the package's systems, as a user would (no scenario file):
plant + SceneGraph with compliant hydroelastic contacts, state estimator, F/T sensors,
`FeetDampingStabilizer` (DCM feedback, wrench distribution, foot damping), the
contact-force mode of `WholeBodyQP` (accelerations and contact wrenches), and
`PassivityTorqueController` fed with the QP's wrenches; a 250 N push. Runs it,
saves the Meshcat recording and a CoM-error plot.

    python diagrams/feet_damping_two_feet.py --duration 3 --out runs/diagram_feet_damping
"""

import argparse
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from bfc_drake.diagram import add_plant, initial_posture
from bfc_drake.plots import com_error_plot
from bfc_drake.robot import CONTACTS, make_controller_plant
from bfc_drake.scenario import (
    ContactConfig,
    FeetDampingConfig,
    PushConfig,
    Scenario,
    WholeBodyQpConfig,
)
from bfc_drake.systems.balance_force import single_rigid_body
from bfc_drake.systems.feet_damping import FeetDampingStabilizer
from bfc_drake.systems.passivity import PassivityTorqueController
from bfc_drake.systems.push import PushGenerator
from bfc_drake.systems.sensors import ForceTorqueSensors, StateEstimator
from bfc_drake.systems.whole_body_qp import WholeBodyQP


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--out", type=Path, default=Path("runs/diagram_feet_damping"))
    parser.add_argument("--push", type=float, default=250.0, help="push along +x at t = 0.5 s (N)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # The environment: Table I (a) contacts, corner patches.
    setup = Scenario(
        contacts=[
            ContactConfig(name="RF", position=[0.02, -0.1, 0.0], stiffness=3e4, damping=1e3),
            ContactConfig(name="LF", position=[0.02, 0.1, 0.0], stiffness=3e4, damping=1e3),
        ],
        pushes=[PushConfig(body="pelvis", force=[args.push, 0, 0], start=0.5, duration=0.1)],
    )
    names = ["RF", "LF"]
    period = setup.control_period

    builder = DiagramBuilder()
    # Robot, floor, and one compliant half space per contact (see bfc_drake.environment).
    plant, scene_graph, robot, contacts = add_plant(builder, setup)

    # The controller's own plant, and the initial half-sitting posture from IK.
    controller_plant = make_controller_plant()
    posture = initial_posture(setup, controller_plant)

    estimator = builder.AddSystem(StateEstimator(controller_plant, names))
    sensors = builder.AddSystem(ForceTorqueSensors(plant, names, period, 2.0, 0.2, seed=1))
    mass, _, p_com, _, _ = single_rigid_body(controller_plant, posture.q)
    limits = {n: (*CONTACTS[n].half_size, 1.0) for n in names}
    stiffness = {n: (g.stiffness.linear_stiffness[2], g.stiffness.linear_damping[2],
                     g.stiffness.angular_stiffness[1], g.stiffness.angular_damping[1])
                 for n, g in contacts.items()}
    stabilizer = builder.AddSystem(FeetDampingStabilizer(
        names, mass, p_com, limits, FeetDampingConfig(), period, contact_stiffness=stiffness))
    qp = builder.AddSystem(WholeBodyQP(controller_plant, names, posture.q, WholeBodyQpConfig(),
                                       contact_force_mode=True, contact_limits=list(limits.values())))
    torque = builder.AddSystem(PassivityTorqueController(controller_plant, names, period, 50.0))
    push = builder.AddSystem(PushGenerator(plant, setup.pushes))

    builder.Connect(plant.get_state_output_port(robot), estimator.GetInputPort("plant_state"))
    builder.Connect(plant.get_reaction_forces_output_port(), sensors.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
    for name in ("com_state", "contact_states"):
        builder.Connect(estimator.GetOutputPort(name), stabilizer.GetInputPort(name))
    wrenches = sensors.GetOutputPort("measured_wrenches")
    builder.Connect(wrenches, stabilizer.GetInputPort("measured_wrenches"))
    builder.Connect(wrenches, qp.GetInputPort("measured_wrenches"))  # only for its fallback
    for system in (qp, torque):
        builder.Connect(estimator.GetOutputPort("estimated_state"), system.GetInputPort("estimated_state"))
    for name in ("desired_contact_accelerations", "desired_com_acceleration", "desired_wrenches"):
        builder.Connect(stabilizer.GetOutputPort(name), qp.GetInputPort(name))
    builder.Connect(qp.GetOutputPort("reference_acceleration"),
                    torque.GetInputPort("reference_acceleration"))
    # The baseline's torques assume the QP's wrenches (ref. [21]), not the measured ones.
    builder.Connect(qp.GetOutputPort("contact_wrenches"), torque.GetInputPort("contact_wrenches"))
    builder.Connect(torque.GetOutputPort("actuation"), plant.get_actuation_input_port(robot))
    builder.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    com_log = LogVectorOutput(estimator.GetOutputPort("com_state"), builder, period)

    meshcat = Meshcat(MeshcatParams(port=0, show_stats_plot=False))
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams())
    ContactVisualizer.AddToBuilder(builder, plant, meshcat, ContactVisualizerParams(newtons_per_meter=1000))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), robot, posture.q)
    meshcat.StartRecording(set_visualizations_while_recording=False)
    simulator.AdvanceTo(args.duration)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    (args.out / "recording.html").write_text(meshcat.StaticHtml())

    log = com_log.FindLog(context)
    com = log.data()[:3].T
    error = com - posture.com
    com_error_plot({"feet damping": {"t": log.sample_times(), "com_error": error}},
                   args.out / "com_error_x.png", setup.pushes)
    print(f"feet damping (ω_z {stabilizer.omega_z:.2f} rad/s); "
          f"CoM error max {1000 * np.abs(error).max():.1f} mm, "
          f"final {1000 * np.linalg.norm(error[-1]):.1f} mm; files in {args.out}")


if __name__ == "__main__":
    main()
