"""The robot: a robot as data, its presets, posture and reach, and its contacts' numbers.

`record` (`Robot`, `ContactSpec`: the model file, the floating base, the contacts, the
posture seed; `Robot.add_to(plant)`), `model_text` (the model's text as it is parsed:
tags dropped, joints locked), `presets` (the YAML presets of `bfc_drake/robots/`, a
scenario's `robot.preset`), `posture` (the seed's q and the initial posture's inverse
kinematics), `reach` (the kinematic reach), `humanoid` (the humanoid preset under its
former module names, for the tests and the studies), `contact_model` (Table I's
Kelvin–Voigt numbers <-> Drake's hydroelastic parameters, the patch layouts; pure numpy)
and `patch_meshes` (the patch meshes of a face of any size).
Imports only `bfc_drake.math`, `bfc_drake.resources` and `bfc_drake.design_cache` (where
the patch meshes of a face of its own size go, `patch_meshes`).
"""
