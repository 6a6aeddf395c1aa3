"""Scenario fields of the constrained balance-force controller, and their value checks.

`ConstraintQpConfig` holds the fields the constraint QP adds to the paper's BFC;
`schema.ConstrainedBalanceForceConfig` is these fields plus the BFC's own
`bfc: BalanceForceConfig` (kept here so that the schema only gains that class and
its Union entry). It is not a subclass of `BalanceForceConfig`: Drake's
`yaml_dump_typed` tags a Union member by the first `isinstance` match, so a subclass
appended after its base would be written back as the base.
"""

import dataclasses as dc

PREDICTIONS = ("closed_loop", "open_loop")

# Bounds on the work the constraint QP costs, measured on the 2-core development machine
# with scenario (b)'s four contacts (13 rows a contact at 8 facets):
# - the build predicts the wrenches one control period at a time: about 22 µs a step
#   (a 30 ms horizon at 1 ms: 11 ms; 10 s: 10 000 steps, 0.23 s; 1e6 s would take about
#   six hours). 10 000 periods (10 s at 1 ms, 0.1 s at the smallest time step, 1e-5 s)
#   add at most about 0.25 s to the build.
MAX_HORIZON_PERIODS = 10_000
# - a tick's QP has (horizon points) × (contacts) × (5 + friction_facets) rows (one
#   normal, `friction_facets` friction and four CoP rows a contact and point). The hard
#   QP (daqp) costs about 0.19 µs a row: 52 rows 23 µs, 1040 rows 0.16 ms, 5200 rows
#   0.98 ms. 5000 rows keep it within the 1 ms control period of the shipped scenarios.
MAX_QP_ROWS = 5000
# - the relaxed QP (`soft_weight` > 0) adds a slack a row and solves a dense problem of
#   6n + rows variables: 52 rows 42 µs, 156 rows 0.22 ms, 260 rows 0.64 ms, 520 rows
#   4.4 ms. 256 rows keep it within the 1 ms control period.
MAX_RELAXED_QP_ROWS = 256
# - a 64-facet pyramid is within 1 − cos(π/64) = 0.12 % of the friction cone: more facets
#   add rows, not accuracy.
MAX_FRICTION_FACETS = 64


@dc.dataclass
class ConstraintQpConfig:
    """The constraint QP around the LQR (`bfc_drake.bfc.constrained`).

    Args:
        friction_margin: the predicted wrenches keep ‖f_xy‖ ≤ (1 − friction_margin) μ f_z,
            μ each contact's friction coefficient; in [0, 1).
        friction_facets: sides of the polygonal pyramid inscribed in that cone (3 to
            `MAX_FRICTION_FACETS`, 64).
        min_normal_force: unilaterality, f_z ≥ min_normal_force (N).
        cop_margin: the CoP stays this far inside every edge of the sole or palm (m).
        horizon: the wrenches are predicted up to this time ahead (s); at least one
            control period, at most `MAX_HORIZON_PERIODS` (10 000) of them.
        horizon_points: number of equally spaced prediction times up to `horizon`
            where the constraints are imposed (1 = only at `horizon`); the QP's rows,
            points × contacts × (5 + friction_facets), at most `MAX_QP_ROWS` (5000;
            `MAX_RELAXED_QP_ROWS`, 256, with `soft_weight` > 0).
        prediction: "closed_loop" (the LQR stays in the loop over the horizon and
            the correction δ is held) or "open_loop" (u = u_LQR + δ held).
        max_correction: bound on every component of δ = u − u_LQR (m/s², rad/s²).
        barrier_time: τ (s) of the barrier form: each constraint's slack may shrink no
            faster than e^{−t/τ} over the horizon, and a violated one must recover at
            least that fast; 0 imposes the constraints themselves at every point.
        soft_weight: ρ (1/N², per unit of δ's cost) of the relaxed QP: violations s ≥ 0 of
            the predicted constraints cost ½ρ‖s‖², so the QP is always feasible and
            never falls back; 0 (default) keeps the hard constraints.
        reference_inside_constraints: design the BFC's reference wrenches (§IV.A) inside
            the same limits (margins, f_min) rather than the full cones and soles.
    """

    friction_margin: float = 0.2
    friction_facets: int = 8
    min_normal_force: float = 20.0
    cop_margin: float = 0.01
    horizon: float = 0.03
    horizon_points: int = 1
    prediction: str = "closed_loop"
    max_correction: float = 50.0
    barrier_time: float = 0.0
    soft_weight: float = 0.0
    reference_inside_constraints: bool = True


