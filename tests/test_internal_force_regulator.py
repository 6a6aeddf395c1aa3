"""Internal-force regulation: the distribution, the LeafSystem, and the closed chain."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from bfc_drake.bfc.internal_forces import (
    InternalForceConfig,
    grasp_matrix,
    internal_projector,
    internal_wrenches,
    least_internal_distribution,
)
from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.simulate import run
from bfc_drake.math.wrenches import contact_wrench_cone
from bfc_drake.robot.humanoid import HUMANOID
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator
from bfc_drake.systems.sensors import CONTACT_STATE_SIZE

ROOT = Path(__file__).resolve().parents[1]
# Two feet in the CoM frame (as the estimator gives them), flat.
FEET = np.array([[0.0, -0.1, -0.78], [0.0, 0.1, -0.78]])
FLAT = np.array([np.eye(3), np.eye(3)])
LIMITS = [(0.7, 0.095, 0.045)] * 2  # μ (1 − 0.3), the sole shrunk by 2 cm


def _squeezed(f_y=100.0, twist=30.0):
    W = np.zeros((2, 6))
    W[:, 2] = 377.7
    W[0, 1], W[1, 1] = f_y, -f_y  # the feet pushed towards each other: internal
    W[0, 5], W[1, 5] = -twist, twist  # twisted against each other: internal
    return W.reshape(-1)


def test_projector_is_the_internal_part():
    P = internal_projector(FEET, FLAT)
    F = _squeezed()
    np.testing.assert_allclose(P @ P, P, atol=1e-12)
    np.testing.assert_allclose(grasp_matrix(FEET, FLAT) @ P, 0.0, atol=1e-12)
    np.testing.assert_allclose(P @ F, internal_wrenches(F.reshape(2, 6), FEET, FLAT)[0].reshape(-1),
                               atol=1e-12)


def test_distribution_keeps_the_net_wrench_and_drops_the_squeeze():
    F_m = _squeezed()
    F_d = least_internal_distribution(F_m, FEET, FLAT, LIMITS, 15.0)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F_d, G @ F_m, atol=1e-8)
    # No limit is active: the least internal wrench is none, F_d = (I − P) F_m.
    np.testing.assert_allclose(F_d, (np.eye(12) - internal_projector(FEET, FLAT)) @ F_m, atol=1e-8)
    assert internal_wrenches(F_d.reshape(2, 6), FEET, FLAT)[1] < 1e-6
    np.testing.assert_allclose(F_d.reshape(2, 6)[:, [1, 5]], 0.0, atol=1e-8)


def test_distribution_adds_the_least_internal_wrench_that_meets_the_limits():
    """A net yaw moment of 60 N·m with feet whose yaw capacity is small: the least-norm
    split violates a foot's friction, the distribution moves load between feet instead."""
    F_m = np.zeros(12)
    F_m[2] = 500.0
    F_m[8] = 255.4  # an uneven split of the weight: the least-norm one would even it out
    F_m[0] = 300.0  # the net horizontal force all on RF: 0.6 of its load, above 0.7·0.7
    limits = [(0.49, 0.095, 0.045)] * 2
    F_d = least_internal_distribution(F_m, FEET, FLAT, limits, 15.0)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F_d, G @ F_m, atol=1e-6)
    for i, (mu, hx, hy) in enumerate(limits):
        w = F_d[6 * i:6 * i + 6]
        assert np.all(contact_wrench_cone(mu, hx, hy)[4:] @ w <= 1e-6), w  # CoP and yaw
        assert np.hypot(w[0], w[1]) <= mu * w[2] + 1e-6, w  # inside the cone, not just the pyramid
        assert w[2] >= 15.0 - 1e-9
    unconstrained = (np.eye(12) - internal_projector(FEET, FLAT)) @ F_m
    assert not np.allclose(F_d, unconstrained, atol=1e-3)  # the limits were active


def test_distribution_is_none_when_no_split_fits():
    F_m = np.zeros(12)
    F_m[2] = F_m[8] = 377.7
    F_m[0] = F_m[6] = 400.0  # 800 N sideways on 755 N of weight, μ·(1 − margin) = 0.7
    assert least_internal_distribution(F_m, FEET, FLAT, LIMITS, 15.0) is None


