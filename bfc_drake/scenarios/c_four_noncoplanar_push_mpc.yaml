# Scenario (c) with the BFC constrained over a horizon: the paper's LQR of
# c_four_noncoplanar_push.yaml in the loop and a linear MPC correcting it, the predicted
# wrenches kept inside a friction pyramid of (1 - 0.6) μ = 0.4 at every 40 ms node of a
# 1 s horizon, the CoP 1 cm inside the soles and palms, f_z >= 20 N (soft: every slack is
# logged), |v| <= 10 m/s². The other horizon fields as scenarios/a_two_feet_push_mpc.yaml.
# Eq. (2) as the paper's (internal forces measured): with `internal_forces.mode: regulated`
# the regulator holds the internal forces that the MPC's prediction moves through the
# contact springs (regulated at margin 0.8: the CoM drifts 27 mm); the margin: 0.6 stands,
# 0.5 lets the panel hand slide (docs/results/mpc.md, "The MPC BFC in (b) and (c)").
base: c_four_noncoplanar_push.yaml
name: c_four_noncoplanar_push_mpc
description: Scenario (c) - right hand on a table, left hand on a 45° panel, BFC with a 1 s MPC, 200 N and 250 N pushes.
stabilizer: !HorizonBalanceForceConfig
  bfc:
    q_com: [1.0e5, 1.0, 1.0e4, 1.0]
    q_contact: [1.0e4, 1.0, 1000.0, 1.0]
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
