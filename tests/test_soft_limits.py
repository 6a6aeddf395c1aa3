"""The internal-force regulator's soft limits (`InternalForceConfig.soft_limits`).

With ρ > 0 the distribution's friction, CoP and yaw rows carry a slack at an exact penalty:
where a split within the limits exists with small multipliers the soft QP's solution is the
hard one; where none exists it still returns the net wrench with the floors, beyond the
limits as little as the penalty allows; and along a path of measured net wrenches through the
instant the limits stop fitting it moves continuously, where the hard QP's fallback steps.
"""

import numpy as np
import pytest

from bfc_drake.bfc.internal_forces import InternalForceConfig, grasp_matrix
from bfc_drake.config.loading import ScenarioError, load_scenario
from bfc_drake.robot.humanoid import HUMANOID
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator

FEET = np.array([[0.02, -0.1, -0.78], [0.02, 0.1, -0.78]])
FLAT = np.array([np.eye(3), np.eye(3)])
PENALTY = 1000.0


def _regulator(**fields):
    config = InternalForceConfig(mode="regulated", **fields)
    return InternalForceRegulator(HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3, config), config


def _toe_push(pitch_torque):
    """The feet loaded 420 and 340 N, pushed forward (−130 and −70 N), the left foot's CoP at
    114 mm and the right foot's pitch torque −τ_y = f_z·c_x (the toe edge is 115 mm from the
    frame): the split holds only while the net CoP stays on the feet."""
    F = np.zeros(12)
    F[2], F[8] = 420.0, 340.0
    F[0], F[6] = -130.0, -70.0
    F[4] = -pitch_torque
    F[10] = -0.114 * 340.0
    return F


def test_where_a_split_fits_the_soft_distribution_is_the_hard_one():
    """A binding friction row with a split that fits (450 N sideways on 755 N,
    `test_a_binding_limit_goes_to_daqp`'s case): the soft QP gives DAQP's hard solution to 1e-6."""
    reg, config = _regulator(soft_limits=PENALTY)
    dist = reg._distribution
    F_m = np.zeros(12)
    F_m[2], F_m[8], F_m[0] = 500.0, 255.4, 450.0
    hard = dist.solve(F_m, FEET, FLAT, config.min_normal_force)
    soft = dist.solve(F_m, FEET, FLAT, config.min_normal_force, soft_penalty=PENALTY)
    assert hard is not None
    np.testing.assert_allclose(soft, hard, atol=1e-6)
    assert dist.satisfies_limits(soft, config.min_normal_force, 1e-6)


def test_where_no_split_fits_it_keeps_the_net_wrench_and_the_floors():
    """The net CoP beyond both toe edges: no split within the limits (the hard QP returns
    None); the soft one keeps the measured net wrench and f_z ≥ f_min, and the regulator
    reports the tick."""
    reg, config = _regulator(soft_limits=PENALTY)
    dist = reg._distribution
    F_m = _toe_push(0.118 * 420.0)
    assert dist.solve(F_m, FEET, FLAT, config.min_normal_force) is None
    soft = dist.solve(F_m, FEET, FLAT, config.min_normal_force, soft_penalty=PENALTY)
    G = grasp_matrix(FEET, FLAT, reference=np.zeros(3))
    np.testing.assert_allclose(G @ soft, G @ F_m, atol=1e-6)
    assert np.all(soft[2::6] >= config.min_normal_force - 1e-9)
    assert not dist.satisfies_limits(soft, config.min_normal_force, 1e-6)
    _, _, _, infeasible = reg._target_and_status(F_m, FEET, FLAT)
    assert infeasible


def test_the_soft_distribution_is_continuous_where_the_hard_one_steps():
    """Along the right foot's CoP from 110 to 120 mm (its toe edge at 115 mm: the split stops
    fitting on the way), the soft regulator's output moves at most 1 N per 0.1 mm; the hard
    one with the least-internal fallback steps by 8 N (more than 5 N asked) where the limits stop
    fitting."""
    soft_reg, _ = _regulator(soft_limits=PENALTY)
    hard_reg, _ = _regulator(soft_limits=0.0)
    path = np.linspace(0.110, 0.120, 101) * 420.0
    outputs = {name: np.array([reg._target_and_status(_toe_push(t), FEET, FLAT)[0] for t in path])
               for name, reg in (("soft", soft_reg), ("hard", hard_reg))}
    flags = [hard_reg._target_and_status(_toe_push(t), FEET, FLAT)[3] for t in path]
    assert not flags[0] and flags[-1]  # the path crosses the instant the limits stop fitting
    assert np.abs(np.diff(outputs["soft"], axis=0)).max() < 1.0  # measured 0.07 N
    assert np.abs(np.diff(outputs["hard"], axis=0)).max() > 5.0  # measured 7.95 N


def test_the_default_is_soft_at_the_documented_penalty():
    assert InternalForceConfig().soft_limits == PENALTY
    assert InternalForceConfig().cop_margin == 0.0


def test_soft_limits_off_never_solves_the_soft_qp(monkeypatch):
    """With `soft_limits: 0` the regulator's distribution is the hard QP's (the same call as
    before the option): through the toe path, feasible and not, the soft QP is never solved."""
    reg, _ = _regulator(soft_limits=0.0)

    def refuse(*_):
        raise AssertionError("the soft QP was solved with soft_limits 0")

    monkeypatch.setattr(type(reg._distribution), "_solve_soft", refuse)
    path = np.linspace(0.110, 0.120, 11) * 420.0
    flags = [reg._target_and_status(_toe_push(t), FEET, FLAT)[3] for t in path]
    assert not flags[0] and flags[-1]


def test_a_negative_penalty_is_refused_by_name():
    from pathlib import Path
    stand = Path(__file__).resolve().parents[1] / "scenarios" / "stand_two_feet.yaml"
    with pytest.raises(ScenarioError, match="field 'internal_forces.soft_limits'"):
        load_scenario(stand, ["internal_forces.soft_limits=-1.0"])
