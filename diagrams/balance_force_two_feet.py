"""Scenario (a) built by hand: the balance-force controller's closed loop on two feet.

Builds the Diagram from the package's systems, as a user would (no scenario file):
plant + SceneGraph with compliant hydroelastic contacts, state estimator, F/T sensors,
`BalanceForceController`, `WholeBodyQP`, `PassivityTorqueController`, a 250 N push.
Runs it, saves the Meshcat recording and a CoM-error plot.

    python diagrams/balance_force_two_feet.py --duration 3 --out runs/diagram_bfc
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
from bfc_drake.robot import make_controller_plant
from bfc_drake.scenario import (
    BalanceForceConfig,
    ContactConfig,
    ModelErrorConfig,
    PushConfig,
    Scenario,
    WholeBodyQpConfig,
)
from bfc_drake.systems.balance_force import BalanceForceController
from bfc_drake.systems.passivity import PassivityTorqueController
from bfc_drake.systems.push import PushGenerator
from bfc_drake.systems.sensors import ForceTorqueSensors, StateEstimator
from bfc_drake.systems.whole_body_qp import WholeBodyQP


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--out", type=Path, default=Path("runs/diagram_balance_force"))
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
    bfc = builder.AddSystem(BalanceForceController(
        controller_plant, names, posture.q,
        contact_stiffness={n: g.stiffness for n, g in contacts.items()},
        contact_friction={n: 1.0 for n in names},
        model_error=ModelErrorConfig(stiffness=0.2, damping=0.1),
        config=BalanceForceConfig(),
    ))
    qp = builder.AddSystem(WholeBodyQP(controller_plant, names, posture.q, WholeBodyQpConfig()))
    torque = builder.AddSystem(PassivityTorqueController(controller_plant, names, period, 50.0))
    push = builder.AddSystem(PushGenerator(plant, setup.pushes))

    builder.Connect(plant.get_state_output_port(robot), estimator.GetInputPort("plant_state"))
    builder.Connect(plant.get_reaction_forces_output_port(), sensors.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
    builder.Connect(estimator.GetOutputPort("com_state"), bfc.GetInputPort("com_state"))
    builder.Connect(estimator.GetOutputPort("contact_states"), bfc.GetInputPort("contact_states"))
    wrenches = sensors.GetOutputPort("measured_wrenches")
    builder.Connect(wrenches, bfc.GetInputPort("measured_wrenches"))
    for system in (qp, torque):
        builder.Connect(estimator.GetOutputPort("estimated_state"), system.GetInputPort("estimated_state"))
    builder.Connect(wrenches, qp.GetInputPort("measured_wrenches"))
    builder.Connect(wrenches, torque.GetInputPort("contact_wrenches"))  # eq. (2) with measured F
    builder.Connect(bfc.GetOutputPort("desired_contact_accelerations"),
                    qp.GetInputPort("desired_contact_accelerations"))
    builder.Connect(qp.GetOutputPort("reference_acceleration"),
                    torque.GetInputPort("reference_acceleration"))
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
    com_error_plot({"BFC": {"t": log.sample_times(), "com_error": error}},
                   args.out / "com_error_x.png", setup.pushes)
    print(f"BFC build {bfc.build_time_s:.3f} s; CoM error max {1000 * np.abs(error).max():.1f} mm, "
          f"final {1000 * np.linalg.norm(error[-1]):.1f} mm; files in {args.out}")


if __name__ == "__main__":
    main()
