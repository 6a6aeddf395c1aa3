"""Drake's rule: a System keeps per-run values only in its Context.

Two Simulators on one diagram, one after the other, each from a fresh
`CreateDefaultContext()`: the second run's log, events and metrics equal those of a
fresh diagram's run exactly. Per system: two contexts share no events, counters,
captured references, samples or memos (`bfc_drake.systems.event_log`).
"""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from bfc_drake.bfc.internal_forces import InternalForceConfig
from bfc_drake.config.loading import load_scenario
from bfc_drake.experiments.compare import controller_variants
from bfc_drake.loop import metrics
from bfc_drake.loop.diagram import build_diagram, set_initial_state
from bfc_drake.robot.humanoid import BASE_BODY, HUMANOID
from bfc_drake.systems.event_log import EVENT_CAP, ContextStore, SystemEventLog, run_events
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator
from bfc_drake.systems.sensors import CONTACT_STATE_SIZE

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
DURATION = 0.15
TIMINGS = ("wall_time_s", "build_time_s", "stabilizer_build_time_s", "realtime_factor")


def _scenario(case: str):
    """(a) for `case` (bfc, feet_damping, constrained, mpc), DURATION long, its push at 0.05 s."""
    name = {"constrained": "a_two_feet_push_constrained.yaml", "mpc": "a_two_feet_push_mpc.yaml"}.get(
        case, "a_two_feet_push.yaml")
    s = load_scenario(SCENARIOS / name, ["record=false", f"duration={DURATION}"])
    if case == "feet_damping":
        s = controller_variants(s, ("feet_damping",))["feet_damping"]
    s.pushes = [dc.replace(p, start=0.05, duration=0.05) for p in s.pushes]
    return s


_BUILT = {}


def _handles(case: str):
    """One diagram per case for the per-system tests (built once)."""
    if case not in _BUILT:
        _BUILT[case] = build_diagram(_scenario(case))
    return _BUILT[case]


def _simulate(h, scenario, yaw=0.0):
    """One run of the built diagram `h` in a fresh context (the robot turned by `yaw`
    rad about the vertical at the start): (log, events, metrics, context)."""
    context = h.diagram.CreateDefaultContext()
    sim = Simulator(h.diagram, context)
    set_initial_state(h, context)
    if yaw:
        plant_context = h.plant.GetMyMutableContextFromRoot(context)
        base = h.plant.GetBodyByName(BASE_BODY, h.robot)
        X = base.EvalPoseInWorld(plant_context)
        h.plant.SetFreeBodyPose(plant_context, base, RigidTransform(
            RotationMatrix.MakeZRotation(yaw) @ X.rotation(), X.translation()))
    sim.Initialize()
    sim.AdvanceTo(scenario.duration)
    assert h.logger.sample_final(h.logger.GetMyContextFromRoot(context))
    log = metrics.collect_log(h, context)
    events = run_events((h.qp, h.torque, h.stabilizer, h.regulator), context)
    m = metrics.compute_metrics(scenario, h, log, fell=False, fall_time=None, fall_reason=None,
                                completed=True, wall_time=1.0, build_time=1.0, events=events,
                                controller="test", sim_time=context.get_time(), context=context)
    m = metrics._jsonable({k: v for k, v in m.items() if k not in TIMINGS})
    return log, events, m, context


@pytest.mark.parametrize("case", ["bfc", "feet_damping", "constrained", "mpc"])
def test_a_second_simulator_on_the_same_diagram_starts_fresh(case):
    scenario = _scenario(case)
    reused = build_diagram(scenario)
    first = _simulate(reused, scenario, yaw=0.02)  # another run: another start
    second = _simulate(reused, scenario)
    fresh = _simulate(build_diagram(scenario), scenario)
    log, events, m, context = second
    assert set(log) == set(fresh[0])
    for key, value in fresh[0].items():
        np.testing.assert_array_equal(log[key], value, err_msg=key)
    assert events == fresh[1]
    assert m == fresh[2]
    assert len(log["t"]) == round(DURATION / scenario.control_period) + 1  # none of the first run's
    assert not np.array_equal(first[0]["q"], log["q"])  # the first run was another run
    if case == "constrained":
        stats = m["stabilizer_stats"]
        assert stats["ticks"] == len(log["t"])  # this run's ticks only
    if case == "mpc":  # this run's plans only, and the push made it solve some
        stats = m["stabilizer_stats"]
        assert stats["solves"] == round(DURATION / scenario.stabilizer.solve_period)
        assert stats["mpc_active"] + stats["mpc_relaxed"] > 0
    if case == "feet_damping":  # the contact-force QP's base reference: each run's own start
        qp = reused.qp
        R0 = qp.base_rotation_reference(qp.GetMyContextFromRoot(context))
        R0_first = qp.base_rotation_reference(qp.GetMyContextFromRoot(first[3]))
        np.testing.assert_allclose(R0_first, RotationMatrix.MakeZRotation(0.02).matrix() @ R0, atol=1e-12)
        assert np.abs(R0_first - R0).max() > 1e-3


