# Scenario (f) with the MPC BFC along the moving reference and its contact events
# (its horizon takes the same reference): the tracking BFC of
# f_single_support.yaml corrected by d_weight_shift_mpc.yaml's MPC, planned on the contacts
# in the model at each plan with that set's own horizon QP (bfc/motion/horizon_phases.py).
# Everything else is (f)'s.
base: f_single_support.yaml
name: f_single_support_mpc
description: Scenario (f) - the MPC BFC along single support, the right foot lifted and put back.
stabilizer: !HorizonBalanceForceConfig
  bfc:
    q_com: [3.0e5, 1.0, 3.0e4, 1.0]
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
  light_contact_load: 0.9
# (d)'s light-contact settings are inherited; with them, and the friction rows of every
# contact kept, the plan diverges at 3.0-3.7 s while the right foot carries 30-40 N (both feet's
# yaw rows and their opposite fore-aft rows double every 20 ms) and the robot falls at 4.2-4.4 s.
# A contact below 0.9 of the mean reference load has no friction rows in the plan: the reduced
# model does not predict its tangential force, the load-weighted split and the regulator keep
# it small (docs/results/moving_references.md, "With contact events").
