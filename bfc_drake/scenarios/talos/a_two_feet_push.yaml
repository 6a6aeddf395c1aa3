# Scenario (a) on TALOS: its two-feet stand (stand_two_feet.yaml: the preset talos, the
# contacts, the posture, the torque layer's λ) pushed forward at the pelvis (base_link) for
# 0.1 s at 0.5 s, with (a)'s model error (stiffness -20 %, damping -10 %) and F/T noise.
#
# The push is scaled to the same fraction of TALOS's capture-point limit as (a)'s 250 N is of
# the humanoid's: the impulse over m·ω·d (the linear inverted pendulum's instantaneous limit,
# d the CoM's distance to the support polygon's edge along the push;
# bfc_drake/batch/capture_limit.py): the humanoid 25 N·s / (77.0 · 3.546 · 0.115) = 0.796;
# TALOS (90.5 kg, CoM 0.88 m, soles 0.21 m long: d = 0.105 m) 0.796 · 90.47 · 3.339 · 0.105
# = 25.2 N·s, 252 N over 0.1 s.
base: stand_two_feet.yaml
name: talos_a_two_feet_push
description: Scenario (a) on TALOS - two feet, BFC, a 252 N push (0.80 of the capture-point limit, as (a)'s 250 N), stiffness -20 %, damping -10 %.
pushes:
- {body: base_link, force: [252.0, 0.0, 0.0], start: 0.5, duration: 0.1}
