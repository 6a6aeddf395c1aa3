"""A scenario's `split: least_norm | min_friction` (issue 18, step 2), and the excess-friction
metric (the internal force against the min_friction anchor).

The split is used by the BFC's x* (eq. 14's equilibrium wrenches), the initial preload and
the internal-force regulator's anchor; `least_norm` is the default and leaves every run as
before. The closed-loop measurement of `min_friction` in scenario (b) is a strict xfail: it
does not yet hold the robot at rest with less friction (docs/results/internal_forces.md, "The
friction-optimal split in the loop").
"""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.bfc.friction_split import SPLIT_WEIGHTS, friction_utilization, min_friction_wrenches
from bfc_drake.bfc.internal_forces import (
    SPLIT_COP_MARGIN,
    grasp_matrix,
    internal_projector,
    least_internal_distribution,
)
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.simulate import run
from bfc_drake.math.constants import GRAVITY
from bfc_drake.plant.environment import static_contact_loads
from bfc_drake.robot.humanoid import CONTACTS, HUMANOID, contact_pose_target, kinematic_reach

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
TABLE = SCENARIOS / "b_four_table_push.yaml"
FEET = np.array([[0.0, -0.1, -0.78], [0.0, 0.1, -0.78]])
FLAT = np.array([np.eye(3), np.eye(3)])
LIMITS = [(0.7, 0.095, 0.045)] * 2


def _error_line(capsys, argv):
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.startswith("error:")], err


def test_unknown_split_is_refused_by_name(tmp_path, capsys):
    code, lines, err = _error_line(capsys, ["run", TABLE, "--no-record", "--out", tmp_path / "out",
                                            "--set", "split=least_friction"])
    assert code == 2
    assert lines == [f"error: {TABLE}: field 'split': unknown split 'least_friction', allowed: "
                     "['least_norm', 'min_friction']"], err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_min_friction_needs_a_split_at_rest(tmp_path, capsys):
    """A least normal force the four contacts cannot all carry (4 × 250 N > m g): no split."""
    code, lines, err = _error_line(capsys, ["run", TABLE, "--no-record", "--out", tmp_path / "out",
                                            "--set", "split=min_friction",
                                            "--set", "internal_forces.min_normal_force=250"])
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith(
        f"error: {TABLE}: field 'split': min_friction: no split holds the robot at initial.com"), err
    assert "internal_forces.min_normal_force = 250 N" in lines[0]
    assert "Traceback" not in err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["-0.01", "0.05", "'wide'"])
def test_split_cop_margin_is_refused_by_name(tmp_path, capsys, value):
    code, lines, err = _error_line(capsys, ["run", TABLE, "--no-record", "--out", tmp_path / "out",
                                            "--set", "split=min_friction",
                                            "--set", f"internal_forces.split_cop_margin={value}"])
    assert code == 2, err
    assert len(lines) == 1 and "field 'internal_forces.split_cop_margin'" in lines[0], err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_split_cop_margin_shrinks_the_split_only():
    """`split_cop_margin` moves the min_friction split's CoPs, not the regulator's limits; by
    default the split's regions keep SPLIT_COP_MARGIN while the regulator's are the faces."""
    s = load_scenario(TABLE)
    wide = dc.replace(s, split="min_friction")
    narrow = dc.replace(wide, internal_forces=dc.replace(s.internal_forces, split_cop_margin=0.03))
    assert wide.internal_forces.split_region_margin == SPLIT_COP_MARGIN == 0.02
    assert s.internal_forces.cop_margin == 0.0
    assert narrow.internal_forces.split_region_margin == 0.03
    assert narrow.internal_forces.cop_margin == 0.0
    loads = [static_contact_loads(x) for x in (wide, narrow)]
    assert loads[0] != loads[1]
    for load in loads:
        assert sum(load.values()) == pytest.approx(kinematic_reach().mass * GRAVITY, rel=1e-6)


def test_least_norm_is_the_default():
    assert load_scenario(TABLE).split == "least_norm"


