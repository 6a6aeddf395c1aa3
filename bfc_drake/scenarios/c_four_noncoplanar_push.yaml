# Scenario (c), paper §V.B: feet on the floor, the right hand on a table, the left hand
# on a panel inclined 45° (non-coplanar contacts), Table I (c) stiffness and damping,
# balance-force controller with the controller's stiffness 20 % low and damping 10 %
# low, F/T noise as in (a). Pushes of 200 N at t = 0.5 s and 250 N at t = 2.5 s, 0.1 s
# each, along +x at the base. Q as in §V.B for scenario (c).
# Statically stable (see stand_four_noncoplanar.yaml and tests/test_static_stability.py).
name: c_four_noncoplanar_push
description: Scenario (c) - right hand on a table, left hand on a 45° panel, BFC, 200 N and 250 N pushes.
duration: 4.0
# The paper's simulator has regularized (stick-slip) friction: Drake's lagged model with
# v_s = 1e-4 m/s, the largest tolerance tried (1e-2, 1e-3, 1e-4) that keeps the three
# hold stands still (slip under 2 mm in 10 s); docs/results/contacts.md, "Tangential contact models".
# That is the default tolerance (DEFAULT_STICTION_TOLERANCE); `--set
# plant.stiction_tolerance=1e-3` changes it, `--set plant.friction_model=stiction` gives
# the SAP plant of the earlier results.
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
stabilizer: !BalanceForceConfig
  q_com: [1.0e5, 1.0, 1.0e4, 1.0]
  q_contact: [1.0e4, 1.0, 1000.0, 1.0]
  p_contact: 1.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
torque: {passivity_lambda: 200.0, reference_leak: 20.0}
