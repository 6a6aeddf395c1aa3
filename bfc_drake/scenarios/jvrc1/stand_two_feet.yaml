# JVRC-1 (robot preset jvrc1, 62.6 kg with its contact plates) half-sitting on both feet
# under scenario (a)'s balance-force controller, model error and F/T noise, without the
# push (a variant of ../a_two_feet_push.yaml).
#
# Contact stiffness: not scaled down with the mass. JVRC-1's sole is 0.199 m long (the
# humanoid's 0.23 m), so a foot's pitch stiffness k·(l/2)² falls faster than the
# weight: at the humanoid's 3e4 N/m scaled by 62.6/77 (2.44e4) the two feet give
# 2·2.44e4·0.0995² = 483 N·m/rad < m·g·h = 62.6·9.81·0.80 = 491: statically unstable
# for a rigid robot. 3.6e4 N/m gives 713 N·m/rad, +45 % (the humanoid's stand: +35 %);
# its static deflection is 8.5 mm (the humanoid's 12.6 mm). The damping stays at
# 1000 N·s/m: the damping ratio c/(2·sqrt(k·m/2)) is then 0.47 (the humanoid's 0.47).
#
# The BFC's input weight p_contact 300 ((a)'s: 1): with (a)'s gains the loop has a lateral
# mode at about 125 Hz (8 control ticks): both hip rolls and both feet's lateral forces swing
# in phase, ±180 N a foot, the hip rolls saturate at the URDF's 100 N·m and the robot falls at
# 1.9 s (2.6 s without model error and noise), while the hold stabilizer on the same plant,
# whole-body QP and torque layer stands (stand_two_feet_hold.yaml). Measured with
# `--set stabilizer.p_contact=...`: 10 fails (lost contact), 100 stands at the edge (CoP margin
# -2 mm, friction 0.99), 300 and 1000 stand (CoM 0.9 / 1.1 mm, CoP margin 42 mm, friction
# 0.42 / 0.36). JVRC-1's feet and shanks are lighter than the humanoid's (the ankle links
# 1 and 1.5 kg), so the same contact-acceleration gains move them harder.
base: ../a_two_feet_push.yaml
name: jvrc1_stand_two_feet
description: JVRC-1 half-sitting on both feet, BFC, no push, stiffness -20 %, damping -10 %.
robot: {preset: jvrc1}
contacts:
- {name: RF, support: floor, position: [0.0, -0.096, 0.0], stiffness: 36000.0, damping: 1000.0}
- {name: LF, support: floor, position: [0.0, 0.096, 0.0], stiffness: 36000.0, damping: 1000.0}
# The CoM over the soles' centres, 0.80 m up: the inverse kinematics bends the knees to
# 1.05 rad (seed 0.72) and leans the waist 0.44 rad forward (the seed's CoM is 35 mm
# behind the soles' centres).
initial:
  com: [0.0, 0.0, 0.80]
pushes: []
stabilizer: !BalanceForceConfig
  q_com: [1.0e4, 1.0, 3.0e4, 1.0]
  q_contact: [3.0e4, 1.0, 3.0e4, 1.0]
  p_contact: 300.0
  w_f: [0.0, 0.0, 0.5]
  w_t: [0.5, 0.5, 0.0]
