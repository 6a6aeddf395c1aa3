# Scenario (d): a weight shift on (a)'s stance, the BFC along a moving reference
# (paper §VI). The CoM moves 80 % of the horizontal way toward the left foot in 1.5 s,
# holds 1 s there, and returns in 1.5 s; no push. The paper's noise (σ = 1 N, 0.1 N·m) and
# model error (stiffness −20 %, damping −10 %), as in (a); everything else is (a)'s.
# The BFC's x*(t), u*(t) come from the reduced model's equilibria along the path with the
# feed-forward acceleration (bfc/motion/reference.py), its gains scheduled over them
# (bfc/motion/tvlqr.py; docs/results/moving_references.md "Moving references" for the choice).
base: a_two_feet_push.yaml
name: d_weight_shift
description: Scenario (d) - two feet, BFC along a weight shift 80 % toward the left foot and back.
duration: 6.0
pushes: []
motion:
  start: 0.5
  profile: minimum_snap
  keyframes:
  - {name: over_left, toward: LF, fraction: 0.8, duration: 1.5, hold: 1.0}
  - {name: back, duration: 1.5}
# The split: the BFC's least_norm with ankle torques weighted 1e4 (the paper's x* weighs
# them 1): the CoM offset is carried by the normal forces, the CoPs at the soles' centres.
# With the default weights (or min_friction) the reference's CoPs reach the sole's edge at
# 80 % and the ankle torques roll the feet (their roll stiffness is about 150 N·m/rad);
# docs/results/scenario_d.md, "Scenario (d)".
split_weights: [1.0e4, 1.0e4, 1.0, 1.0e4, 1.0e4, 1.0e4]
# Light contacts (bfc/load_weighted_split.py): a foot below 0.9 of the mean normal load is
# asked less tangential force, as the square of its load, by the reference's split, by the
# internal-force regulator's split of the measured net wrench, and by the LQR along the path
# (its tangential input weight times the load scale squared). At the return's onset the right
# foot carries 25 N; the least-norm splits gave it half of every lateral force.
split_load: {threshold: 0.9, input_power: 2.0}
# The internal-force regulator, anchored at the reference's wrenches along the path: with
# the paper's eq. (2) (measured wrenches) the internal force random-walks and the feet
# slide (friction 1.12 at 80 %), as in (a) (docs/results/contacts.md, "Tangential contact models").
internal_forces: {mode: regulated}
# The torque layer's reference velocity relaxes toward the measured one at 50 /s: its plain
# integral (eq. 24) kept what the whole-body QP asked of the feet while they cannot move,
# a 40-70 N lateral squeeze between them in the hold (docs/results/scenario_d.md, "Scenario (d)").
torque: {reference_leak: 50.0}
# The CoM position weight 1e5 (the paper's (a): 1e4): the CoM lags the moving reference
# by 12.8 mm at most with 1e4, 6.6 mm with 1e5 (docs/results/scenario_d.md, "Scenario (d)").
stabilizer: !BalanceForceConfig
  q_com: [1.0e5, 1.0, 3.0e4, 1.0]
  q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
  p_contact: 1.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
