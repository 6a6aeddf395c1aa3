"""The touch-down detector (issue 19 §2): from the F/T reading and the position, not the clock."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from bfc_drake.systems.touch_down_detector import (
    TouchDownDetector,
    TouchDownThresholds,
    contact_world_positions,
)

PERIOD = 0.001
SITE = np.array([0.35, -0.2, 0.75])  # a table top, normal +z: (e)'s right hand
TH = TouchDownThresholds(touch_force=20.0, release_force=5.0, height_tolerance=0.01,
                         lateral_tolerance=0.03, debounce=0.02)


def _inputs(hand_position, fz, base_yaw=0.3):
    """com_state and contact_states that put the hand's frame at `hand_position` (world),
    the base turned by `base_yaw` (the relative position is in the base frame)."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p_com = np.array([0.02, 0.0, 0.78])
    com = np.zeros(18)
    com[0:3] = p_com
    com[6:15] = R.reshape(-1)
    contacts = np.zeros(18)
    contacts[0:3] = R.T @ (np.asarray(hand_position, float) - p_com)
    contacts[3:12] = np.eye(3).reshape(-1)
    w = np.zeros(6)
    w[2] = fz
    return com, contacts, w


def _detector(initially=False):
    return TouchDownDetector(["RH"], [SITE], [[0.0, 0.0, 1.0]], PERIOD, TH, initially_in_contact=[initially])


def _run(det, profile, until):
    """Simulate `det` with its inputs from profile(t) -> (hand position, f_z), 1 ms at a time."""
    sim = Simulator(det)
    ctx = sim.get_mutable_context()
    t = 0.0
    while t < until - 1e-12:
        com, cs, w = _inputs(*profile(t))
        det.GetInputPort("com_state").FixValue(ctx, com)
        det.GetInputPort("contact_states").FixValue(ctx, cs)
        det.GetInputPort("measured_wrenches").FixValue(ctx, w)
        t = round(t + PERIOD, 9)
        sim.AdvanceTo(t)
    return ctx


def test_world_positions_from_the_estimators_vectors():
    com, cs, _ = _inputs([0.4, -0.25, 0.76], 0.0)
    np.testing.assert_allclose(contact_world_positions(com, cs, 1), [[0.4, -0.25, 0.76]], atol=1e-12)


def test_a_sustained_load_at_the_site_touches_down_after_the_debounce():
    det = _detector()
    ctx = _run(det, lambda t: (SITE + [0.005, 0.0, 0.002], 0.0 if t < 0.1 else 60.0), 0.2)
    assert det.GetOutputPort("in_contact").Eval(ctx)[0] == 1.0
    t_touch = det.GetOutputPort("touch_down_time").Eval(ctx)[0]
    # loaded from the update at 0.101 s on; 20 ms of it: declared at the update of 0.12 s
    assert t_touch == pytest.approx(0.12, abs=1.5e-3)
    (event,) = det.events(ctx)
    assert event["kind"] == "touch_down" and event["time"] == pytest.approx(t_touch)
    assert "RH: F/T f_z = 60.0 N" in event["detail"] and "+2.0 mm from its site" in event["detail"]


def test_the_clock_alone_never_touches_down():
    det = _detector()
    ctx = _run(det, lambda t: (SITE, 0.0), 0.3)  # at the site, no force
    assert det.GetOutputPort("in_contact").Eval(ctx)[0] == 0.0
    assert math.isnan(det.GetOutputPort("touch_down_time").Eval(ctx)[0]) and det.events(ctx) == []


@pytest.mark.parametrize("offset, why", [([0.0, 0.0, 0.03], "3 cm above the site: the load is elsewhere"),
                                         ([0.06, 0.0, 0.0], "6 cm across: the table's edge, not the site")])
def test_a_load_away_from_the_site_is_no_touch_down(offset, why):
    det = _detector()
    ctx = _run(det, lambda t: (SITE + offset, 80.0), 0.2)
    assert det.GetOutputPort("in_contact").Eval(ctx)[0] == 0.0, why


def test_an_impact_bounce_shorter_than_the_debounce_is_ignored():
    det = _detector()
    # 15 ms of 150 N (the impact), 30 ms in the air, then the load stays
    def profile(t):
        if t < 0.1:
            return SITE + [0, 0, 0.004], 0.0
        if t < 0.115:
            return SITE, 150.0
        if t < 0.145:
            return SITE + [0, 0, 0.004], 0.0
        return SITE, 40.0
    ctx = _run(det, profile, 0.25)
    assert det.GetOutputPort("touch_down_time").Eval(ctx)[0] == pytest.approx(0.165, abs=1.5e-3)
    assert [e["kind"] for e in det.events(ctx)] == ["touch_down"]


def test_lift_off_with_hysteresis():
    det = _detector(initially=True)
    rng = np.random.default_rng(0)
    # noise around 12 N, between the release (5 N) and touch (20 N) forces: stays in contact
    ctx = _run(det, lambda t: (SITE, 12.0 + rng.normal(0.0, 3.0) if t < 0.2 else 1.0), 0.3)
    assert det.GetOutputPort("in_contact").Eval(ctx)[0] == 0.0
    (event,) = det.events(ctx)
    assert event["kind"] == "lift_off" and event["time"] == pytest.approx(0.22, abs=1.5e-3)


def test_two_contexts_share_nothing():
    det = _detector()
    a = _run(det, lambda t: (SITE, 50.0), 0.05)
    b = det.CreateDefaultContext()
    assert det.GetOutputPort("in_contact").Eval(a)[0] == 1.0
    assert det.GetOutputPort("in_contact").Eval(b)[0] == 0.0 and det.events(b) == []


def test_thresholds_are_checked():
    with pytest.raises(ValueError, match="release_force"):
        TouchDownThresholds(touch_force=10.0, release_force=10.0)
    with pytest.raises(ValueError, match="debounce"):
        TouchDownThresholds(debounce=0.0)
