# Scenario (a) on near-rigid pads: k = 1e6 N/m, c = 1e4 N·s/m per foot (critical
# damping is about 2·sqrt(k·38 kg) = 1.2e4). The feet-damping baseline is known to
# balance there; this is the check that the baseline is implemented right before it
# is judged on the soft pads of scenario (a). Same push, noise and model error.
name: a_two_feet_push_rigid
description: Scenario (a) on near-rigid pads (k = 1e6 N/m), where the feet-damping baseline is known to work.
duration: 5.0
time_step: 0.001
control_period: 0.001
# The 2 x 2-cell corner patches (8 triangles each), as before issue 9: on the SAP
# (stiction) plant the tangential near-rigid compliance of stiction grows as the
# number of contact polygons falls (SAP regularizes each polygon's friction), so the
# stands and the near-rigid pads keep the finer layout (docs/results.md, "Performance").
contact_layout: corners_2x2
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 1000000.0, damping: 10000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 1000000.0, damping: 10000.0}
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
# best of `bfc-drake tune` on this scenario without model error (docs/results.md):
# explicit DCM gains k_p = 10, k_i = 10, k_d = 0.5, A_cop = 0.01 (mc_rtc's HRP-4 value),
# at its best torque-layer λ = 50 (55.8 mm; 58.4 at λ = 100, 63.3 at λ = 200).
baseline: {gains_mode: explicit, k_p: 10.0, k_i: 10.0, k_d: 0.5, A_cop: [0.01, 0.01],
           passivity_lambda: 50.0}
# The torque layer (eq. 24): the paper gives no λ. The BFC's sweep on this scenario:
# λ = 50: 66.9 mm max CoM error, 100: 56.9, 150: 52.8, 200: 50.6, 300: 50.7 with the
# feet slipping, 500: falls at 1.3 s (docs/results.md).
torque: {passivity_lambda: 200.0}
