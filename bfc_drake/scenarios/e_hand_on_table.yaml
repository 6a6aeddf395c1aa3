# Scenario (e): (b)'s table and contacts, but the right hand starts 5 cm above
# the table. It comes down at most 0.1 m/s, its touch-down is detected from its F/T reading
# and its position, it joins the reduced model where it was measured and takes 20 % of the
# weight over 1 s; a 200 N push along +x; then the hand is unloaded over 1 s, leaves the
# model and rises 5 cm. The paper's noise and model error (stiffness -20 %, damping -10 %).
base: b_four_table_push.yaml
name: e_hand_on_table
description: Scenario (e) - (b)'s stance, the right hand put down on the table from 5 cm, loaded to 20 % of the weight, pushed, unloaded and lifted.
duration: 10.0
# Without (b)'s 5-degree base bias: the free hand's world task and the touch-down's position
# check read the estimated pose, and the bias puts the estimated hand about 4 cm (0.45 m
# lever) from the true one (docs/results/scenario_e.md, "Scenario (e)").
estimation: {base_rpy_bias_deg: [0.0, 0.0, 0.0]}
# (b)'s contacts; the right hand's yaw about the table's normal is left to the IK: with its
# palm held flat and yawed as (b)'s, no posture within the joint limits lifts it 5 cm
# (4.5 cm is the highest; `robot.humanoid.solve_initial_posture`).
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 4000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 25000.0, damping: 3000.0}
- {name: RH, support: table, position: [0.40, -0.25, 0.75], stiffness: 20000.0, damping: 4000.0, free_yaw: true}
- {name: LH, support: table, position: [0.40, 0.25, 0.75], stiffness: 10000.0, damping: 4000.0}
pushes:
- {body: pelvis, force: [200.0, 0.0, 0.0], start: 4.8, duration: 0.1}
# The internal-force regulator anchored at the reference's wrenches, and ankle torques
# weighted 1e4 in the split, as (d) and (f).
internal_forces: {mode: regulated}
split_weights: [1.0e4, 1.0e4, 1.0, 1.0e4, 1.0e4, 1.0e4]
# Light contacts as (d) (bfc/load_weighted_split.py): the hand joining and leaving, and the
# feet and the left hand of the three-contact stance, are asked tangential force by their
# loads, and the torque layer's reference relaxes at 50 /s ((b): 20). With them (e) stands
# (it slid LF and LH, CoM 12.2 mm off; docs/results/scenario_e.md, "Scenario (e)").
split_load: {threshold: 0.9, input_power: 2.0}
# The torque layer's lambda 100 ((b): 200): with 200 the three-contact stance (before the
# touch-down, after the lift) chatters sideways at about 90 Hz, the left foot at friction 0.85;
# with 100, 0.22 (docs/results/scenario_e.md, "Scenario (e)").
torque: {passivity_lambda: 100.0, reference_leak: 50.0}
motion:
  start: 0.1
  profile: minimum_snap
  # 20 % of the weight on a hand 0.33 m in front of the CoM needs the CoM forward: at (b)'s
  # CoM the feet, 5 cm behind it, cannot balance its pitch moment and the split leaves the
  # left hand at 2.6 N (friction 1.17 in the reference: refused at build). Straight forward,
  # the three contacts left while the hand is up (a statically determinate triangle) unload
  # the left foot to 8.5 N; 5 cm forward and 2 cm left, it keeps 110 N, and with the hand
  # at 20 % every contact keeps at least 49 N (docs/results/scenario_e.md, "Scenario (e)").
  keyframes:
  - {name: lean_forward, offset: [0.05, 0.02, 0.0], duration: 1.5, hold: 6.3}
  - {name: back, duration: 1.5}
  contacts:
  - {name: place_hand, contact: RH, action: add, at: 1.7, height: 0.05, travel: 1.5, seek: 0.01, switch: 0.1,
     ramp: 1.0, load: 0.2}
  # Unloaded to 20 N before its switch (10 N by default): at 6-10 N its lateral force reaches
  # 0.78 of its normal force.
  - {name: lift_hand, contact: RH, action: remove, at: 5.8, ramp: 1.0, switch: 0.1, height: 0.05, travel: 1.0,
     floor: 20.0}
  touch_down: {touch_force: 10.0, release_force: 4.0}
# (b)'s weights with the CoM position weight 3e5 ((b): 1e4), as (f): with 1e4 the CoM lags
# 10.7 mm in the three-contact stance (docs/results/scenario_e.md, "Scenario (e)").
stabilizer: !BalanceForceConfig
  q_com: [3.0e5, 100.0, 3.0e4, 100.0]
  q_contact: [3.0e4, 100.0, 3.0e4, 100.0]
  p_contact: 1.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
