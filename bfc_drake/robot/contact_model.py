"""Kelvin–Voigt contact numbers (paper Table I) <-> Drake hydroelastic parameters.

Each contact is a set of open rigid surface patches on the sole or palm pressing into
its own compliant hydroelastic half space (docs/modelling_notes.md §9).
For a half space the pressure is E·depth/slab at every point of the patch, so

    k_z = E·A_patch/slab                      (normal stiffness, N/m)
    k_rot = Σ_polygons k_poly·r²              (rotational stiffness, N·m/rad)

where the sum runs over the contact polygons Drake builds (one per patch triangle
with the `polygon` representation, whose force acts at the triangle centroid; the
exact area integral with `triangle`). SAP damps linearly, c = (τ_patch + τ_half +
δt)·k: the relaxation times of both geometries add, and the implicit step adds
about k·δt (docs/modelling_notes.md §10). We put the whole relaxation time on the half space.

With the `regularized` friction model (Drake's `lagged` approximation) the normal
force is Hunt–Crossley, per contact polygon (SapHuntCrossleyConstraint):

    f_n = (f_e0 + δt·k·ẋ)₊ (1 + d·ẋ)₊,   so   ∂f_n/∂ẋ |_(ẋ=0) = δt·k + d·f_n,

with f_e0 = k·x the elastic force of the previous step. The dissipation d (s/m) of
each contact's half space is chosen so that this linearized damping, at the
contact's static load f_n, equals Table I's K_f,d: d = (c − δt·k)/f_n
(`hunt_crossley_dissipation`). A rigid patch against a compliant half space takes
the half space's d (`GetCombinedHuntCrossleyDissipation`). The rotational damping
then follows from the same d: about an axis, Σ_cells (δt·k_cell + d·f_cell)·r²,
which under the static (uniform) pressure f_cell = f_n·k_cell/k_z is
δt·k_rot + d·f_n·k_rot/k_z = c·k_rot/k_z: the same c/k ratio as SAP's linear
Kelvin–Voigt damping. Unlike SAP's, it scales with the load: it grows on the
polygons the CoP moves towards and vanishes on those that unload.

Tangential directions and yaw have no spring in Drake: friction holds them (SAP
stiction is near rigid; the regularized model lets them creep at
v_t = v_s·s, s/√(1 + s²) = ‖f_t‖/(μ f_n)). `ContactStiffness` reports them as
`inf`; the controller's model uses the normal values there, as the paper's
isotropic Table I does.

Pure numpy: no Drake systems here.
"""

import dataclasses as dc
from pathlib import Path

import numpy as np

from bfc_drake.math.constants import GRAVITY
from bfc_drake.math.so3 import skew
from bfc_drake.resources import MESH_DIR
from bfc_drake.robot.patch_meshes import face_mesh

# The face meshes (`models/meshes/`, by kind) are made for the humanoid's faces, a
# 0.23 × 0.13 m sole and a 0.105 × 0.135 m palm (`models/tools/make_model.py`).
# The corner layouts (docs/results/performance.md, "Contact tessellation"): four 2 × 2 cm patches centred on
# the corners of the sole or palm. `corners` (the default): 1 × 1 cells
# (2 triangles a patch), the four patches in one mesh per face (one geometry pair per
# contact); k_z as before, k_pitch 0.13 % and k_roll 0.39 % lower on a sole (0.60 % /
# 0.36 % on a palm) than `corners_2x2`, the earlier default (four meshes of
# 2 × 2 cells, 8 triangles each), at about half its plant step. The others were tried.
# A face of another size gets these meshes made for it (`patch_meshes.face_mesh`).
CORNER_FACE_MESHES = {
    "corners": {"sole": "sole_corners_1x1", "palm": "palm_corners_1x1"},
    "corners_2x2_merged": {"sole": "sole_corners_2x2", "palm": "palm_corners_2x2"},
}
CORNER_PATCH_MESHES = {  # one mesh per patch, placed at each corner
    "corners_1x1_patches": "patch_2cm_1x1.obj",
    "corners_2x1": "patch_2cm_2x1.obj",
    "corners_2x2": "patch_2cm_2x2.obj",
}
FLAT_MESH = {"sole": "sole_flat_8x4", "palm": "palm_flat_4x4"}
DEFAULT_SLAB_THICKNESS = 0.05


@dc.dataclass(frozen=True)
class Patch:
    """One rigid patch: an OBJ mesh placed at `offset` (x, y) in the contact frame."""

    mesh: Path
    offset: tuple[float, float]