# -- the event log -------------------------------------------------------------------

class _Recorder(LeafSystem):
    """Records an event in a calc that its own unrestricted update evaluates."""

    def __init__(self):
        super().__init__()
        self.log = SystemEventLog(self, "Recorder")
        self.log.record_at_build(0.0, "built", "at build")
        self.counter = ContextStore(self, "counter", [0])
        self._y = self.DeclareVectorOutputPort("y", 1, self._calc)
        self.DeclarePeriodicUnrestrictedUpdateEvent(0.1, 0.0, self._update)

    def _update(self, context, state):
        self._y.Eval(context)

    def _calc(self, context, output):
        self.log.record(context, "calc", f"t = {context.get_time():.1f}")
        self.counter.get(context)[0] += 1
        output.SetFromVector([0.0])


def test_event_log_is_per_context_and_survives_unrestricted_updates():
    system = _Recorder()
    context = system.CreateDefaultContext()
    Simulator(system, context).AdvanceTo(0.35)
    events = system.log.events(context)
    # Recorded in a calc while the update handler runs: kept (abstract state would not keep it).
    assert [e["kind"] for e in events] == ["built"] + ["calc"] * 4
    assert [e["time"] for e in events] == pytest.approx([0.0, 0.0, 0.1, 0.2, 0.3], abs=1e-12)
    assert events[1] == {"time": 0.0, "system": "Recorder", "kind": "calc", "detail": "t = 0.0"}
    assert system.counter.get(context) == [4]
    other = system.CreateDefaultContext()
    assert system.log.events(other) == events[:1] and system.counter.get(other) == [0]
    clone = context.Clone()
    system.log.record(clone, "clone", "only in the clone")
    assert len(system.log.events(clone)) == 6 and len(system.log.events(context)) == 5


def test_event_log_keeps_the_first_events_and_counts_the_rest():
    system = _Recorder()
    context = system.CreateDefaultContext()
    for k in range(EVENT_CAP + 3):
        context.SetTime(1e-3 * k)
        system.log.record(context, "calc", str(k))
    events = system.log.events(context)
    assert len(events) == EVENT_CAP and events[0]["kind"] == "built"
    assert events[-1]["detail"] == str(EVENT_CAP - 2)
    assert system.log.dropped(context) == 4 and system.log.dropped(system.CreateDefaultContext()) == 0


# -- each system, two contexts ---------------------------------------------------------

def _fix(system, context, **values):
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, np.asarray(value, float))


def _initial(h):
    """The estimator's com_state, contact_states and the plant state at the initial posture."""
    root = h.diagram.CreateDefaultContext()
    set_initial_state(h, root)
    est = h.estimator.GetMyContextFromRoot(root)
    return (h.estimator.GetOutputPort("com_state").Eval(est),
            h.estimator.GetOutputPort("contact_states").Eval(est),
            h.estimator.GetOutputPort("estimated_state").Eval(est))


def test_balance_force_controller_events_are_per_context():
    h = _handles("bfc")
    stab = h.stabilizer
    com, contacts, _ = _initial(h)
    bad, good = stab.CreateDefaultContext(), stab.CreateDefaultContext()
    bad.SetTime(0.2)
    _fix(stab, bad, com_state=np.full(18, np.nan), contact_states=contacts, measured_wrenches=np.ones(12))
    _fix(stab, good, com_state=com, contact_states=contacts, measured_wrenches=np.ones(12))
    port = stab.GetOutputPort("desired_contact_accelerations")
    np.testing.assert_array_equal(port.Eval(bad), stab.gains.u_star)
    port.Eval(good)
    assert stab.events(bad) == [{"time": 0.2, "system": "BalanceForceController", "kind": "nan_guard",
                                 "detail": "non-finite u; output u*"}]
    assert stab.events(good) == []