def test_preload_of_min_friction_is_vertical_only_and_holds_the_weight():
    """Scenario (b)'s preload loads: least_norm's least-squares normal forces (193 N feet,
    185 N hands), min_friction's from a split with no tangential force at all; both hold
    the robot's weight."""
    s = load_scenario(TABLE)
    weight = kinematic_reach().mass * GRAVITY
    loads = static_contact_loads(s)
    assert sum(loads.values()) == pytest.approx(weight, rel=1e-9)
    mf = dc.replace(s, split="min_friction")
    assert sum(static_contact_loads(mf).values()) == pytest.approx(weight, rel=1e-9)
    contacts = s.contacts
    targets = [contact_pose_target(c.position, c.rpy_deg) for c in contacts]
    W = min_friction_wrenches(
        kinematic_reach().mass, s.initial.com, [t.translation() for t in targets],
        [t.rotation().matrix() for t in targets],
        [c.friction for c in contacts], [CONTACTS[c.name].half_size for c in contacts],
        cop_margin=s.internal_forces.split_region_margin, min_normal_force=s.internal_forces.min_normal_force)
    assert np.abs(W[:, :2]).max() < 1e-6
    assert friction_utilization(W, 1.0).max() < 2e-9  # stage 2's abs_slack, 1e-9
    np.testing.assert_allclose(W[:, 2], list(static_contact_loads(mf).values()), rtol=1e-9)
    assert np.all(W[:, 2] >= s.internal_forces.min_normal_force - 1e-8)


def test_anchored_distribution_keeps_the_anchors_internal_wrench():
    """Without active limits, least_internal_distribution about an anchor F_a is
    (I − P) F_m + P F_a: the measured net wrench, the anchor's internal part."""
    rng = np.random.default_rng(3)
    F_m = np.tile([0.0, 0.0, 377.7, 0.0, 0.0, 0.0], 2) + rng.normal(0, 2.0, 12)
    F_a = np.array([[10.0, 5.0, 300.0, 1.0, -2.0, 0.5], [-10.0, -5.0, 455.4, -1.0, 2.0, -0.5]]).reshape(-1)
    F_d = least_internal_distribution(F_m, FEET, FLAT, LIMITS, 15.0, anchor=F_a)
    P = internal_projector(FEET, FLAT)
    np.testing.assert_allclose(F_d, F_m - P @ F_m + P @ F_a, atol=1e-7)
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ F_d, G @ F_m, atol=1e-8)
    # At the anchor's own net wrench, the anchor itself.
    np.testing.assert_allclose(least_internal_distribution(F_a, FEET, FLAT, LIMITS, 15.0, anchor=F_a), F_a,
                               atol=1e-7)


def test_anchored_regulator_falls_back_with_the_anchors_internal_wrench():
    """Where no split of the measured net wrench fits the (hard) limits, the anchored
    regulator keeps P F_a on (I − P) F_m, as it does without active limits: a fallback
    dropping it would step the commanded internal wrench at each such tick."""
    from pydrake.systems.framework import DiagramBuilder

    from bfc_drake.bfc.internal_forces import InternalForceConfig
    from bfc_drake.systems.internal_force_regulator import InternalForceRegulator
    from bfc_drake.systems.sensors import CONTACT_STATE_SIZE

    F_a = np.array([[10.0, 5.0, 300.0, 1.0, -2.0, 0.5], [-10.0, -5.0, 455.4, -1.0, 2.0, -0.5]]).reshape(-1)
    F_m = np.zeros(12)
    F_m[2] = F_m[8] = 377.7
    F_m[0], F_m[6] = 500.0, 300.0  # 800 N sideways: no split within μ·(1 − margin)
    states = np.zeros(2 * CONTACT_STATE_SIZE)
    for k in range(2):
        states[k * CONTACT_STATE_SIZE:k * CONTACT_STATE_SIZE + 3] = FEET[k]
        states[k * CONTACT_STATE_SIZE + 3:k * CONTACT_STATE_SIZE + 12] = np.eye(3).ravel()
    P = internal_projector(FEET, FLAT)
    for anchor, expected in ((None, F_m - P @ F_m), (F_a, F_m - P @ F_m + P @ F_a)):
        builder = DiagramBuilder()
        reg = builder.AddSystem(InternalForceRegulator(
            HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3,
            InternalForceConfig(mode="regulated", soft_limits=0.0), anchor=anchor))
        ctx = builder.Build().CreateDefaultContext()
        rc = reg.GetMyMutableContextFromRoot(ctx)
        reg.GetInputPort("contact_states").FixValue(rc, states)
        reg.GetInputPort("measured_wrenches").FixValue(rc, F_m)
        np.testing.assert_allclose(reg.GetOutputPort("regulated_wrenches").Eval(rc), expected, atol=1e-9)
        assert reg.events(rc)[0]["kind"] == "distribution_infeasible"


