# Unitree G1 (robot preset g1, 33.4 kg with its two contact plates) half-sitting on both
# feet under scenario (a)'s balance-force controller, model error and F/T noise, without
# the push (a variant of ../a_two_feet_push.yaml).
#
# Contact stiffness from the soles' pitch stiffness: G1's sole (0.17 m long) gives the
# two feet 2·k·(l/2)² against m·g·h = 33.4·9.81·0.66 = 216.5 N·m/rad; 2.1e4 N/m gives
# 303 N·m/rad, +40 % (the humanoid's stand: +35 %, JVRC-1's +45 %); its static deflection
# is 7.8 mm. Damping 560 N·s/m: the damping ratio c/(2·sqrt(k·m/2)) 0.47, the humanoid's.
#
# The torque layer's λ 100 ((a)'s: 200): at 200 the hold stabilizer and the BFC alike
# (with (a)'s gains) have a 170 Hz hip-pitch oscillation from the first ticks, both hip
# pitches swinging to their 88 N·m limit (std 64 N·m; their static torque is 2 N·m); the
# BFC stand then slides (regulated, p_contact 300 or 30) or falls at 4.8 s ((a)'s
# p_contact 1). At 100 and 50 it is gone (hold: std 0.1 N·m). Measured on this stand
# (`--set torque.passivity_lambda=... --set stabilizer.p_contact=...`): λ 100 with (a)'s
# p_contact 1 stands with CoM error 0.8 mm (λ 50: 1.7 mm); p_contact 100 and 300 stand
# too (2.9 / 3.6 mm), so (a)'s 1 is kept. The hip rolls' torque varies by 17 N·m (std)
# with (a)'s F/T noise (σ 1 N: 0.6 % of G1's load per foot, the humanoid's 0.25 %), by
# 0.03 N·m without it.
base: ../a_two_feet_push.yaml
name: g1_stand_two_feet
description: Unitree G1 half-sitting on both feet, BFC, no push, stiffness -20 %, damping -10 %.
robot: {preset: g1}
contacts:
- {name: RF, support: floor, position: [0.0, -0.1185, 0.0], stiffness: 21000.0, damping: 560.0}
- {name: LF, support: floor, position: [0.0, 0.1185, 0.0], stiffness: 21000.0, damping: 560.0}
# The CoM over the soles' centres, 0.66 m up (the seed's CoM is 0.666 m above the soles,
# 6 mm behind their centres; feet at the seed's +-0.1185 m).
initial:
  com: [0.0, 0.0, 0.66]
pushes: []
torque: {passivity_lambda: 100.0}
