"""Every scenario's stance is statically stable for a rigid robot, or its file says not.

Σ k_rot about the point below the CoM (each contact's own rotational stiffness plus
its normal stiffness times its lever arm squared) against m·g·h_com, about x and y
(docs/modelling_notes.md §11).
"""

from pathlib import Path

import numpy as np
import pytest

from bfc_drake.config.loading import load_scenario
from bfc_drake.robot.contact_model import (
    effective_stiffness,
    hydroelastic_parameters,
    patch_layout,
    static_rotational_margin,
)
from bfc_drake.robot.humanoid import CONTACTS, contact_pose_target

SCENARIOS = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml"))
MASS = 77.0


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_stance_is_statically_stable_or_says_so(path):
    s = load_scenario(path)
    positions, normals, kn, kr, kp = [], [], [], [], []
    for c in s.contacts:
        patches = patch_layout(CONTACTS[c.name].kind, s.contact_layout, CONTACTS[c.name].size)
        params = hydroelastic_parameters(c.stiffness, c.damping, patches, s.time_step)
        k = effective_stiffness(params, patches, s.time_step, s.contact_surface_representation)
        X = contact_pose_target(c.position, c.rpy_deg)
        positions.append(X.translation())
        normals.append(X.rotation().col(2))
        kn.append(k.linear_stiffness[2])
        kr.append(k.angular_stiffness[0])
        kp.append(k.angular_stiffness[1])
    margin = static_rotational_margin(np.array(positions), np.array(normals), np.array(kn),
                                      np.array(kr), np.array(kp), np.asarray(s.initial.com), MASS)
    stable = margin["roll_ratio"] > 1.0 and margin["pitch_ratio"] > 1.0
    assert stable or s.static_stability_note.strip(), (
        f"{path.name}: not statically stable (roll {margin['roll_ratio']:.2f}, "
        f"pitch {margin['pitch_ratio']:.2f} of m·g·h) and static_stability_note is empty")


def test_two_feet_margin_matches_design_numbers():
    """Corner patches: Σ k_pitch = 2·397.6 = 795 N·m/rad against m·g·h = 589 at h = 0.78 m."""
    positions = np.array([[0.02, -0.1, 0.0], [0.02, 0.1, 0.0]])
    normals = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    m = static_rotational_margin(positions, normals, np.array([3e4, 3e4]), np.array([127.58, 127.58]),
                                 np.array([397.58, 397.58]), np.array([0.02, 0.0, 0.78]), MASS)
    assert m["k_pitch"] == pytest.approx(795.2, abs=0.1)
    assert m["k_roll"] == pytest.approx(2 * 127.58 + 2 * 3e4 * 0.01, abs=0.1)
    assert m["mgh"] == pytest.approx(77 * 9.81 * 0.78, rel=1e-9)
    assert m["pitch_ratio"] == pytest.approx(1.35, abs=0.01)