def patch_layout(kind: str, layout: str, size: tuple[float, float]) -> list[Patch]:
    """The patches of a `sole` or `palm` face of `size` (x, y in the contact frame, m) for a
    layout: `corners` (and its finer `corners_2x1`, `corners_2x2`) or `flat`. The size
    places the patches of the layouts of one mesh per patch at the face's corners, and
    sizes the meshes of one mesh per face (`patch_meshes.face_mesh`)."""
    if layout in CORNER_FACE_MESHES:
        return [Patch(face_mesh(CORNER_FACE_MESHES[layout][kind], size), (0.0, 0.0))]
    if layout in CORNER_PATCH_MESHES:
        hx, hy = size[0] / 2, size[1] / 2
        return [
            Patch(MESH_DIR / CORNER_PATCH_MESHES[layout], (sx * hx, sy * hy))
            for sx in (1, -1)
            for sy in (1, -1)
        ]
    if layout == "flat":
        return [Patch(face_mesh(FLAT_MESH[kind], size), (0.0, 0.0))]
    raise ValueError(f"unknown contact layout '{layout}'")


def read_obj_triangles(path: Path) -> np.ndarray:
    """Triangles of an OBJ file as an (n, 3, 3) array of vertex positions."""
    verts, tris = [], []
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(v) for v in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(p.split("/")[0]) - 1 for p in parts[1:]]
            for k in range(1, len(idx) - 1):  # fan-triangulate polygons
                tris.append([idx[0], idx[k], idx[k + 1]])
    v = np.asarray(verts)
    return v[np.asarray(tris)]


def _patch_triangles(patches: list[Patch]) -> np.ndarray:
    out = []
    for p in patches:
        tri = read_obj_triangles(p.mesh).copy()
        tri[:, :, 0] += p.offset[0]
        tri[:, :, 1] += p.offset[1]
        out.append(tri)
    return np.concatenate(out)


def _triangle_areas_centroids(tri: np.ndarray):
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    areas = 0.5 * np.abs(np.cross(e1, e2)[:, 2])
    return areas, tri.mean(axis=1)


def patch_area(patches: list[Patch]) -> float:
    areas, _ = _triangle_areas_centroids(_patch_triangles(patches))
    return float(areas.sum())


@dc.dataclass(frozen=True)
class HydroelasticParameters:
    """What Drake is given for one contact."""

    hydroelastic_modulus: float  # Pa, of the compliant half space
    slab_thickness: float  # m
    relaxation_time_half_space: float  # s
    relaxation_time_patch: float  # s
    friction: float
    # `regularized` friction model only (Drake's `lagged`): Hunt–Crossley
    # dissipation of the half space (s/m), the static load it was calibrated at (N)
    # and the stiction tolerance (m/s).
    hunt_crossley_dissipation: float | None = None
    static_load: float | None = None
    stiction_tolerance: float | None = None


@dc.dataclass(frozen=True)
class ContactStiffness:
    """The 6-D stiffness and damping a contact actually gets, in its contact frame.

    Order (x, y, z) for forces and (roll, pitch, yaw) for torques. `inf` marks the
    directions held by friction (no spring in Drake).
    """

    linear_stiffness: np.ndarray  # N/m
    linear_damping: np.ndarray  # N·s/m
    angular_stiffness: np.ndarray  # N·m/rad
    angular_damping: np.ndarray  # N·m·s/rad
    patch_area: float  # m²
    # Regularized friction: the viscous slope μ·f_n/v_s of the friction law at the
    # static load (N·s/m), the creep resistance of x and y. None with stiction.
    creep_damping: float | None = None

    def as_dict(self) -> dict:
        def clean(a):
            return [None if not np.isfinite(x) else float(x) for x in a]

        return {
            "linear_stiffness": clean(self.linear_stiffness),
            "linear_damping": clean(self.linear_damping),
            "angular_stiffness": clean(self.angular_stiffness),
            "angular_damping": clean(self.angular_damping),
            "patch_area": self.patch_area,
            "creep_damping": self.creep_damping,
        }


