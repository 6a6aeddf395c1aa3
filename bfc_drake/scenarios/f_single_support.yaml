# Scenario (f): single support on (a)'s stance, with the BFC along a moving
# reference whose contact set changes (paper §VI: "adding or removing a contact in a
# statically stable trajectory is possible using this method"). The CoM moves over the
# left foot in 1.5 s; the right foot is unloaded over 1 s, leaves the reduced model,
# rises 3 cm and stays up 2 s; it comes down at most 0.1 m/s, its touch-down is detected
# from its F/T reading and its position, it joins the model where it was measured and is
# reloaded over 1 s; then the CoM returns. The paper's noise and model error, as in (a).
base: d_weight_shift.yaml
name: f_single_support
description: Scenario (f) - (a)'s stance, the CoM over the left foot, the right foot lifted 3 cm for 2 s and put back.
duration: 13.7
motion:
  start: 0.5
  profile: minimum_snap
  # The least-norm split gives each foot half the lateral force and the torque the CoM's
  # path needs, whatever its load: a foot nearly unloaded in double support reaches its
  # friction and CoP limits. So the CoM goes to 95 % in two segments (the second slow),
  # the right foot is removed there, and the CoM is centred over the left foot (100 %)
  # in single support only; the same back.
  keyframes:
  - {name: near_left, toward: LF, fraction: 0.8, duration: 1.5}
  - {name: over_left, toward: LF, fraction: 0.95, duration: 1.5, hold: 1.7}
  - {name: centred_left, toward: LF, fraction: 1.0, duration: 0.5, hold: 1.0}
  - {name: over_left_again, toward: LF, fraction: 0.95, duration: 0.5, hold: 2.8}
  - {name: leaving_left, toward: LF, fraction: 0.8, duration: 1.5}
  - {name: back, duration: 1.5}
  contacts:
  - {name: lift_right, contact: RF, action: remove, at: 3.6, ramp: 1.0, switch: 0.1, height: 0.03, travel: 0.5}
  # The join's floor 20 N, about what the free foot presses at its touch-down (10-30 N): with
  # the default 10 N the join unloads the foot from 30 N to 5 N, where 3 N of lateral force
  # is its friction limit.
  - {name: place_right, contact: RF, action: add, at: 7.3, travel: 1.5, seek: 0.01, switch: 0.1, ramp: 1.0,
     floor: 20.0}
  # The free foot presses with its task's stiffness (10 rad/s) through the whole body's
  # inertia: 1 cm below the site gives it 10-20 N; 10 N held 20 ms is 10 sigma of the F/T noise.
  touch_down: {touch_force: 10.0, release_force: 4.0}
# The CoM position weight 3e5 ((d): 1e5): with 1e5 the CoM lags 8.4 mm in y at 95 % and the
# error reaches 10.0 mm as the right foot leaves (docs/results/scenario_f.md, "Scenario (f)").
stabilizer: !BalanceForceConfig
  q_com: [3.0e5, 1.0, 3.0e4, 1.0]
  q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
  p_contact: 1.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
# (d)'s light-contact settings (split_load, torque.reference_leak) are inherited: the right
# foot, at 20-30 N at 95 %, no longer slides before its removal (docs/results/scenario_f.md, "Scenario (f)").
