# Scenario (a), paper §V.A: half-sitting on both feet, Table I (a) stiffness and
# damping, balance-force controller. The controller believes the stiffness 20 % low
# and the damping 10 % low. White noise on the F/T readings: σ = 1 N and 0.1 N·m
# (the paper gives no value; 0.25 % of the static load per foot, a typical 6-axis
# sensor; see docs/results/paper_scenarios.md for the sweep over σ: at 2 N the feet reach μ).
# A push of 250 N along +x at the base at t = 0.5 s for 0.1 s.
# Statically stable for a rigid robot (see stand_two_feet.yaml).
name: a_two_feet_push
description: Scenario (a) - two feet, BFC, 250 N push, stiffness -20 %, damping -10 %.
duration: 5.0
# The paper's simulator has regularized (stick-slip) friction: Drake's lagged model with
# v_s = 1e-4 m/s, the largest tolerance tried (1e-2, 1e-3, 1e-4) that keeps the three
# hold stands still (slip under 2 mm in 10 s); docs/results/contacts.md, "Tangential contact models".
# That is the default tolerance (DEFAULT_STICTION_TOLERANCE); `--set
# plant.stiction_tolerance=1e-3` changes it, `--set plant.friction_model=stiction` gives
# the SAP plant of the earlier results.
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
stabilizer: !BalanceForceConfig
  q_com: [1.0e4, 1.0, 3.0e4, 1.0]
  q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
  p_contact: 1.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
# The feet-damping baseline that `bfc-drake compare` runs instead of the BFC: the
# best of `bfc-drake tune` on this scenario without model error (docs/results/paper_scenarios.md, "Baseline tuning grid"):
# explicit DCM gains k_p = 10, k_i = 10, k_d = 0.5, A_cop = 0.01 (mc_rtc's HRP-4 value),
# at its best torque-layer λ = 50 (55.8 mm; 58.4 at λ = 100, 63.3 at λ = 200).
baseline: {gains_mode: explicit, k_p: 10.0, k_i: 10.0, k_d: 0.5, A_cop: [0.01, 0.01],
           passivity_lambda: 50.0}
# The torque layer (eq. 24): the paper gives no λ. The BFC's sweep on this scenario:
# λ = 50: 66.9 mm max CoM error, 100: 56.9, 150: 52.8, 200: 50.6, 300: 50.7 with the
# feet slipping, 500: falls at 1.3 s (docs/results/paper_scenarios.md, "Torque-layer λ").
torque: {passivity_lambda: 200.0}