def _regulator_context(config, wrenches, anchor=None):
    """The regulator on FEET, its inputs fixed; with `anchor`, a moving anchor read from its input."""
    builder = DiagramBuilder()
    reg = builder.AddSystem(InternalForceRegulator(HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3,
                                                   config, anchor=anchor, moving_anchor=anchor is not None))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    rc = reg.GetMyMutableContextFromRoot(ctx)
    states = np.zeros(2 * CONTACT_STATE_SIZE)
    for k in range(2):
        states[k * CONTACT_STATE_SIZE:k * CONTACT_STATE_SIZE + 3] = FEET[k]
        states[k * CONTACT_STATE_SIZE + 3:k * CONTACT_STATE_SIZE + 12] = np.eye(3).ravel()
    reg.GetInputPort("contact_states").FixValue(rc, states)
    reg.GetInputPort("measured_wrenches").FixValue(rc, wrenches)
    if anchor is not None:
        reg.GetInputPort("anchor_wrenches").FixValue(rc, np.asarray(anchor, float).reshape(-1))
    return diagram, ctx, reg, rc


def test_leaf_system_replaces_the_internal_part_only():
    F_m = _squeezed()
    _, _, reg, rc = _regulator_context(InternalForceConfig(mode="regulated"), F_m)
    F = reg.GetOutputPort("regulated_wrenches").Eval(rc)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F, G @ F_m, atol=1e-8)  # the net wrench: as measured
    assert internal_wrenches(F.reshape(2, 6), FEET, FLAT)[1] < 1e-6
    assert internal_wrenches(F_m.reshape(2, 6), FEET, FLAT)[1] > 100.0
    assert reg.events(rc) == []


def test_leaf_system_falls_back_to_the_least_internal_wrench():
    """No split fits the (hard) limits: the internal part is dropped (not the measured one kept)."""
    F_m = np.zeros(12)
    F_m[2] = F_m[8] = 377.7
    F_m[0], F_m[6] = 500.0, 300.0  # 800 N sideways: no split within μ·(1 − margin), and a squeeze
    _, _, reg, rc = _regulator_context(InternalForceConfig(mode="regulated", soft_limits=0.0), F_m)
    F = reg.GetOutputPort("regulated_wrenches").Eval(rc)
    np.testing.assert_allclose(F, (np.eye(12) - internal_projector(FEET, FLAT)) @ F_m, atol=1e-9)
    assert internal_wrenches(F.reshape(2, 6), FEET, FLAT)[1] < 1e-6
    assert internal_wrenches(F_m.reshape(2, 6), FEET, FLAT)[1] > 50.0
    assert reg.events(rc) and reg.events(rc)[0]["kind"] == "distribution_infeasible"
    # No reading yet (the reaction port before the first plant step): passed through.
    _, _, reg0, rc0 = _regulator_context(InternalForceConfig(mode="regulated"), np.zeros(12))
    np.testing.assert_allclose(reg0.GetOutputPort("regulated_wrenches").Eval(rc0), 0.0)


def test_integral_is_bounded_and_internal():
    """z integrates P (F_d − F_m) at k_i, clipped to the limit, and only moves the internal part."""
    from pydrake.systems.analysis import Simulator

    config = InternalForceConfig(mode="regulated", integral_gain=20.0, integral_limit=30.0)
    F_m = _squeezed(f_y=100.0, twist=0.0)
    diagram, ctx, reg, rc = _regulator_context(config, F_m)
    sim = Simulator(diagram, ctx)
    sim.AdvanceTo(0.01)  # 10 updates: |z_y| = 20·0.01·100 = 20 N
    z = rc.get_discrete_state().get_vector().value()
    assert z[1] == pytest.approx(-20.0, rel=0.02) and z[7] == pytest.approx(20.0, rel=0.02)
    sim.AdvanceTo(0.1)
    z = rc.get_discrete_state().get_vector().value()
    assert np.max(np.abs(z)) == pytest.approx(30.0)  # saturated
    F = reg.GetOutputPort("regulated_wrenches").Eval(rc)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F, G @ F_m, atol=1e-8)
    np.testing.assert_allclose(F.reshape(2, 6)[:, 1], [-30.0, 30.0], atol=1e-6)


@pytest.mark.parametrize("override, field", [
    ("internal_forces.mode=squeeze", "internal_forces.mode"),
    ("internal_forces.friction_margin=1.0", "internal_forces.friction_margin"),
    ("internal_forces.cop_margin=-0.01", "internal_forces.cop_margin"),
    ("internal_forces.integral_gain=-1", "internal_forces.integral_gain"),
    ("internal_forces.soft_limits=-1", "internal_forces.soft_limits"),
])
def test_bad_config_is_refused_by_name(override, field):
    with pytest.raises(ScenarioError, match=f"field '{field}'"):
        load_scenario(ROOT / "scenarios" / "stand_two_feet.yaml", [override])


