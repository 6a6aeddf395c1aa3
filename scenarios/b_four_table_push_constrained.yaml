# Scenario (b) with the constrained balance-force controller (issue 8 part 2, beyond
# the paper): the paper's BFC of b_four_table_push.yaml (same plant, pushes, noise,
# model error, Q and torque layer) with a QP around its output that keeps the contact
# wrenches the reduced model predicts 30 ms ahead inside the friction cone with a
# margin (ratio <= 0.25 for mu = 1), above 20 N and with the CoP 5 mm inside the sole
# or palm (bfc_drake/constrained_bfc.py).
name: b_four_table_push_constrained
description: Scenario (b) - hands on a table, constrained BFC, 200 N and 250 N pushes, 5° base bias.
duration: 4.0
# The paper's simulator has regularized (stick-slip) friction: Drake's lagged model with
# v_s = 1e-4 m/s, as in the paper's scenario file; `--set plant.friction_model=stiction`
# gives the SAP plant.
plant: {friction_model: regularized}
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
- {name: table, kind: table, position: [0.62, 0, 0.75]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 4000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 25000.0, damping: 3000.0}
- {name: RH, support: table, position: [0.40, -0.25, 0.75], stiffness: 20000.0, damping: 4000.0}
- {name: LH, support: table, position: [0.40, 0.25, 0.75], stiffness: 10000.0, damping: 4000.0}
initial:
  com: [0.07, 0.0, 0.78]
model_error: {stiffness: 0.2, damping: 0.1}
pushes:
- {body: pelvis, force: [200.0, 0.0, 0.0], start: 0.5, duration: 0.1}
- {body: pelvis, force: [250.0, 0.0, 0.0], start: 2.5, duration: 0.1}
sensor_noise: {force_std: 1.0, torque_std: 0.1, seed: 1}
estimation: {base_rpy_bias_deg: [0.0, 5.0, 0.0]}
stabilizer: !ConstrainedBalanceForceConfig
  friction_margin: 0.75
  min_normal_force: 20.0
  cop_margin: 0.005
  horizon: 0.03
  horizon_points: 1
  prediction: closed_loop
  max_correction: 50.0
  bfc:
    q_com: [1.0e4, 100.0, 3.0e4, 100.0]
    q_contact: [3.0e4, 100.0, 3.0e4, 100.0]
    p_contact: 1.0
    w_f: [0.0, 0.0, 0.5]
    w_t: [0.5, 0.5, 0.0]
torque: {passivity_lambda: 200.0, reference_leak: 20.0}
