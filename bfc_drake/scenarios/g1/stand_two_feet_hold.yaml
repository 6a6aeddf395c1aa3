# Unitree G1 (robot preset g1) half-sitting on both feet under the hold stabilizer, the
# stance and contacts of stand_two_feet.yaml (its stiffness and damping are explained
# there): the foundation check of the robot's plant, whole-body QP and torque layer (the torque
# layer's λ 100 of stand_two_feet.yaml). Measured over 2 s: stood, CoM error max 1.3 mm, min
# CoP margin 30 mm, friction ratio 0.03.
base: stand_two_feet.yaml
name: g1_stand_two_feet_hold
description: Unitree G1 half-sitting on both feet, hold stabilizer, no push.
model_error: {stiffness: 0.0, damping: 0.0}
sensor_noise: {force_std: 0.0, torque_std: 0.0}
stabilizer: !HoldConfig {kp: 400.0, kd: 40.0, kp_rot: 400.0, kd_rot: 40.0}
