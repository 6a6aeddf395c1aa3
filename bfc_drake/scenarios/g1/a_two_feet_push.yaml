# Scenario (a) on Unitree G1: its two-feet stand (stand_two_feet.yaml: the preset g1, the
# contacts, the posture, the torque layer's λ) pushed forward at the pelvis for 0.1 s at
# 0.5 s, with (a)'s model error (stiffness -20 %, damping -10 %) and F/T noise.
#
# The push is scaled to the same fraction of G1's capture-point limit as (a)'s 250 N is of
# the humanoid's: the impulse over m·ω·d (the linear inverted pendulum's instantaneous limit,
# d the CoM's distance to the support polygon's edge along the push;
# bfc_drake/batch/capture_limit.py): the humanoid 25 N·s / (77.0 · 3.546 · 0.115) = 0.796;
# G1 (33.4 kg, CoM 0.66 m, soles 0.17 m long: d = 0.085 m) 0.796 · 33.44 · 3.855 · 0.085
# = 8.72 N·s, 87.2 N over 0.1 s.
base: stand_two_feet.yaml
name: g1_a_two_feet_push
description: Scenario (a) on Unitree G1 - two feet, BFC, an 87.2 N push (0.80 of the capture-point limit, as (a)'s 250 N), stiffness -20 %, damping -10 %.
pushes:
- {body: pelvis, force: [87.2, 0.0, 0.0], start: 0.5, duration: 0.1}
