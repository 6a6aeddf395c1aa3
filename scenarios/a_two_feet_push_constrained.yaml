# Scenario (a) with the constrained balance-force controller (issue 8 part 2, beyond
# the paper): the paper's BFC of a_two_feet_push.yaml (same plant, push, noise, model
# error and LQR weights) with a QP around its output that keeps the contact wrenches
# the reduced model predicts 30 ms ahead inside the friction cone with a margin
# (ratio <= 0.15 for mu = 1), above 20 N and with the CoP 1 cm inside the sole
# (bfc_drake/constrained_bfc.py).
name: a_two_feet_push_constrained
description: Scenario (a) - two feet, constrained BFC, 250 N push, stiffness -20 %, damping -10 %.
duration: 5.0
# The paper's simulator has regularized (stick-slip) friction: Drake's lagged model with
# v_s = 1e-4 m/s, as in the paper's scenario file; `--set plant.friction_model=stiction`
# gives the SAP plant.
plant: {friction_model: regularized}
time_step: 0.001
control_period: 0.001
contact_layout: corners
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 1000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 30000.0, damping: 1000.0}
initial:
  com: [0.02, 0.0, 0.78]
model_error: {stiffness: 0.2, damping: 0.1}
pushes:
- {body: pelvis, force: [250.0, 0.0, 0.0], start: 0.5, duration: 0.1}
sensor_noise: {force_std: 1.0, torque_std: 0.1, seed: 1}
stabilizer: !ConstrainedBalanceForceConfig
  friction_margin: 0.85
  min_normal_force: 20.0
  cop_margin: 0.01
  horizon: 0.03
  horizon_points: 1
  prediction: closed_loop
  max_correction: 50.0
  bfc:
    q_com: [1.0e4, 1.0, 3.0e4, 1.0]
    q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
    p_contact: 1.0
    w_f: [0.0, 0.0, 0.5]
    w_t: [0.5, 0.5, 0.0]
# The feet-damping baseline that `bfc-drake compare` runs instead of the BFC: the
# best of `bfc-drake tune` on this scenario without model error (docs/results.md):
# explicit DCM gains k_p = 10, k_i = 10, k_d = 0.5, A_cop = 0.01 (mc_rtc's HRP-4 value),
# at its best torque-layer λ = 50 (55.8 mm; 58.4 at λ = 100, 63.3 at λ = 200).
baseline: {gains_mode: explicit, k_p: 10.0, k_i: 10.0, k_d: 0.5, A_cop: [0.01, 0.01],
           passivity_lambda: 50.0}
# The torque layer (eq. 24): the paper gives no λ. The BFC's sweep on this scenario:
# λ = 50: 66.9 mm max CoM error, 100: 56.9, 150: 52.8, 200: 50.6, 300: 50.7 with the
# feet slipping, 500: falls at 1.3 s (docs/results.md).
torque: {passivity_lambda: 200.0}
