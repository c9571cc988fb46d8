"""The state of one reference frame: the prepared scene's camera and lights, the raster,
and every triangle drawn so far (with what shading needs to find its mesh and corners)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..assets import Prepared
from ..assets.textures import Texture
from ..scene import Material, Scene, transforms
from .lighting import EyeLights, eye_lights
from .raster import Raster
from .texturing import Texturing


@dataclass
class EyeMesh:
    """One mesh in eye space, as shading needs it."""

    pe: np.ndarray  # (V, 3) positions
    ne: np.ndarray  # (V, 3) normals (not unit)
    colors: np.ndarray | None  # (V, 4) vertex colours
    faces: np.ndarray  # (F, 3) vertex indices
    front_m: Material
    back_m: Material
    # gouraud / flat: the (front, back) lit (F, 3, 7) rows at each face's corners
    lit: tuple[np.ndarray, np.ndarray] | None


@dataclass
class DeferredFrame:
    """Built by :meth:`start`, filled mesh by mesh in draw order, then :meth:`finish`-ed.
    Deferred: the raster keeps each sample's triangle id, and shading comes after every
    triangle is in, by those ids."""

    prepared: Prepared
    scene: Scene
    view: np.ndarray
    proj: np.ndarray
    lights: EyeLights
    raster: Raster
    texturing: Texturing
    meshes: dict[int, EyeMesh] = field(default_factory=dict)
    textures: dict[int, Texture] = field(default_factory=dict)  # textured meshes only
    # per triangle (global id = index): mesh index, facing, (mesh, face, corner weights)
    tri_mesh: list[int] = field(default_factory=list)
    tri_front: list[bool] = field(default_factory=list)
    corners: list[tuple[int, int, np.ndarray]] = field(default_factory=list)
    pending: list = field(default_factory=list)  # transparent: (tid, window coords, 1/w)
    mask_margin: np.ndarray | None = None  # per pixel: min |alpha − cutoff| of mask tests
    tri_mesh_a: np.ndarray | None = None  # tri_mesh and tri_front as arrays, once finished
    tri_front_a: np.ndarray | None = None

    @classmethod
    def start(cls, prepared: Prepared, lod: str) -> DeferredFrame:
        """An empty frame of the ``prepared`` scene; ``lod`` as in render_reference."""
        scene = prepared.scene
        r = scene.render
        view = transforms.view_matrix(scene.camera)
        proj = transforms.projection_matrix(scene.camera, r.width / r.height)
        return cls(prepared, scene, view, proj, eye_lights(prepared, view),
                   Raster(r.width, r.height, r.msaa, r.depth_test, r.depth_write),
                   Texturing(lod), mask_margin=np.full((r.height, r.width), np.inf))

    def add_triangle(self, mi: int, fi: int, front: bool, win: np.ndarray, inv_w: np.ndarray,
                     uv: np.ndarray | None, weights: np.ndarray) -> int:
        """Record a clipped piece of face ``fi`` of mesh ``mi``; ``weights``: its corners as
        weights of the face's corners.  Returns its global triangle id."""
        tid = len(self.tri_mesh)
        self.tri_mesh.append(mi)
        self.tri_front.append(front)
        self.corners.append((mi, fi, weights))
        self.texturing.add(win, inv_w, uv, weights)
        return tid

    def finish(self) -> None:
        """Every triangle is in: the per-triangle lists become arrays."""
        self.tri_mesh_a = np.asarray(self.tri_mesh, np.int64)
        self.tri_front_a = np.asarray(self.tri_front, bool)
        self.texturing.freeze()
