"""Scenario fields of the BFC constrained over a horizon (the MPC BFC), and their checks.

`HorizonQpConfig` holds the fields the horizon MPC (`bfc_drake.bfc.mpc`) adds to the
paper's BFC; `schema.HorizonBalanceForceConfig` is these plus the BFC's own
`bfc: BalanceForceConfig` (as `constrained.py` does for the 30 ms constrained BFC).
"""

import dataclasses as dc
import importlib.util

from bfc_drake.config.constrained import validate_wrench_limit_fields

MPC_SOLVERS = ("daqp", "osqp", "clarabel", "piqp", "proxsuite")

# Bounds on the work the MPC costs, from its QP's size (measured on the 2-core development
# machine, docs/results/mpc.md "The MPC BFC"): the condensed QP has (moves × 6n + nodes × n)
# variables and nodes × n × (5 + friction_facets) rows; its dense matrices take
# 8 bytes × rows × variables, and DAQP's time grows with both.
# - nodes: a 1.6 s horizon at 20 ms is 80; 400 nodes (8 s at 20 ms) bound the build
#   (one matrix exponential and nodes products of the ny × ny closed loop) to well under a
#   second.
MAX_NODES = 400
# - moves: the correction's degrees of freedom; 6n of them a move.
MAX_MOVES = 100
# - the QP's matrix: at most 2e7 entries (160 MB), e.g. 400 nodes × 4 contacts × 13 rows
#   against 100 moves × 24 + 1600 slacks would be 8.3e7 and is refused.
MAX_QP_ENTRIES = 20_000_000
# - a solve's iteration budget: DAQP's active-set iterations, the others' own.
MAX_ITERATIONS = 100_000


@dc.dataclass
class HorizonQpConfig:
    """The horizon MPC around the LQR (`bfc_drake.bfc.mpc`).

    Args:
        node_period: h (s), the prediction's node spacing, a multiple of the control
            period; the plan's correction is held over each node.
        nodes: N, the horizon is N·h (1 to `MAX_NODES`; the shipped MPC files plan over 1 s).
        moves: move blocking: the correction takes this many values over the N nodes,
            the later ones held longer (1 to min(nodes, `MAX_MOVES`)).
        solve_period: a new plan every this many seconds (a multiple of the control
            period, at most node_period); between solves the LQR runs at every tick on
            the held plan, u = u* − K y^Δ + v(t).
        friction_margin: the predicted wrenches keep ‖f_xy‖ ≤ (1 − friction_margin) μ f_z.
        friction_facets: sides of the inscribed pyramid (3 to 64).
        min_normal_force: f_z ≥ this (N).
        cop_margin: the CoP this far inside the sole's or palm's edges (m).
        max_correction: |v| ≤ this, every component (m/s², rad/s²).
        slack_linear, slack_quadratic: ρ₁ (per N) and ρ₂ (per N²) of the soft constraints'
            slacks, in the LQR cost's units.
        solver: the QP solver (`MPC_SOLVERS`; docs/results/mpc.md measures them).
        max_iterations: a solve's budget; past it the plan is v = 0 (the paper's BFC),
            with an event.
        warm_start: start each solve from the last plan, shifted by the time since.
        reference_inside_constraints: design x* inside the same limits (as the
            constrained BFC's).
        light_contact_load: a contact whose reference normal force at a node is below
            this fraction of the mean over the contacts in the model there has no friction
            rows at that node (0: every contact keeps them; `HorizonQp.
            light_contact_friction_offset`). Along a motion the reference's loads at the
            nodes, on a still reference x*'s.
    """

    node_period: float = 0.04
    nodes: int = 25
    moves: int = 8
    solve_period: float = 0.01
    friction_margin: float = 0.2
    friction_facets: int = 8
    min_normal_force: float = 20.0
    cop_margin: float = 0.01
    max_correction: float = 50.0
    slack_linear: float = 1.0e3
    slack_quadratic: float = 10.0
    solver: str = "daqp"
    max_iterations: int = 10_000
    warm_start: bool = True
    reference_inside_constraints: bool = True
    light_contact_load: float = 0.0


def _multiple(value: float, period: float) -> bool:
    k = round(value / period)
    return k >= 1 and abs(value - k * period) <= 1e-9 * max(1.0, value)


def validate_horizon_qp(st: HorizonQpConfig, contact_specs, control_period: float, err) -> None:
    """Value checks before any work; `err(field, message)` names `stabilizer.<field>`.
    `contact_specs`: the active contacts' `robot.record.ContactSpec`s."""
    f = "stabilizer."
    if not (st.node_period > 0 and _multiple(st.node_period, control_period)):
        err(f + "node_period", f"must be a positive multiple of the control period ({control_period:g} s), "
            f"got {st.node_period}")
    if not (isinstance(st.nodes, int) and 1 <= st.nodes <= MAX_NODES):
        err(f + "nodes", f"must lie in [1, {MAX_NODES}] (the prediction's build grows with it), "
            f"got {st.nodes}")
    if not (isinstance(st.moves, int) and 1 <= st.moves <= min(st.nodes, MAX_MOVES)):
        err(f + "moves", f"must lie in [1, {min(st.nodes, MAX_MOVES)}] (at most nodes and {MAX_MOVES}), "
            f"got {st.moves}")
    if not (st.solve_period > 0 and _multiple(st.solve_period, control_period)
            and st.solve_period <= st.node_period * (1 + 1e-9)):
        err(f + "solve_period", f"must be a multiple of the control period ({control_period:g} s) and at "
            f"most node_period ({st.node_period:g} s), got {st.solve_period}")
    validate_wrench_limit_fields(st, contact_specs, err)
    if not st.max_correction > 0:
        err(f + "max_correction", f"must be positive, got {st.max_correction}")
    if not st.slack_linear >= 0:
        err(f + "slack_linear", f"must be non-negative, got {st.slack_linear}")
    if not st.slack_quadratic > 0:
        err(f + "slack_quadratic", f"must be positive, got {st.slack_quadratic}")
    if st.solver not in MPC_SOLVERS:
        err(f + "solver", f"unknown solver '{st.solver}', allowed: {list(MPC_SOLVERS)}")
    elif importlib.util.find_spec(st.solver) is None:
        err(f + "solver", f"'{st.solver}' is not installed (pip install \"bfc-drake[solvers]\" installs the "
            "MPC's solvers besides daqp)")
    if not 0.0 <= st.light_contact_load < 1.0:
        err(f + "light_contact_load", f"must lie in [0, 1) (a fraction of the mean normal load), "
            f"got {st.light_contact_load}")
    if not (isinstance(st.max_iterations, int) and 1 <= st.max_iterations <= MAX_ITERATIONS):
        err(f + "max_iterations", f"must lie in [1, {MAX_ITERATIONS}], got {st.max_iterations}")
    n = len(contact_specs)
    variables = st.moves * 6 * n + st.nodes * n
    rows = st.nodes * n * (5 + st.friction_facets)
    if rows * variables > MAX_QP_ENTRIES:
        err(f + "nodes", f"gives a QP of {rows} rows × {variables} variables ({rows * variables:.3g} "
            f"entries, {8 * rows * variables / 1e6:.0f} MB); at most {MAX_QP_ENTRIES:.0e} entries, got "
            f"nodes {st.nodes}, moves {st.moves}, friction_facets {st.friction_facets}")
