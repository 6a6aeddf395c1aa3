# PAL Robotics' TALOS, as the PyPI package `example-robot-data` ships it
# (robots/talos_data/robots/talos_reduced_box.urdf: the reduced model, its sole collisions
# boxes; the pip extra `robots`). 90.3 kg, 32 revolute joints: 6 per leg, 2 in the torso,
# 2 in the head, 7 per arm and one gripper joint per hand (its other finger joints fixed,
# with mimic tags).
model: package://example-robot-data/robots/talos_data/robots/talos_reduced_box.urdf
# The URDF's URLs name the package `example-robot-data`: the wheel's data folder
# cmeel.prefix/share/example-robot-data/ (mapped by the distribution's files).
distribution_packages: {example-robot-data: example-robot-data}
pip_extra: robots
# The URDF's root link (the pelvis), made floating by Drake.
base_body: base_link
# Drake refuses the mimic tags on the grippers' fixed finger joints (a mimic tag needs a
# single-degree-of-freedom joint), and makes the others coupler constraints (SAP only).
drop_mimic_tags: true
# The collisions are STL meshes and the soles' boxes; the project's pads are the contact
# geometry.
drop_collisions: true
# Fixed at their zero angle: the head, the grippers and the torso (torso_1 yaw, torso_2
# pitch): the project's reduced model takes the base (the pelvis) as the whole upper body.
# With the torso free (actuated, 28 joints, 78 N·m each) both torso joints swing at about
# 166 Hz at their limits (std 71 and 67 N·m; torso_2's static torque 4 N·m), with the hip
# rolls: the hold stand loses both feet's contact within 2 s, the BFC stand stays up 2 s
# but with CoM error 1.6 mm and friction 0.56 (locked: 0.2 mm, 0.18), as JVRC-1's waist
# did at 170 Hz.
locked_joints: [torso_1_joint, torso_2_joint, head_1_joint, head_2_joint,
                gripper_left_joint, gripper_right_joint]
# The URDF's transmissions are Gazebo's, not Drake's: the project actuates the legs and the
# arms (26 joints) with the URDF's effort limits: hip yaw 100 N·m, hip roll and pitch 160,
# knee 300, ankle pitch 160, ankle roll 100; shoulder 44.6 and 22.3, arm yaw and elbow
# 17.9, wrist 3, 6.6 and 6.6.
actuated_joints: [leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint,
                  leg_right_5_joint, leg_right_6_joint,
                  leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
                  leg_left_5_joint, leg_left_6_joint,
                  arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
                  arm_right_5_joint, arm_right_6_joint, arm_right_7_joint,
                  arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint,
                  arm_left_5_joint, arm_left_6_joint, arm_left_7_joint]
# Each contact is a contact plate welded to its limb (the weld is the F/T sensor;
# robot/record.py), 5 mm, 0.05 kg: the robot is 90.5 kg with its four plates.
plate_mass: 0.05
plate_thickness: 0.005
# The faces, measured on the model's own geometry:
# - sole: the collision box of `leg_*_6_link`, size 0.21 x 0.13 x 0.02 m at z = -0.1 m
#   (talos_reduced_box.urdf): its bottom face at z = -0.11 m, centred under the ankle.
# - palm: the gripper base's one flat outer side face (meshes/gripper/base_link.STL in
#   `gripper_*_base_link`): the plane x = -0.057 m, y in [-0.036, 0.036], z in [-0.046,
#   -0.014] (14.6 cm²): 0.072 x 0.032 m centred at z = -0.030 m, its normal along the
#   link's -x; the contact frame's z along the link's +x (pitch 90 degrees), its x along the
#   link's -z. (The end face below carries the fingers. The right gripper is turned 180
#   degrees about the forearm from the left one, so this face is the back of the left hand
#   and the front of the right one in the half-sitting posture.)
# frame_pose: x, y, z (m), roll, pitch, yaw (deg) of the contact frame on the limb.
contacts:
  - {name: RF, kind: sole, side: r, limb: leg_right_6_link, body: R_SOLE_PLATE, frame: RF_contact,
     weld: R_SOLE_FT, size: [0.21, 0.13], frame_pose: [0.0, 0.0, -0.11, 0, 0, 0]}
  - {name: LF, kind: sole, side: l, limb: leg_left_6_link, body: L_SOLE_PLATE, frame: LF_contact,
     weld: L_SOLE_FT, size: [0.21, 0.13], frame_pose: [0.0, 0.0, -0.11, 0, 0, 0]}
  - {name: RH, kind: palm, side: r, limb: gripper_right_base_link, body: R_PALM_PLATE, frame: RH_contact,
     weld: R_PALM_FT, size: [0.032, 0.072], frame_pose: [-0.057, 0.0, -0.030, 0, 90, 0]}
  - {name: LH, kind: palm, side: l, limb: gripper_left_base_link, body: L_PALM_PLATE, frame: LH_contact,
     weld: L_PALM_FT, size: [0.032, 0.072], frame_pose: [-0.057, 0.0, -0.030, 0, 90, 0]}
# The joints' names put the side in the middle (leg_left_1_joint, arm_right_4_joint): the
# seed names them with `{side}`. The right side's yaw and roll joints take the opposite
# angle: legs 1 (hip yaw), 2 (hip roll), 6 (ankle roll), arms 1, 2, 3 (the limits are
# mirrored: arm_left_1_joint in [-1.571, 0.524], arm_right_1_joint in [-0.524, 1.571]).
side_prefixes: {r: right, l: left}
mirrored_side: r
mirrored_joints: ["leg_{side}_1_", "leg_{side}_2_", "leg_{side}_6_",
                  "arm_{side}_1_", "arm_{side}_2_", "arm_{side}_3_"]
# The model's half-sitting posture (rad; srdf/talos.srdf, group_state half_sitting): the
# inverse kinematics' seed and the posture reference.
posture_seed:
  "leg_{side}_3_joint": -0.411354
  "leg_{side}_4_joint": 0.859395
  "leg_{side}_5_joint": -0.448041
  "arm_{side}_1_joint": 0.25847
  "arm_{side}_2_joint": 0.173046
  "arm_{side}_4_joint": -0.525366
  "arm_{side}_7_joint": 0.1
# An arm reaching forward to a support: the seed of a palm contact's arm (the shoulder
# pitch is arm 4's neighbour, arm 3 yaw; the elbow arm 4).
reaching_arm:
  "arm_{side}_2_joint": 0.1
  "arm_{side}_4_joint": -0.6
