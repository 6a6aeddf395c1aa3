# Unitree G1 (29 degrees of freedom, revision 1.0), as the PyPI package
# `example-robot-data` ships it (robots/g1_description/urdf/g1_29dof_rev_1_0.urdf and its
# STL meshes; the pip extra `robots`). 33.3 kg, 29 revolute joints: 6 per leg, 3 in the
# waist, 7 per arm; the head and the rubber hands are fixed links.
model: package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
# The URDF's URLs name the package `example-robot-data`: the wheel's data folder
# cmeel.prefix/share/example-robot-data/ (its package.xml names another package,
# example_robot_descriptions, so the folder is mapped by the distribution's files).
distribution_packages: {example-robot-data: example-robot-data}
pip_extra: robots
# The URDF's root link, made floating by Drake.
base_body: pelvis
# The model's collisions are its STL link meshes and four 5 mm spheres under each foot;
# the project's pads are the contact geometry.
drop_collisions: true
# Fixed at their zero angle: the waist (yaw, roll, pitch). The project's reduced model
# takes the base (the pelvis) as the upper body, as the humanoid's is. With the waist free
# (actuated, 29 joints) the stand falls under the hold stabilizer (1.28 s) and the BFC
# (0.77 s) alike: from 5 ms the waist pitch (35 N·m, under the 6.8 kg torso; its static
# torque is 1 to 4 N·m) and the hip pitches swing against each other at about 160 Hz,
# saturated (std 34 and 84 N·m), as JVRC-1's waist did at 170 Hz.
locked_joints: [waist_yaw_joint, waist_roll_joint, waist_pitch_joint]
# The URDF has no transmissions: the project actuates the legs and the arms (26 joints),
# each with the URDF's effort limit: hip pitch and yaw 88 N·m, hip roll and knee 139,
# ankle pitch and roll 35, shoulders, elbow and wrist roll 25, wrist pitch and yaw 5.
actuated_joints: [right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint,
                  right_ankle_pitch_joint, right_ankle_roll_joint,
                  left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint,
                  left_ankle_pitch_joint, left_ankle_roll_joint,
                  right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint,
                  right_elbow_joint, right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint,
                  left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint,
                  left_elbow_joint, left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint]
# Each sole is a contact plate welded to the ankle roll link (the weld is the F/T sensor;
# robot/record.py), 5 mm, 0.05 kg: the robot is 33.4 kg with its two plates.
plate_mass: 0.05
plate_thickness: 0.005
# The sole, measured on the model's own foot contacts: the four collision spheres of
# `*_ankle_roll_link`, radius 0.005 m, centred at (-0.05, +-0.025, -0.03) (heel) and
# (0.12, +-0.03, -0.03) (toe) in the link frame. The face is the rectangle between the
# sphere centres' x, x in [-0.05, 0.12], and their outer edges' common y, y in [-0.03,
# 0.03]: 0.17 x 0.06 m, centred at x = 0.035 m, at the spheres' bottom z = -0.035 m.
# No palms: the model's hands are rubber balls (`*_rubber_hand`, a mesh with no flat face
# and no hand collision), so the preset has no hand contact.
# frame_pose: x, y, z (m), roll, pitch, yaw (deg) of the contact frame on the limb.
contacts:
  - {name: RF, kind: sole, side: r, limb: right_ankle_roll_link, body: R_SOLE_PLATE, frame: RF_contact,
     weld: R_SOLE_FT, size: [0.17, 0.06], frame_pose: [0.035, 0.0, -0.035, 0, 0, 0]}
  - {name: LF, kind: sole, side: l, limb: left_ankle_roll_link, body: L_SOLE_PLATE, frame: LF_contact,
     weld: L_SOLE_FT, size: [0.17, 0.06], frame_pose: [0.035, 0.0, -0.035, 0, 0, 0]}
# The joints' names are <side prefix><suffix>; the right side's roll and yaw joints take
# the opposite angle (the limits are mirrored: right_hip_roll_joint in [-2.967, 0.524],
# left_hip_roll_joint in [-0.524, 2.967]).
side_prefixes: {r: right_, l: left_}
mirrored_side: r
mirrored_joints: [roll, yaw]
# A half-sitting posture (rad), by joint suffix: the inverse kinematics' seed and the
# posture reference (the knee bent 0.7 rad like the humanoid's; the arms hanging a little
# out and bent).
posture_seed:
  hip_pitch_joint: -0.35
  knee_joint: 0.70
  ankle_pitch_joint: -0.35
  shoulder_roll_joint: 0.2
  elbow_joint: 0.6
