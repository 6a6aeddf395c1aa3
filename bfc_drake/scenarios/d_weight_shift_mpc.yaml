# Scenario (d) with the MPC BFC along the moving reference (its horizon
# takes the same reference). The tracking BFC of d_weight_shift.yaml
# (u = u*(t) - K(t) y(t), gains scheduled along the path) corrected by (a)'s MPC
# (a_two_feet_push_mpc.yaml: 25 nodes of 40 ms, 8 moves, re-planned every 10 ms, f_z >= 20 N,
# the CoP 1 cm inside, |v| <= 10), whose predicted wrenches follow the reference's over the
# horizon (systems/tracking_horizon_balance_force.py). Everything else is (d)'s.
# The friction pyramid of (1 - 0.6) mu, not (a)'s (1 - 0.8) mu: of the margins 0.4-0.8, 0.6
# is the largest with which (d) also stands without model error (0.7 and 0.8 fall there, at
# 3.6 and 5.1 s; docs/results/moving_references.md, "The MPC BFC along a moving reference").
base: d_weight_shift.yaml
name: d_weight_shift_mpc
description: Scenario (d) - two feet, the MPC BFC along a weight shift 80 % toward the left foot and back.
stabilizer: !HorizonBalanceForceConfig
  bfc:
    q_com: [1.0e5, 1.0, 3.0e4, 1.0]
    q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
    p_contact: 1.0
    w_f: [0.0, 0.0, 0.5]
    w_t: [0.5, 0.5, 0.0]
  node_period: 0.04
  nodes: 25
  moves: 8
  solve_period: 0.01
  friction_margin: 0.6
  min_normal_force: 20.0
  cop_margin: 0.01
  max_correction: 10.0
  slack_linear: 1.0
  slack_quadratic: 0.1
  reference_inside_constraints: false  # the reference is the motion's