def validate_wrench_limit_fields(st, contact_specs, err) -> None:
    """The checks of the wrench limits a QP around the LQR keeps (the constrained BFC's and
    the MPC BFC's fields friction_margin, friction_facets, min_normal_force, cop_margin);
    `contact_specs`: the active contacts' `robot.record.ContactSpec`s (their faces' sizes)."""
    f = "stabilizer."
    if not 0.0 <= st.friction_margin < 1.0:
        err(f + "friction_margin", f"must lie in [0, 1), got {st.friction_margin}")
    if not 3 <= st.friction_facets <= MAX_FRICTION_FACETS:
        err(f + "friction_facets", f"must lie in [3, {MAX_FRICTION_FACETS}] (64 facets are within "
            f"0.12 % of the cone; each adds a QP row a contact and point), got {st.friction_facets}")
    if st.min_normal_force < 0:
        err(f + "min_normal_force", f"must be non-negative, got {st.min_normal_force}")
    smallest = min((min(c.half_size) for c in contact_specs), default=None)
    if st.cop_margin < 0 or (smallest is not None and st.cop_margin >= smallest):
        err(f + "cop_margin", f"must lie in [0, {smallest}) (the smallest half size of the active "
            f"soles and palms, m), got {st.cop_margin}")


def validate_constraint_qp(st: ConstraintQpConfig, contact_specs, control_period: float, err) -> None:
    """Value checks; `err(field, message)` raises ScenarioError naming `stabilizer.<field>`.
    `contact_specs`: the active contacts' `robot.record.ContactSpec`s."""
    f = "stabilizer."
    validate_wrench_limit_fields(st, contact_specs, err)
    if not st.horizon >= control_period * (1 - 1e-9):
        err(f + "horizon", f"must be at least one control period ({control_period} s), got {st.horizon}")
    periods = st.horizon / control_period
    if periods > MAX_HORIZON_PERIODS * (1 + 1e-9):
        err(f + "horizon", f"must be at most {MAX_HORIZON_PERIODS} control periods "
            f"({MAX_HORIZON_PERIODS * control_period:g} s at control_period {control_period:g} s; the "
            f"prediction is built one period at a time), got {st.horizon} ({periods:.6g} periods)")
    if not 1 <= st.horizon_points <= MAX_HORIZON_PERIODS:
        err(f + "horizon_points", f"must lie in [1, {MAX_HORIZON_PERIODS}] (the prediction times are "
            f"rounded to control periods, at most {MAX_HORIZON_PERIODS} in a horizon), got "
            f"{st.horizon_points}")
    # The prediction times are rounded to control periods and merged: at most one a period.
    points = min(st.horizon_points, max(1, round(periods)))
    n = len(contact_specs)
    rows = points * n * (5 + st.friction_facets)
    limit, form = (MAX_RELAXED_QP_ROWS, "relaxed ") if st.soft_weight > 0 else (MAX_QP_ROWS, "")
    if rows > limit:
        err(f + "horizon_points", f"gives a {form}constraint QP of {rows} rows ({points} points × {n} "
            f"contacts × {5 + st.friction_facets} rows); at most {limit} keep a control tick within "
            f"about 1 ms, got {st.horizon_points}")
    if st.prediction not in PREDICTIONS:
        err(f + "prediction", f"must be one of {list(PREDICTIONS)}, got {st.prediction!r}")
    if not st.barrier_time >= 0:
        err(f + "barrier_time", f"must be non-negative, got {st.barrier_time}")
    if not st.soft_weight >= 0:
        err(f + "soft_weight", f"must be non-negative, got {st.soft_weight}")
    if not st.max_correction > 0:
        err(f + "max_correction", f"must be positive, got {st.max_correction}")
