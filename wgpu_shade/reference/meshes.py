"""Drawing a mesh: its prepared geometry and texture, moved to eye space, lit at the corners
where shading is not per fragment, then its faces clipped, culled and rasterised in draw order
(transparent ones kept for exact compositing once every opaque triangle is in)."""

from __future__ import annotations

import functools

import numpy as np

from ..assets.geometry import MeshData
from ..scene import Mesh
from .frame import DeferredFrame, EyeMesh
from .raster import clip_polygon, interpolation_w, to_window
from .shading import corner_lighting, mask_keep, masked


def is_transparent(frame: DeferredFrame, md: MeshData, index: int) -> bool:
    """Whether the mesh is composited: some opacity (material, texture, vertex) below 1."""
    if frame.scene.transparency == "none":
        return False
    vertex_alpha = 1.0 if md.colors is None else float(md.colors[:, 3].min())
    return min(float(frame.prepared.opacity[index]), vertex_alpha) < 1


def eye_mesh(frame: DeferredFrame, mesh: Mesh, md: MeshData) -> EyeMesh:
    """The mesh's vertices and normals in eye space, with its materials and corner lighting."""
    scene = frame.scene
    mv = frame.view @ mesh.transform.to_matrix()
    nm = np.linalg.inv(mv[:3, :3]).T
    pe = md.positions @ mv[:3, :3].T + mv[:3, 3]
    ne = md.normals @ nm.T
    em = EyeMesh(pe, ne, md.colors, md.faces, scene.material_of(mesh.material),
                 scene.material_of(mesh.back_material or mesh.material), None)
    em.lit = corner_lighting(scene, frame.lights, em, mesh)
    return em


def _rasterise(frame: DeferredFrame, mi: int, mesh: Mesh, md: MeshData, em: EyeMesh,
               transparent: bool) -> None:
    """Clip, cull and record every face of the mesh; rasterise the opaque pieces now."""
    r = frame.scene.render
    keep = functools.partial(mask_keep, frame) if masked(frame, mi) else None
    cull = frame.scene.mesh_cull(mesh)
    clip = np.c_[em.pe, np.ones(len(em.pe))] @ frame.proj.T
    for fi, f in enumerate(em.faces):
        attrs = np.c_[clip[f], np.eye(3)]  # carry corner weights through clipping
        for piece in clip_polygon(attrs, r.interpolation):
            win, inv_w, signed_area = to_window(piece, r.width, r.height)
            inv_w = interpolation_w(inv_w, r.interpolation)  # what the barycentrics use
            front = (signed_area > 0) == (r.front_face == "ccw")
            if (cull == "back" and not front) or (cull == "front" and front):
                continue
            tid = frame.add_triangle(mi, fi, front, win, inv_w,
                                     None if md.uv is None else md.uv[f], piece[:, 4:7])
            if transparent:
                frame.pending.append((tid, win, inv_w))
            else:
                frame.raster.triangle(win, inv_w, tid, keep)


def draw_mesh(frame: DeferredFrame, mi: int, mesh: Mesh) -> None:
    """Draw mesh ``mi`` of the frame's scene."""
    md = frame.prepared.geometry[mi].data
    transparent = is_transparent(frame, md, mi)
    if frame.prepared.textures[mi] is not None:
        frame.textures[mi] = frame.prepared.textures[mi]
    em = eye_mesh(frame, mesh, md)
    frame.meshes[mi] = em
    _rasterise(frame, mi, mesh, md, em, transparent)
