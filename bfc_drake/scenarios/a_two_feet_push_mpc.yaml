# Scenario (a) with the BFC constrained over a horizon (the paper's §VI and its
# [24]): the paper's LQR in the loop and a linear MPC correcting it, the predicted wrenches
# kept inside a friction pyramid of (1 - 0.8) μ = 0.2 at every 40 ms node of a 1 s horizon,
# the CoP on the soles, f_z >= 20 N (soft: every slack is logged), |v| <= 10 m/s².
# The margins and weights are the best of a grid (docs/results/mpc.md, "The MPC BFC"), but for
# the CoP margin: 1 cm there, 0 here since the regulator's regions are the faces with soft
# limits; the 1 cm margin then cost up to 120 N of the push atlas's sideways and oblique cells
# (docs/results/atlas.md, "The regulator's CoP margin and soft limits").
# The internal forces regulated (docs/results/internal_forces.md, "Internal-force regulation"); everything
# else as scenarios/a_two_feet_push.yaml.
base: a_two_feet_push.yaml
name: a_two_feet_push_mpc
description: Scenario (a) - two feet, BFC with a 1 s MPC, 250 N push, stiffness -20 %, damping -10 %.
internal_forces: {mode: regulated}
stabilizer: !HorizonBalanceForceConfig
  bfc:
    q_com: [1.0e4, 1.0, 3.0e4, 1.0]
    q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
    p_contact: 1.0
    w_f: [0.0, 0.0, 0.5]
    w_t: [0.5, 0.5, 0.0]
  node_period: 0.04
  nodes: 25
  moves: 8
  solve_period: 0.01
  friction_margin: 0.8
  min_normal_force: 20.0
  cop_margin: 0.0
  max_correction: 10.0
  slack_linear: 1.0
  slack_quadratic: 0.1
