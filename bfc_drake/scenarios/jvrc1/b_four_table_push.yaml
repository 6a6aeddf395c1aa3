# Scenario (b) on JVRC-1: both hands on a table, the feet on the floor (the stance of
# ../b_four_table_push.yaml), JVRC-1's BFC input weight (stand_two_feet.yaml), (b)'s model
# error, F/T noise and 5° base-orientation bias.
#
# The table is higher and nearer than the humanoid's (its top at 0.90 m, the hands 0.30 m
# ahead of the feet and 0.25 m to each side; the humanoid's at 0.75 m, 0.38 m, 0.25 m): JVRC-1's
# arms reach a palm-down table there, and the inverse kinematics finds no posture with the
# humanoid's 0.75 m, nor with 0.70-0.85 m at 0.33-0.35 m ahead (measured). The pushes are (b)'s
# 200 N and 250 N scaled as (a)'s push is (174 / 250: the same fraction of JVRC-1's
# capture-point limit on its feet).
base: ../b_four_table_push.yaml
name: jvrc1_b_four_table_push
description: Scenario (b) on JVRC-1 - hands on a table, BFC, two pushes scaled as (a)'s, 5° base bias.
robot: {preset: jvrc1}
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
- {name: table, kind: table, position: [0.52, 0, 0.90]}
contacts:
- {name: RF, support: floor, position: [0.0, -0.096, 0.0], stiffness: 36000.0, damping: 3000.0}
- {name: LF, support: floor, position: [0.0, 0.096, 0.0], stiffness: 30000.0, damping: 2500.0}
- {name: RH, support: table, position: [0.30, -0.25, 0.90], stiffness: 20000.0, damping: 4000.0}
- {name: LH, support: table, position: [0.30, 0.25, 0.90], stiffness: 10000.0, damping: 4000.0}
initial:
  com: [0.03, 0.0, 0.80]
pushes:
- {body: PELVIS_S, force: [139.0, 0.0, 0.0], start: 0.5, duration: 0.1}
- {body: PELVIS_S, force: [174.0, 0.0, 0.0], start: 2.5, duration: 0.1}
stabilizer: !BalanceForceConfig
  q_com: [1.0e4, 100.0, 3.0e4, 100.0]
  q_contact: [3.0e4, 100.0, 3.0e4, 100.0]
  p_contact: 300.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