@pytest.mark.slow
def test_closed_chain_internal_force_does_not_random_walk():
    """Two feet on stiction (a closed chain), hold stabilizer, F/T noise σ = 1 N / 0.1 N·m,
    2 s: with eq. (2)'s measured wrenches the internal force random-walks (137 N after
    2 s, 353 N after 3 s); regulated it stays at the noise level (3 N after 3 s)."""
    noise = ["duration=2", "record=false", "sensor_noise.force_std=1", "sensor_noise.torque_std=0.1"]
    path = ROOT / "scenarios" / "stand_two_feet.yaml"
    paper = run(load_scenario(path, [*noise, "internal_forces.mode=measured"]), progress=False).metrics
    regulated = run(load_scenario(path, [*noise, "internal_forces.mode=regulated"]), progress=False).metrics
    assert not paper["fell"] and not regulated["fell"]
    assert paper["internal_force_max_n"] > 100.0, paper["internal_force_max_n"]
    assert regulated["internal_force_max_n"] < 10.0, regulated["internal_force_max_n"]
    assert regulated["num_events"] == 0
    for c in regulated["contacts"].values():
        assert c["friction_ratio_max"] < 0.1


def _paper_run(name, *overrides):
    path = ROOT / "scenarios" / f"{name}.yaml"
    return run(load_scenario(path, ["record=false", "internal_forces.mode=regulated", *overrides]),
               progress=False).metrics


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["regularized", "stiction"])
def test_scenario_a_with_regulation_meets_the_issue_targets(plant):
    """The targets of the paper's BFC with the regulation, (a): friction ratio ≤ 0.35 and the
    internal force ≤ 50 N (measured 0.32/0.33 and 5 N on regularized, 0.33 and 7 N on
    stiction; without the regulation 0.54 / 681 N and 0.78 / 569 N)."""
    m = _paper_run("a_two_feet_push", f"plant.friction_model={plant}")
    assert m["completed"] and not m["fell"]
    assert m["internal_force_max_n"] <= 50.0, m["internal_force_max_n"]
    for c in m["contacts"].values():
        assert c["friction_ratio_max"] <= 0.35, m["contacts"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["b_four_table_push", "c_four_noncoplanar_push"])
def test_scenarios_b_c_with_regulation_meet_the_issue_targets(name):
    """(b) and (c) on their plant (regularized): every contact below 0.8 and slip under 1 mm
    (measured: (b) max 0.71, slip ≤ 0.27 mm; (c) max 0.78 at the panel hand, slip ≤ 0.30 mm;
    without the regulation (b) RH 0.92 and (c) LH 1.12 with 9.6 mm of slip)."""
    m = _paper_run(name)
    assert m["completed"] and not m["fell"]
    for c in m["contacts"].values():
        assert c["friction_ratio_max"] < 0.8, m["contacts"]
        assert c["slip_max_m"] < 1e-3, m["contacts"]


def _moving_anchor_regulator(wrenches, anchor):
    _, _, reg, rc = _regulator_context(InternalForceConfig(mode="regulated"), wrenches, anchor)
    return reg.GetOutputPort("regulated_wrenches").Eval(rc).reshape(2, 6)


def test_a_foot_being_unloaded_stays_regulated_down_to_half_its_anchor():
    """Issue 19 §2: the right foot's anchor at 8 N (below f_min = 15 N) while it is unloaded:
    it keeps f_z ≥ 4 N in the distribution and its squeeze is still taken out."""
    F_m = np.zeros((2, 6))
    F_m[0, 2], F_m[1, 2] = 8.0, 747.0
    F_m[0, 1], F_m[1, 1] = 6.0, -6.0  # a squeeze at 0.75 of the light foot's load
    anchor = np.zeros((2, 6))
    anchor[0, 2], anchor[1, 2] = 8.0, 747.0
    F = _moving_anchor_regulator(F_m.reshape(-1), anchor)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F.reshape(-1), G @ F_m.reshape(-1), atol=1e-8)
    assert abs(F[0, 1]) < 1e-6 and F[0, 2] >= 4.0 - 1e-9


def test_a_foot_the_anchor_does_not_load_passes_its_measured_wrench_through():
    """A lifted foot (anchor 0): its F is its reading, the other carries the rest regulated."""
    F_m = np.zeros((2, 6))
    F_m[0] = [0.3, -0.2, 0.4, 0.01, 0.0, 0.0]  # noise on a foot in the air
    F_m[1, 2] = 755.0
    F_m[1, 1] = 5.0
    anchor = np.zeros((2, 6))
    anchor[1, 2] = 755.0
    F = _moving_anchor_regulator(F_m.reshape(-1), anchor)
    np.testing.assert_allclose(F[0], F_m[0])
    np.testing.assert_allclose(F[1], F_m[1], atol=1e-8)  # one contact: nothing internal to change
