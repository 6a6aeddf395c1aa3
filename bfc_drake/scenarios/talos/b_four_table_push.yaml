# Scenario (b) on TALOS: both palms on a table 0.90 m high, 0.40 m ahead of the feet and 0.25 m
# to each side (the inverse kinematics finds a posture there; not at 0.85 m 0.35 m ahead, nor
# at 0.80 m 0.45 m ahead), (b)'s model error, F/T noise and 5° base bias, (b)'s pushes scaled as
# (a)'s push is for TALOS (252 / 250), the torque layer's lambda 100 (stand_two_feet.yaml).
# The split weighs the ankle and wrist torques 1e4 ((d)'s): with the least-norm split's
# default weights the left palm's reference torque, 2.66 N·m, needs a 1.25 rad deflection of
# its face (0.032 x 0.072 m: k_rot ~ k (l/2)^2 ~ 13 N·m/rad) and the design is refused.
#
# Status: it does not hold. Even without the pushes (regulated BFC, `--set "pushes=[]" --set
# internal_forces.mode=regulated`) both palms slide 8.7 / 9.8 mm, the right one at its face's
# edge (CoP margin -0.5 mm), and the CoM drifts 30.9 mm; with the pushes the paper's BFC slides
# both hands (friction 1.07, CoM 27.5 mm), the regulated one too (CoM 38.7 mm). The gripper
# base's side face, TALOS's only flat face at the hand (32 mm wide), is too narrow a palm for
# this stance (docs/results/robots.md, "Other robots: TALOS").
base: ../b_four_table_push.yaml
name: talos_b_four_table_push
description: Scenario (b) on TALOS - hands on a table, BFC, two pushes scaled as (a)'s, 5° base bias.
robot: {preset: talos}
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
- {name: table, kind: table, position: [0.62, 0, 0.90]}
contacts:
- {name: RF, support: floor, position: [0.0, -0.085, 0.0], stiffness: 50000.0, damping: 4000.0}
- {name: LF, support: floor, position: [0.0, 0.085, 0.0], stiffness: 42000.0, damping: 3000.0}
- {name: RH, support: table, position: [0.40, -0.25, 0.90], stiffness: 20000.0, damping: 4000.0}
- {name: LH, support: table, position: [0.40, 0.25, 0.90], stiffness: 10000.0, damping: 4000.0}
initial:
  com: [0.04, 0.0, 0.88]
pushes:
- {body: base_link, force: [202.0, 0.0, 0.0], start: 0.5, duration: 0.1}
- {body: base_link, force: [252.0, 0.0, 0.0], start: 2.5, duration: 0.1}
split_weights: [1.0e4, 1.0e4, 1.0, 1.0e4, 1.0e4, 1.0e4]
torque: {passivity_lambda: 100.0, reference_leak: 20.0}