def test_kinematic_qp_and_torque_layer_events_are_per_context():
    h = _handles("bfc")
    _, _, x = _initial(h)
    nv = h.controller_plant.num_velocities()
    qp, torque = h.qp, h.torque
    for system, port, bad_inputs, good_inputs, kind in (
        (qp, "reference_acceleration",
         dict(estimated_state=np.full(x.size, np.nan), desired_contact_accelerations=np.zeros(12),
              measured_wrenches=np.zeros(12)),
         dict(estimated_state=x, desired_contact_accelerations=np.zeros(12), measured_wrenches=np.zeros(12)),
         "nan_guard"),
        (torque, "actuation",
         dict(estimated_state=x, reference_acceleration=np.full(nv, np.nan), contact_wrenches=np.zeros(12)),
         dict(estimated_state=x, reference_acceleration=np.zeros(nv), contact_wrenches=np.zeros(12)),
         "nan_guard"),
    ):
        bad, good = system.CreateDefaultContext(), system.CreateDefaultContext()
        _fix(system, bad, **bad_inputs)
        _fix(system, good, **good_inputs)
        system.GetOutputPort(port).Eval(bad)
        system.GetOutputPort(port).Eval(good)
        assert [e["kind"] for e in system.events(bad)] == [kind], type(system).__name__
        assert system.events(good) == [], type(system).__name__


def test_contact_force_qp_base_reference_is_each_contexts_own():
    h = _handles("feet_damping")
    qp, plant = h.qp, h.controller_plant
    _, _, x = _initial(h)
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x)
    base = plant.GetBodyByName(BASE_BODY)
    R1 = base.EvalPoseInWorld(ctx).rotation().matrix()
    X = base.EvalPoseInWorld(ctx)
    plant.SetFreeBodyPose(ctx, base, RigidTransform(RotationMatrix.MakeZRotation(0.05) @ X.rotation(),
                                                    X.translation()))
    x2 = plant.GetPositionsAndVelocities(ctx)
    R2 = base.EvalPoseInWorld(ctx).rotation().matrix()
    static = np.tile([0.0, 0.0, 0.5 * 77.0 * 9.81, 0.0, 0.0, 0.0], 2)
    contexts = []
    for state in (x, x2):
        c = qp.CreateDefaultContext()
        _fix(qp, c, estimated_state=state, desired_contact_accelerations=np.zeros(12),
             measured_wrenches=static, desired_com_acceleration=np.zeros(3), desired_wrenches=static)
        assert qp.base_rotation_reference(c) is None  # before initialization
        qp.ExecuteInitializationEvents(c)
        contexts.append(c)
    np.testing.assert_array_equal(qp.base_rotation_reference(contexts[0]), R1)
    np.testing.assert_array_equal(qp.base_rotation_reference(contexts[1]), R2)
    # The second context's base held at its own start: the same solution as the first's
    # would be with the same reference, not the first's reference.
    _fix(qp, contexts[0], estimated_state=x2)
    a_first = qp.GetOutputPort("reference_acceleration").Eval(contexts[0])
    a_second = qp.GetOutputPort("reference_acceleration").Eval(contexts[1])
    vdot, _, status = qp.solve_contact_force(x2, np.zeros(12), np.zeros(3), static, R2)
    assert status == "ok"
    np.testing.assert_array_equal(a_second, vdot)
    assert np.abs(a_first - a_second).max() > 1e-6
    assert qp.events(contexts[0]) == [] and qp.events(contexts[1]) == []


