"""Visual meshes the replay can draw: a model's STL visuals as OBJ files.

Drake's Meshcat draws OBJ, glTF and DAE meshes and skips STL ones with a warning, so the
replay of a model whose visuals are STL (G1's and TALOS's in `example-robot-data`) would
show the contact pads and no robot. `obj_visuals(text, resolve)` rewrites every
`<visual>` mesh of a URDF or SDFormat text whose file is STL to an OBJ file made from it
(with trimesh), written once into the folder of made meshes (the design cache's
`meshes/`, `patch_meshes.mesh_folders`) under a name keyed by the STL file's content, and
named by its `file://` URI. Only illustration geometry changes: the plant's dynamics
and contacts do not read `<visual>` elements.
"""

import hashlib
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

from bfc_drake.robot.patch_meshes import mesh_folders, write_made_mesh


def _visual_mesh_uris(root: ET.Element):
    """(element, attribute or None) of every `<visual>` mesh file: URDF `<mesh filename>`,
    SDFormat `<mesh><uri>` (attribute None: the element's text)."""
    for visual in root.iter("visual"):
        for mesh in visual.iter("mesh"):
            if mesh.get("filename") is not None:
                yield mesh, "filename"
            uri = mesh.find("uri")
            if uri is not None and uri.text:
                yield uri, None


def _is_stl(uri: str) -> bool:
    return uri.strip().lower().endswith(".stl")


def has_stl_visuals(text: str) -> bool:
    """Whether the model `text` has a `<visual>` mesh in an STL file."""
    root = ET.fromstring(text)
    return any(_is_stl(e.get(a) if a else e.text) for e, a in _visual_mesh_uris(root))


def obj_mesh(stl: Path) -> Path:
    """The OBJ file made from `stl` (module docstring): one already made for the same
    content, else converted now."""
    data = Path(stl).read_bytes()
    name = f"{Path(stl).stem}_{hashlib.sha256(data).hexdigest()[:16]}"
    for folder in mesh_folders():
        if (folder / f"{name}.obj").is_file():
            return folder / f"{name}.obj"
    import trimesh  # noqa: PLC0415 - only for a model with STL visuals

    mesh = trimesh.load(stl, file_type="stl", force="mesh")
    # No normals: an STL has facet normals only, which the viewer recomputes; half the size.
    return write_made_mesh(name, mesh.export(file_type="obj", include_normals=False))


def obj_visuals(text: str, resolve: Callable[[str], Path]) -> str:
    """The model `text` with its STL `<visual>` meshes replaced by OBJ files (module
    docstring); `resolve` maps a mesh URI of the model (`package://...`, a relative path)
    to its file. Raises OSError for an STL file that cannot be read."""
    root = ET.fromstring(text)
    changed = False
    for element, attribute in list(_visual_mesh_uris(root)):
        uri = element.get(attribute) if attribute else element.text
        if not _is_stl(uri):
            continue
        obj = obj_mesh(resolve(uri.strip())).resolve().as_uri()  # file://: a string model has no folder
        if attribute:
            element.set(attribute, obj)
        else:
            element.text = obj
        changed = True
    return ET.tostring(root, encoding="unicode") if changed else text
