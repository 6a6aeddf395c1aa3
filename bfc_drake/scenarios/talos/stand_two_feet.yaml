# TALOS (robot preset talos, 90.5 kg with its four contact plates) half-sitting on both
# feet under scenario (a)'s balance-force controller, model error and F/T noise, without
# the push (a variant of ../a_two_feet_push.yaml).
#
# Contact stiffness from the soles' pitch stiffness: TALOS's sole (0.21 m long) gives the
# two feet 2·k·(l/2)² against m·g·h = 90.5·9.81·0.88 = 781 N·m/rad; 5.0e4 N/m gives
# 1103 N·m/rad, +41 % (the humanoid's stand: +35 %, JVRC-1's +45 %); its static deflection
# is 8.9 mm. Damping 1400 N·s/m: the damping ratio c/(2·sqrt(k·m/2)) 0.47, the humanoid's.
#
# The torque layer's λ 100 ((a)'s: 200), as G1's: at 200 the loop has a 170 Hz oscillation of
# the left arm's shoulder and elbow joints (at their 44.6, 22.3 and 17.9 N·m limits) and the
# hip rolls (to their 160 N·m), under the hold stabilizer (which falls within 2 s: friction
# ratio above 1, contact lost) and the BFC alike (which stands 5 s, CoM 1.8 mm, friction 0.63).
# At 100 and 50 it is gone; measured over 2 s (`--set torque.passivity_lambda=...`): the BFC
# CoM error 0.2 / 0.3 mm, friction 0.18 / 0.16, the hold 1.1 / 1.0 mm. (a)'s BFC gains kept.
base: ../a_two_feet_push.yaml
name: talos_stand_two_feet
description: TALOS half-sitting on both feet, BFC, no push, stiffness -20 %, damping -10 %.
robot: {preset: talos}
contacts:
- {name: RF, support: floor, position: [0.0, -0.085, 0.0], stiffness: 50000.0, damping: 1400.0}
- {name: LF, support: floor, position: [0.0, 0.085, 0.0], stiffness: 50000.0, damping: 1400.0}
# The CoM over the soles' centres, 0.88 m up (the seed, the model's half-sitting, has its CoM
# 0.879 m above the soles, 5.5 mm ahead of their centres; feet at its +-0.085 m).
initial:
  com: [0.0, 0.0, 0.88]
pushes: []
torque: {passivity_lambda: 100.0}