def hydroelastic_parameters(
    stiffness: float,
    damping: float,
    patches: list[Patch],
    time_step: float,
    friction: float = 1.0,
    slab_thickness: float = DEFAULT_SLAB_THICKNESS,
    modulus_calibration: float = 1.0,
    static_load: float | None = None,
    stiction_tolerance: float | None = None,
) -> HydroelasticParameters:
    """Map a normal stiffness (N/m) and damping (N·s/m) to hydroelastic numbers.

    `modulus_calibration` multiplies E if a plant measurement shows the formula off.
    With a `stiction_tolerance` (the `regularized` friction model) the damping is
    Hunt–Crossley, calibrated at `static_load` (`hunt_crossley_dissipation`).
    """
    if stiffness <= 0 or damping <= 0:
        raise ValueError("stiffness and damping must be positive")
    area = patch_area(patches)
    tau = damping / stiffness - time_step  # SAP adds k·δt by itself
    if tau <= 0:
        raise ValueError(
            f"damping {damping} N·s/m is below what SAP adds by itself at δt = {time_step} s "
            f"({stiffness * time_step} N·s/m)"
        )
    return HydroelasticParameters(
        hydroelastic_modulus=modulus_calibration * stiffness * slab_thickness / area,
        slab_thickness=slab_thickness,
        relaxation_time_half_space=tau,
        relaxation_time_patch=0.0,
        friction=friction,
        hunt_crossley_dissipation=None if stiction_tolerance is None else hunt_crossley_dissipation(
            stiffness, damping, time_step, static_load),
        static_load=None if stiction_tolerance is None else static_load,
        stiction_tolerance=stiction_tolerance,
    )


def hunt_crossley_dissipation(stiffness: float, damping: float, time_step: float,
                              static_load: float) -> float:
    """Hunt–Crossley d (s/m) whose linearized normal damping at `static_load` is `damping`.

    Drake's `lagged` model gives f_n = (f_e0 + δt·k·ẋ)₊(1 + d·ẋ)₊, so
    ∂f_n/∂ẋ = δt·k + d·f_n at the static load: d = (c − δt·k)/f_n (Table I K_f,d = c).
    """
    if static_load <= 0:
        raise ValueError(f"static load must be positive to calibrate Hunt–Crossley, got {static_load}")
    d = (damping - time_step * stiffness) / static_load
    if d <= 0:
        raise ValueError(
            f"damping {damping} N·s/m is below what the implicit step adds by itself at "
            f"δt = {time_step} s ({stiffness * time_step} N·s/m)"
        )
    return d


def effective_stiffness(
    params: HydroelasticParameters,
    patches: list[Patch],
    time_step: float,
    representation: str = "polygon",
) -> ContactStiffness:
    """The stiffness and damping Drake gives this contact (predicted, contact frame).

    The rotational stiffness is taken about the contact-frame origin, at the contact
    plane; with `polygon`, each triangle's force acts at its centroid. The damping
    is SAP's (τ + δt)·k or, with Hunt–Crossley dissipation d, δt·k + d·f_n·k/k_z at
    the static load f_n (see the module docstring).
    """
    tri = _patch_triangles(patches)
    areas, cent = _triangle_areas_centroids(tri)
    pressure_per_depth = params.hydroelastic_modulus / params.slab_thickness  # Pa/m
    kz = pressure_per_depth * areas.sum()
    if representation == "polygon":
        k_roll = pressure_per_depth * np.sum(areas * cent[:, 1] ** 2)
        k_pitch = pressure_per_depth * np.sum(areas * cent[:, 0] ** 2)
    elif representation == "triangle":
        # Exact second moments of area of each triangle (about the contact origin).
        k_roll = pressure_per_depth * sum(_second_moment(t, 1) for t in tri)
        k_pitch = pressure_per_depth * sum(_second_moment(t, 0) for t in tri)
    else:
        raise ValueError(f"unknown representation '{representation}'")
    if params.hunt_crossley_dissipation is None:
        tau = params.relaxation_time_half_space + params.relaxation_time_patch + time_step
        creep = None
    else:
        tau = time_step + params.hunt_crossley_dissipation * params.static_load / kz
        creep = params.friction * params.static_load / params.stiction_tolerance
    inf = np.inf
    return ContactStiffness(
        linear_stiffness=np.array([inf, inf, kz]),
        linear_damping=np.array([inf, inf, tau * kz]),
        angular_stiffness=np.array([k_roll, k_pitch, inf]),
        angular_damping=np.array([tau * k_roll, tau * k_pitch, inf]),
        patch_area=float(areas.sum()),
        creep_damping=creep,
    )