def test_split_weights_are_the_internal_force_metric():
    np.testing.assert_allclose(SPLIT_WEIGHTS, (1.0, 1.0, 1.0, 100.0, 100.0, 100.0), rtol=1e-12)


@pytest.fixture(scope="module")
def table_at_rest(tmp_path_factory):
    """Scenario (b), regulated, 0.45 s (before the first push at 0.5 s), both splits."""
    out = tmp_path_factory.mktemp("split")
    base = load_scenario(TABLE)
    runs = {}
    # min_friction_inside: the split's CoP regions 1 cm inside the regulator's limits (the
    # best setting measured, docs/results/internal_forces.md).
    for key, split, margins in (("least_norm", "least_norm", {}), ("min_friction", "min_friction", {}),
                                ("min_friction_inside", "min_friction",
                                 {"split_cop_margin": 0.03, "cop_margin": 0.01})):
        s = dc.replace(base, duration=0.45, record=False, split=split,
                       internal_forces=dc.replace(base.internal_forces, mode="regulated", **margins))
        runs[key] = run(s, out_dir=out / key, record=False, progress=False).metrics
    return runs


def test_excess_friction_is_reported(table_at_rest):
    """Both anchors in metrics.json: the distance from least-norm (internal_force_*) and the
    excess friction over the min_friction split, which is ≥ 0 up to the 8-facet gauge's
    solver tolerance."""
    m = table_at_rest["least_norm"]
    assert m["internal_force_max_n"] > 0
    assert m["excess_friction_max"] is not None and m["excess_friction_max"] >= -1e-6
    # The least utilization is below what the contacts used (the gauge overstates the cone's
    # ratio by at most 1/cos(π/8)).
    assert 0.0 <= m["min_friction_utilization_max"] <= max(
        c["friction_ratio_max"] for c in m["contacts"].values()) / np.cos(np.pi / 8) + 1e-9


@pytest.mark.parametrize("key", [
    pytest.param("min_friction", marks=pytest.mark.xfail(strict=True, reason=(
        "issue 18 target: (b) before the first push, every contact <= 0.05 with min_friction; "
        "measured 0.54, 0.73, 1.18, 1.08 (RF, LF, RH, LH): the anchor on the regulator's own CoP "
        "limit, the loop swings and slides; least_norm 0.52, 0.53, 0.68, 0.68"))),
    pytest.param("min_friction_inside", marks=pytest.mark.xfail(strict=True, reason=(
        "issue 18 target: (b) before the first push, every contact <= 0.05; with the split 1 cm "
        "inside the regulator's limits measured 0.22, 0.25, 0.77, 0.71 (the hands' start "
        "transient; 0.24-0.25 at rest from 0.3 s)"))),
])
def test_min_friction_table_at_rest_needs_little_friction(table_at_rest, key):
    m = table_at_rest[key]
    assert m["completed"]
    assert max(c["friction_ratio_max"] for c in m["contacts"].values()) <= 0.05


def test_min_friction_inside_the_limits_holds_the_table_still(table_at_rest):
    """What the split 1 cm inside the regulator's limits does reach before the push: it
    stands and the feet need less friction than least-norm's (measured 0.22-0.25 against
    0.52-0.53; the hands' start transient aside)."""
    inside, least = table_at_rest["min_friction_inside"], table_at_rest["least_norm"]
    assert inside["completed"] and not inside["fell"]
    assert not any(c["slid"] for c in inside["contacts"].values())
    for foot in ("RF", "LF"):
        ratio = inside["contacts"][foot]["friction_ratio_max"]
        assert ratio < 0.6 * least["contacts"][foot]["friction_ratio_max"], (foot, ratio)