def test_feet_damping_events_and_memo_are_per_context():
    h = _handles("feet_damping")
    stab = h.stabilizer
    com, contacts, _ = _initial(h)
    shifted = com.copy()
    shifted[0] += 0.01  # the contacts' world poses move with the CoM: other initial poses
    outputs = ("desired_contact_accelerations", "desired_wrenches", "desired_com_acceleration")

    def context(com_state):
        c = stab.CreateDefaultContext()
        _fix(stab, c, com_state=com_state, contact_states=contacts, measured_wrenches=np.zeros(12))
        stab.ExecuteInitializationEvents(c)
        return c

    first, second = context(com), context(shifted)
    values = [[stab.GetOutputPort(p).Eval(c).copy() for p in outputs] for c in (first, second, first)]
    for c, v in zip((context(com), context(shifted)), values[:2], strict=True):
        for p, expected in zip(outputs, v, strict=True):
            np.testing.assert_array_equal(stab.GetOutputPort(p).Eval(c), expected)
    for a, b in zip(values[0], values[2], strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(stab.initial_poses(first)[0][0], stab.initial_poses(second)[0][0])
    bad = context(com)
    _fix(stab, bad, com_state=np.full(18, np.nan))
    stab.GetOutputPort(outputs[0]).Eval(bad)
    assert [e["kind"] for e in stab.events(bad)] == ["nan_guard"]
    assert stab.events(first) == [] and stab.events(second) == []


def test_constrained_controller_counters_and_events_are_per_context():
    h = _handles("constrained")
    stab = h.stabilizer
    xs = stab.gains.x_star.as_array()
    w = stab.gains.wrenches_local.copy()
    w[0, 2], w[0, 0] = 2.0, 1000.0  # an almost unloaded foot pushed sideways: infeasible
    port = stab.GetOutputPort("desired_contact_accelerations")
    first, second = stab.CreateDefaultContext(), stab.CreateDefaultContext()
    for c, times in ((second, (0.1, 0.2, 0.3)), (first, (0.1,))):
        for t in times:
            c.SetTime(t)  # the inputs fixed again: the solution is computed at each time
            _fix(stab, c, com_state=xs[:18], contact_states=xs[18:], measured_wrenches=w.reshape(-1))
            port.Eval(c)
    assert stab.stats(first) == {"ticks": 1, "qp_active": 0, "qp_relaxed": 0, "qp_fallbacks": 1,
                                 "nan_guards": 0}
    assert stab.stats(second)["ticks"] == 3 and stab.stats(second)["qp_fallbacks"] == 3
    assert [e["time"] for e in stab.events(first)] == [0.1]
    assert [e["time"] for e in stab.events(second)] == [0.1, 0.2, 0.3]
    assert stab.stats(stab.CreateDefaultContext())["ticks"] == 0


def test_internal_force_regulator_events_are_per_context():
    reg = InternalForceRegulator(HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3,
                                 InternalForceConfig(mode="regulated"))
    states = np.zeros(2 * CONTACT_STATE_SIZE)
    for k, y in enumerate((-0.1, 0.1)):
        states[k * CONTACT_STATE_SIZE:k * CONTACT_STATE_SIZE + 3] = [0.0, y, -0.78]
        states[k * CONTACT_STATE_SIZE + 3:k * CONTACT_STATE_SIZE + 12] = np.eye(3).ravel()
    infeasible = np.zeros(12)
    infeasible[2] = infeasible[8] = 377.7
    infeasible[0], infeasible[6] = 500.0, 300.0  # 800 N sideways: no split within the limits
    feasible = np.zeros(12)
    feasible[2] = feasible[8] = 377.7
    contexts = []
    for wrenches in (infeasible, feasible):
        c = reg.CreateDefaultContext()
        _fix(reg, c, measured_wrenches=wrenches, contact_states=states)
        reg.GetOutputPort("regulated_wrenches").Eval(c)
        contexts.append(c)
    assert [e["kind"] for e in reg.events(contexts[0])] == ["distribution_infeasible"]
    assert reg.events(contexts[1]) == []


def test_logger_samples_are_per_context():
    logger = _handles("bfc").logger
    first, second = logger.CreateDefaultContext(), logger.CreateDefaultContext()
    for k in range(logger.num_input_ports()):
        port = logger.get_input_port(k)
        port.FixValue(first, np.ones(port.size()))
        port.FixValue(second, np.ones(port.size()))
    first.SetTime(0.01)
    assert logger.sample_final(first) and not logger.sample_final(first)  # nothing twice
    np.testing.assert_array_equal(logger.times(first), [0.01])
    assert logger.times(second).size == 0
    for name in logger.names:
        assert logger.data(first, name).shape == (1, logger.GetInputPort(name).size())
        assert logger.data(second, name).shape == (0, logger.GetInputPort(name).size())
    logger.clear(first)
    assert logger.times(first).size == 0


def test_sensor_noise_memo_is_per_context():
    sensors = _handles("bfc").sensors
    first, second = sensors.CreateDefaultContext(), sensors.CreateDefaultContext()
    for context, tick in ((first, 0), (second, 1000), (first, 1), (second, 1001), (first, 2)):
        np.testing.assert_array_equal(sensors.noise(tick * 1e-3, context), sensors.noise(tick * 1e-3))
    assert np.any(sensors.noise(0.0) != 0.0)