def _second_moment(t: np.ndarray, axis: int) -> float:
    """∫ coord_axis² dA over a triangle (exact, quadratic quadrature)."""
    area = 0.5 * abs(np.cross(t[1] - t[0], t[2] - t[0])[2])
    a, b, c = t[0, axis], t[1, axis], t[2, axis]
    return area / 6.0 * (a * a + b * b + c * c + a * b + b * c + c * a)


def controller_stiffness_matrices(
    actual: ContactStiffness,
    stiffness_error: float = 0.0,
    damping_error: float = 0.0,
    rotational_stiffness_error: float | None = None,
    rotational_damping_error: float | None = None,
    tangential_ratio: float = 1.0,
) -> dict[str, np.ndarray]:
    """The 3×3 matrices K_f,p, K_f,d, K_t,p, K_t,d the controller believes (eqs. 4–5).

    Directions held by friction (x, y, yaw) have no spring in the plant. They take
    `tangential_ratio` times the normal value (linear) or times roll + pitch (yaw):
    1 reproduces Table I's isotropic numbers; a large ratio says what Drake's
    stiction does, a near-rigid tangential contact. Then each is scaled by
    (1 − error), paper §V.
    """
    rse = stiffness_error if rotational_stiffness_error is None else rotational_stiffness_error
    rde = damping_error if rotational_damping_error is None else rotational_damping_error

    def fill(v, fallback):
        v = np.array(v, dtype=float)
        v[~np.isfinite(v)] = fallback
        return v

    r = tangential_ratio
    yaw = 0.5 if r == 1.0 else 1.0  # Table I: yaw as roll/pitch; rigid: the polar moment
    kf = fill(actual.linear_stiffness, r * actual.linear_stiffness[2])
    cf = fill(actual.linear_damping, r * actual.linear_damping[2])
    kt = fill(actual.angular_stiffness, r * yaw * actual.angular_stiffness[:2].sum())
    ct = fill(actual.angular_damping, r * yaw * actual.angular_damping[:2].sum())
    return {
        "K_fp": np.diag(kf * (1 - stiffness_error)),
        "K_fd": np.diag(cf * (1 - damping_error)),
        "K_tp": np.diag(kt * (1 - rse)),
        "K_td": np.diag(ct * (1 - rde)),
    }


def static_normal_forces(mass, com, positions, normals, g=GRAVITY) -> np.ndarray:
    """Least-norm contact wrenches that hold the robot still: their normal parts.

    Used to preload each contact by its static deflection at t = 0, and as the
    static load at which the regularized model's dissipation is calibrated.
    """
    n = len(positions)
    A = np.zeros((6, 6 * n))
    for k, p in enumerate(positions):
        r = np.asarray(p) - com
        A[:3, 6 * k:6 * k + 3] = np.eye(3)
        A[3:, 6 * k:6 * k + 3] = skew(r)
        A[3:, 6 * k + 3:6 * k + 6] = np.eye(3)
    b = np.concatenate([[0, 0, mass * g], np.zeros(3)])
    w = np.linalg.lstsq(A, b, rcond=None)[0]
    return np.array([w[6 * k:6 * k + 3] @ normals[k] for k in range(n)])


def static_rotational_margin(
    contact_positions: np.ndarray,
    normals: np.ndarray,
    k_normal: np.ndarray,
    k_roll: np.ndarray,
    k_pitch: np.ndarray,
    com: np.ndarray,
    mass: float,
    g: float = GRAVITY,
) -> dict[str, float]:
    """Σ k_rot about the point below the CoM, against m·g·h, for roll and pitch.

    A rigid robot on springs is statically stable about an axis if the stance's
    rotational stiffness exceeds m·g·h_com (the inverted-pendulum destabilizing
    stiffness). Contacts with horizontal normals add nothing here (friction).
    Returns the stiffness about x and y, m·g·h, and the ratios.
    """
    ground = np.array([com[0], com[1], 0.0])
    kx = ky = 0.0
    for p, n, kn, kr, kp in zip(contact_positions, normals, k_normal, k_roll, k_pitch, strict=True):
        vertical = abs(n[2])
        r = np.asarray(p) - ground
        kx += vertical * (kr + kn * r[1] ** 2)
        ky += vertical * (kp + kn * r[0] ** 2)
    mgh = mass * g * (com[2] - ground[2])
    return {"k_roll": kx, "k_pitch": ky, "mgh": mgh, "roll_ratio": kx / mgh, "pitch_ratio": ky / mgh}
