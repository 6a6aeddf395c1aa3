# Scenario (a) on JVRC-1: its two-feet stand (stand_two_feet.yaml: the preset jvrc1, the
# contacts, the posture, the BFC's input weight) pushed forward at the pelvis for 0.1 s at
# 0.5 s, with (a)'s model error (stiffness -20 %, damping -10 %) and F/T noise.
#
# The push is scaled to the same fraction of JVRC-1's capture-point limit as (a)'s 250 N is of
# the humanoid's: the impulse over m·ω·d (the linear inverted pendulum's instantaneous limit,
# d the CoM's distance to the support polygon's edge along the push;
# bfc_drake/batch/capture_limit.py): the humanoid 25 N·s / (77.0 · 3.546 · 0.115) = 0.796;
# JVRC-1 (62.6 kg, CoM 0.80 m, soles 0.199 m long: d = 0.0995 m) 0.796 · 62.6 · 3.502 · 0.0995
# = 17.4 N·s, 174 N over 0.1 s.
base: stand_two_feet.yaml
name: jvrc1_a_two_feet_push
description: Scenario (a) on JVRC-1 - two feet, BFC, a 174 N push (0.80 of the capture-point limit, as (a)'s 250 N), stiffness -20 %, damping -10 %.
pushes:
- {body: PELVIS_S, force: [174.0, 0.0, 0.0], start: 0.5, duration: 0.1}
