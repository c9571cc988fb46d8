"""Shading of fragments: the lighting equation per fragment (phong) or the interpolated lit
corners (gouraud, flat), the texture, fog; and the alpha_mode mask test the rasteriser asks."""

from __future__ import annotations

import numpy as np

from ..scene import Material, Mesh, Scene
from .fog import apply_fog
from .frame import DeferredFrame, EyeMesh
from .lighting import EyeLights, lit_both, lit_rows
from .texturing import apply_texture


def corner_lighting(scene: Scene, lights: EyeLights, em: EyeMesh,
                    mesh: Mesh) -> tuple[np.ndarray, np.ndarray] | None:
    """Lit colours where shading is not per fragment: per vertex (gouraud), or per face
    (flat: at the provoking last vertex with ``profile = gl``, else at the centroid with the
    face normal); (front, back) (F, 3, 7) rows at the face corners.  None for phong."""
    shading, pe, ne, cols, faces = scene.render.shading, em.pe, em.ne, em.colors, em.faces
    if shading == "gouraud":
        lit = lit_both(scene, lights, pe, ne, cols, em.front_m, em.back_m, mesh)
        return lit[0][faces], lit[1][faces]  # (F, 3, 7) each
    if shading != "flat":
        return None
    tri_p = pe[faces]
    if scene.is_gl:
        sp, sn = tri_p[:, 2], ne[faces[:, 2]]
        sc = None if cols is None else cols[faces[:, 2]]
    else:
        sp = tri_p.mean(1)
        sn = np.cross(tri_p[:, 1] - tri_p[:, 0], tri_p[:, 2] - tri_p[:, 0])
        sc = None if cols is None else cols[faces].mean(1)
    fl = lit_both(scene, lights, sp, sn, sc, em.front_m, em.back_m, mesh)
    return np.repeat(fl[0][:, None], 3, 1), np.repeat(fl[1][:, None], 3, 1)


def _sides(scene: Scene, mi: int, front: np.ndarray) -> tuple[np.ndarray, Material, Material]:
    """Which fragments of mesh mi use the front material (all unless two-sided), and the
    front and back materials."""
    m = scene.meshes[mi]
    two = scene.mesh_two_side(m)
    return np.asarray(front) | (not two), scene.material_of(m.material), \
        scene.material_of(m.back_material or m.material)


def masked(frame: DeferredFrame, mi: int) -> bool:
    """Whether mesh mi's fragments take the alpha_mode mask test (textured, mask material)."""
    m = frame.scene.meshes[mi]
    return mi in frame.textures and "mask" in (
        frame.scene.material_of(m.material).alpha_mode,
        frame.scene.material_of(m.back_material or m.material).alpha_mode)


def mask_keep(frame: DeferredFrame, tid: int, rows: np.ndarray, cols: np.ndarray,
              bary: np.ndarray) -> np.ndarray:
    """alpha_mode mask: fragments whose alpha (material or vertex, times texel) is at least
    the cutoff (the GPU's test in mesh.wgsl apply_texture).  Notes the margin per pixel."""
    if not len(rows):
        return np.zeros(0, bool)
    mi = frame.tri_mesh[tid]
    tids = np.full(len(rows), tid)
    t = frame.texturing.texel(frame.textures[mi], tids, rows, cols, bary)
    fr, fm, bm = _sides(frame.scene, mi, np.full(len(rows), frame.tri_front[tid]))
    alpha = np.where(fr, fm.opacity, bm.opacity)
    em = frame.meshes[mi]
    if em.colors is not None:
        f = em.faces[frame.corners[tid][1]]
        wts = bary @ frame.corners[tid][2]
        alpha = wts @ em.colors[f, 3]
    a = alpha * t[:, 3]
    cut = np.where(fr, fm.alpha_cutoff, bm.alpha_cutoff)
    mode_mask = np.where(fr, fm.alpha_mode == "mask", bm.alpha_mode == "mask")
    np.minimum.at(frame.mask_margin, (rows, cols), np.where(mode_mask, np.abs(a - cut), np.inf))
    return ~mode_mask | (a >= cut)


def _phong(frame: DeferredFrame, em: EyeMesh, f: np.ndarray, wk: np.ndarray, p: np.ndarray,
           fr: np.ndarray) -> np.ndarray:
    """(k, 7) lit rows per fragment: the equation at the interpolated point, normal and
    vertex colour, with the back material and reversed normal on back faces."""
    n = (em.ne[f] * wk).sum(1)
    vc = None if em.colors is None else (em.colors[f] * wk).sum(1)
    res = np.zeros((len(p), 7))
    for side, mat, sign in ((fr, em.front_m, 1.0), (~fr, em.back_m, -1.0)):
        if side.any():
            res[side] = lit_rows(frame.scene, frame.lights, p[side], sign * n[side],
                                 None if vc is None else vc[side], mat)
    return res


def _shade_mesh(frame: DeferredFrame, mi: int, tids: np.ndarray, face_idx: np.ndarray,
                fronts: np.ndarray, wts: np.ndarray, bary: np.ndarray, rows: np.ndarray,
                cols_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """RGBA (unfogged) and eye depth of fragments of one mesh; ``wts``: their weights of the
    original face corners."""
    scene, em = frame.scene, frame.meshes[mi]
    f = em.faces[face_idx]
    wk = wts[:, :, None]
    p = (em.pe[f] * wk).sum(1)
    two = scene.mesh_two_side(scene.meshes[mi])
    fr = fronts if two else np.ones(len(tids), bool)
    if scene.render.shading == "phong":
        res = _phong(frame, em, f, wk, p, fr)
    else:
        front_c = (em.lit[0][face_idx] * wk).sum(1)
        back_c = (em.lit[1][face_idx] * wk).sum(1)
        res = np.where(fr[:, None], front_c, back_c)
    if mi in frame.textures:  # mesh.wgsl apply_texture
        t = frame.texturing.texel(frame.textures[mi], tids, rows, cols_px, bary)
        res = apply_texture(res, t, fr, em.front_m, em.back_m, scene.clamp_color)
    return res[:, :4], -p[:, 2]


def shade(frame: DeferredFrame, tids: np.ndarray, bary: np.ndarray, rows: np.ndarray,
          cols_px: np.ndarray) -> np.ndarray:
    """Lit, fogged RGBA of triangles ``tids`` at perspective-correct barycentrics, at
    window pixels (rows, cols_px)."""
    out = np.zeros((len(tids), 4))
    if not len(tids):
        return out
    # corner weights of each clipped piece, mapped back onto the original triangle corners
    cw = np.stack([frame.corners[t][2] for t in tids])  # (k, 3 piece corners, 3 orig corners)
    wts = np.einsum("kp,kpo->ko", bary, cw)
    face_idx = np.array([frame.corners[t][1] for t in tids])
    meshes = frame.tri_mesh_a[tids]
    fronts = frame.tri_front_a[tids]
    eye_z = np.zeros(len(tids))
    for mi in np.unique(meshes):
        k = meshes == mi
        out[k], eye_z[k] = _shade_mesh(frame, mi, tids[k], face_idx[k], fronts[k], wts[k],
                                       bary[k], rows[k], cols_px[k])
    apply_fog(frame.scene, out, eye_z)
    return out
