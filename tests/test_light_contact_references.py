"""The motion references of (d), (e) and (f) with the load-weighted split: u*(t) has no
jump anywhere and is C¹ wherever the path is smooth, and every contact in the model keeps its
reference wrench inside its friction cone with margin.

Checked on each scenario file's compiled reference table (5 ms samples, the loop's own
u*(t)): a jump would keep the largest step of u* the same when the sampling halves (a
continuous u* halves it); a kink would halve its second difference, a C¹ one with a bounded
second derivative quarters it. The path's keyframes and the contact schedule's phase
boundaries are where the path itself is only C⁰ in u* (a minimum-snap segment starts with a
step in snap), so the C¹ check keeps 25 ms away from them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram

ROOT = Path(__file__).resolve().parents[1]
FILES = ["d_weight_shift", "e_hand_on_table", "f_single_support"]


@pytest.fixture(scope="module", params=FILES)
def reference(request):
    """(scenario, its tracking BFC's reference table, the path's and the schedule's boundaries)."""
    scenario = load_scenario(ROOT / "scenarios" / f"{request.param}.yaml")
    assert scenario.split_load.active, "the file's light-contact split is on"
    stabilizer = build_diagram(scenario).stabilizer
    ref = stabilizer.reference
    boundaries = list(ref.path.times)
    if ref.schedule is not None:
        boundaries += list(ref.schedule.breakpoints)
    return scenario, stabilizer.table, np.array(boundaries)


def test_u_star_has_no_jump(reference):
    _, table, _ = reference
    u = table.field_at("u_star", table.times)
    assert np.all(np.isfinite(u))
    fine = np.abs(np.diff(u, axis=0)).max()
    coarse = np.abs(np.diff(u[::2], axis=0)).max()
    assert fine <= 0.6 * coarse, (fine, coarse)  # measured 0.51-0.57


def test_u_star_is_c1_where_the_path_is_smooth(reference):
    _, table, boundaries = reference
    t = table.times
    u = table.field_at("u_star", t)

    def away(times):
        return np.min(np.abs(times[:, None] - boundaries[None, :]), axis=1) > 0.025

    fine = np.abs(u[2:] - 2 * u[1:-1] + u[:-2])[away(t[1:-1])].max()
    coarse = np.abs(u[4::2] - 2 * u[2:-2:2] + u[:-4:2])[away(t[2:-2:2])].max()
    assert fine <= 0.35 * coarse, (fine, coarse)  # measured 0.25-0.28


def test_every_contact_in_the_model_keeps_half_its_friction_cone(reference):
    """‖f_t‖ ≤ 0.5 μ f_z for every contact in the reduced model at every sample (measured: 0.13
    at most, the stance foot of (f) in single support; 0.03 elsewhere)."""
    scenario, table, _ = reference
    w = table.field_at("wrenches_local", table.times)
    in_model = table.field_at("active", table.times) >= 1.0 - 1e-9
    mu = np.array([c.friction for c in scenario.contacts])
    tangential = np.linalg.norm(w[:, :, :2], axis=2)
    assert np.all(w[:, :, 2][in_model] > 0.0)
    assert np.all((tangential <= 0.5 * mu * w[:, :, 2])[in_model])
