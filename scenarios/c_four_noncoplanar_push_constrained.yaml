# Scenario (c) with the constrained balance-force controller (issue 8 part 2, beyond
# the paper): the paper's BFC of c_four_noncoplanar_push.yaml (same plant, pushes, noise,
# model error, Q and torque layer) with a QP around its output that keeps the contact
# wrenches the reduced model predicts 30 ms ahead inside the friction cone with a
# margin (ratio <= 0.5 for mu = 1), above 20 N and with the CoP 5 mm inside the sole
# or palm (bfc_drake/constrained_bfc.py). The margin is wider than in (a) and (b):
# at ratio <= 0.25 the QP saturates on the panel hand, whose measured ratio stays near
# 1 from the first tick, and the CoM drifted 38 mm with every contact sliding (measured).
name: c_four_noncoplanar_push_constrained
description: Scenario (c) - right hand on a table, left hand on a 45° panel, constrained BFC, 200 N and 250 N pushes.
duration: 4.0
# The paper's simulator has regularized (stick-slip) friction: Drake's lagged model with
# v_s = 1e-4 m/s, as in the paper's scenario file; `--set plant.friction_model=stiction`
# gives the SAP plant.
plant: {friction_model: regularized}
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
- {name: table, kind: table, position: [0.62, -0.3, 0.75]}
- {name: panel, kind: panel, position: [0.30, 0.45, 0.95], rpy_deg: [45, 0, 0]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 4000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 25000.0, damping: 3000.0}
- {name: RH, support: table, position: [0.40, -0.25, 0.75], stiffness: 20000.0, damping: 4000.0}
- {name: LH, support: panel, position: [0.30, 0.45, 0.95], rpy_deg: [45, 0, 0], free_yaw: true, stiffness: 10000.0, damping: 4000.0}
initial:
  com: [0.06, 0.0, 0.78]
model_error: {stiffness: 0.2, damping: 0.1}
pushes:
- {body: pelvis, force: [200.0, 0.0, 0.0], start: 0.5, duration: 0.1}
- {body: pelvis, force: [250.0, 0.0, 0.0], start: 2.5, duration: 0.1}
sensor_noise: {force_std: 1.0, torque_std: 0.1, seed: 1}
stabilizer: !ConstrainedBalanceForceConfig
  friction_margin: 0.5
  min_normal_force: 20.0
  cop_margin: 0.005
  horizon: 0.03
  horizon_points: 1
  prediction: closed_loop
  max_correction: 50.0
  bfc:
    q_com: [1.0e5, 1.0, 1.0e4, 1.0]
    q_contact: [1.0e4, 1.0, 1000.0, 1.0]
    p_contact: 1.0
    w_f: [0.0, 0.0, 0.5]
    w_t: [0.5, 0.5, 0.0]
torque: {passivity_lambda: 200.0, reference_leak: 20.0}
