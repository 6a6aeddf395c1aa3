#!/usr/bin/env python3
"""A stabilizer of your own on the station and the whole-body QP: a CoM PD.

`ComPdStabilizer` keeps the stabilizer contract (docs/composing.md): it
reads `contact_states` (and `com_state`, for its log) and outputs
`desired_contact_accelerations`, the QP's task. Its feedback is a PD of the CoM
over the middle of the contacts, in the CoM frame (base axes): with
s = −mean_i p_rel,i, the CoM relative to the contacts' centre,

    s̈* = k_p (s₀ − s) − k_d ṡ,    p̈_rel,i = −s̈*,    ω̇_rel,i = k_p,rot Θ(R_i,0 R_iᵀ) − k_d,rot ω_rel,i,

with s₀ and each contact's orientation R_i,0 relative to the base captured at
initialization (discrete state). Like `HoldStabilizer` it regulates the posture,
not the CoM in the world: on compliant contacts a world-frame CoM or base PD acts
through the contact springs (not collocated) and rocks the robot off its feet;
taking the compliance into account is the balance-force controller's job (paper
§IV). Its `log_com_error` output (the CoM's displacement from its start, world) is
logged by `build_diagram` as `stabilizer_log_com_error`; here a LogVectorOutput
reads it. The rest of the loop is the package's: `add_station` (plant, F/T sensors,
push, Meshcat) and `add_controller` (estimator, QP, passivity torques).

    python diagrams/custom_stabilizer.py [--duration 1.0] [--push 60] [--html out.html]

Prints the CoM error; exits 1 if the robot fell (CoM below 0.45 m) or the run
became non-finite.
"""

import argparse
import sys

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from bfc_drake import add_controller, add_station, set_initial_state
from bfc_drake.config.schema import PushConfig, Scenario
from bfc_drake.math.so3 import axis_sine
from bfc_drake.systems.sensors import (
    COM_STATE_SIZE,
    CONTACT_STATE_SIZE,
    unpack_com_state,
    unpack_contact_states,
)

COM_HEIGHT_MIN = 0.45


class ComPdStabilizer(LeafSystem):
    """PD of the CoM over the contacts' centre, and of the contacts' orientations, in
    the CoM frame (module docstring)."""

    def __init__(self, num_contacts, com_reference, kp=100.0, kd=20.0, kp_rot=400.0, kd_rot=40.0):
        super().__init__()
        self._n, self._c0 = num_contacts, np.asarray(com_reference, float)
        self._gains = (kp, kd, kp_rot, kd_rot)
        self._com_in = self.DeclareVectorInputPort("com_state", COM_STATE_SIZE)
        self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * num_contacts)
        self._ref = self.DeclareDiscreteState(3 + 9 * num_contacts)  # s₀, R_i,0 (row-major)
        self.DeclareInitializationDiscreteUpdateEvent(self._capture_reference)
        self.DeclareVectorOutputPort("desired_contact_accelerations", 6 * num_contacts, self._calc)
        self.DeclareVectorOutputPort("log_com_error", 3, self._calc_error)

    def _capture_reference(self, context, discrete_state):
        contacts = unpack_contact_states(self._contacts_in.Eval(context))
        s0 = -np.mean([p for p, _, _, _ in contacts], axis=0)
        discrete_state.set_value(self._ref, np.concatenate([s0, *(R.ravel() for _, R, _, _ in contacts)]))

    def _calc(self, context, output):
        kp, kd, kp_rot, kd_rot = self._gains
        ref = context.get_discrete_state(self._ref).value()
        contacts = unpack_contact_states(self._contacts_in.Eval(context))
        s = -np.mean([p for p, _, _, _ in contacts], axis=0)
        s_dot = -np.mean([v for _, _, v, _ in contacts], axis=0)
        s_ddot = kp * (ref[:3] - s) - kd * s_dot
        u = []
        for i, (_, R, _, w) in enumerate(contacts):
            R0 = ref[3 + 9 * i:12 + 9 * i].reshape(3, 3)
            u += [-s_ddot, kp_rot * axis_sine(R0 @ R.T) - kd_rot * w]
        output.SetFromVector(np.concatenate(u))

    def _calc_error(self, context, output):
        output.SetFromVector(unpack_com_state(self._com_in.Eval(context))[0] - self._c0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated time (s)")
    parser.add_argument("--push", type=float, default=0.0,
                        help="push on the pelvis along x at 0.2 s for 0.1 s (N)")
    parser.add_argument("--html", default=None, help="write a Meshcat recording to this file")
    args = parser.parse_args(argv)
    push = PushConfig(body="pelvis", force=[args.push, 0.0, 0.0], start=0.2, duration=0.1)
    scenario = Scenario(pushes=[push] if args.push else [])  # two feet on the floor
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0)) if args.html else None

    # The composition: the package's station and controller, this stabilizer.
    builder = DiagramBuilder()
    station = add_station(builder, scenario, meshcat)
    stabilizer = ComPdStabilizer(len(scenario.contacts), station.posture.com)
    controller = add_controller(builder, station, scenario, stabilizer)
    log = LogVectorOutput(controller.stabilizer.GetOutputPort("log_com_error"), builder,
                          scenario.control_period)
    simulator = Simulator(builder.Build())
    set_initial_state(station, simulator.get_mutable_context())
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=32.0)
    simulator.AdvanceTo(args.duration)

    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        with open(args.html, "w") as f:
            f.write(meshcat.StaticHtml())
    error = log.FindLog(simulator.get_context()).data().T  # (samples, 3): CoM − c₀
    norm = np.linalg.norm(error, axis=1)
    low = station.posture.com[2] + error[:, 2] < COM_HEIGHT_MIN
    fell = not np.all(np.isfinite(norm)) or bool(np.any(low))
    print(f"custom_stabilizer: {'FELL by' if fell else 'stood'} {simulator.get_context().get_time():.2f} s, "
          f"CoM error max {1000 * norm.max():.1f} mm, final {1000 * norm[-1]:.1f} mm")
    return 1 if fell else 0


if __name__ == "__main__":
    sys.exit(main())
