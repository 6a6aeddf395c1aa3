# Scenario (b) with the BFC constrained over a horizon: the paper's LQR of
# b_four_table_push.yaml in the loop and a linear MPC correcting it, the predicted
# wrenches kept inside a friction pyramid of (1 - 0.6) μ = 0.4 at every 40 ms node of a
# 1 s horizon, the CoP 1 cm inside the soles and palms, f_z >= 20 N (soft: every slack is
# logged), |v| <= 10 m/s². The other horizon fields as scenarios/a_two_feet_push_mpc.yaml.
# Eq. (2) as the paper's (internal forces measured): with `internal_forces.mode: regulated`
# the regulator holds the internal forces that the MPC's prediction moves through the
# contact springs, and the plan saturates at |v| = 10 before the first push (the hands
# slide); the margin: 0.8 lets the hands slide, 0.6 stands (docs/results/mpc.md, "The MPC BFC
# in (b) and (c)").
base: b_four_table_push.yaml
name: b_four_table_push_mpc
description: Scenario (b) - hands on a table, BFC with a 1 s MPC, 200 N and 250 N pushes, 5° base bias.
stabilizer: !HorizonBalanceForceConfig
  bfc:
    q_com: [1.0e4, 100.0, 3.0e4, 100.0]
    q_contact: [3.0e4, 100.0, 3.0e4, 100.0]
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
