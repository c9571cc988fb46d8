"""Vertex normals from faces (the lecture's normalised sum, or area- or angle-weighted), and the
weld that gives a file's triangle soup the adjacency they need.  Numbers only: the leaf that
geometry.py (primitives, inline meshes, files) and obj.py (OBJ parts) share."""

from __future__ import annotations

import numpy as np


def face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Un-normalised face normals (length = twice the area); zero for degenerate faces."""
    p = positions[faces]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def unit(v: np.ndarray) -> np.ndarray:
    """Normalise rows; zero rows stay zero (never NaN)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _polygon_sum(positions, faces, polygons) -> np.ndarray | None:
    """face_sum over polygons: ``polygons`` (F,) numbers the polygon each triangle belongs to.
    A polygon's normal is the unit sum of its triangles' area vectors (the vector area, which
    only depends on the polygon's boundary: Newell's normal, whatever the triangulation); each
    vertex adds it once, however many of the polygon's triangles touch the vertex.  None when
    every triangle is a polygon of its own (then the triangle sum is the same sum)."""
    if polygons is None:
        return None
    _, poly = np.unique(np.asarray(polygons, np.int64), return_inverse=True)
    poly = poly.reshape(-1)
    if poly.max(initial=-1) + 1 == len(faces):
        return None
    area = np.zeros((int(poly.max()) + 1, 3))
    np.add.at(area, poly, face_normals(positions, faces))
    n_poly = len(area)
    pairs = np.unique(faces.reshape(-1) * n_poly + np.repeat(poly, 3))  # (vertex, polygon)
    acc = np.zeros_like(positions)
    np.add.at(acc, pairs // n_poly, unit(area)[pairs % n_poly])
    return unit(acc)


def vertex_normals(positions: np.ndarray, faces: np.ndarray, mode: str = "face_sum",
                   polygons: np.ndarray | None = None):
    """N_v = Σ w_i N_i / |Σ w_i N_i| over the faces around each vertex.

    ``face_sum``: w_i = 1 on unit face normals (the lecture's formula), over the polygons when
    ``polygons`` (per triangle, the number of the polygon it is part of) is given, so a quad
    counts once; ``area``: area-weighted; ``angle``: weighted by the face's corner angle at the
    vertex (both on the triangles)."""
    if mode == "face_sum" and (summed := _polygon_sum(positions, faces, polygons)) is not None:
        return summed
    fn = face_normals(positions, faces)
    un = unit(fn)
    acc = np.zeros_like(positions)
    if mode == "face_sum":
        for k in range(3):
            np.add.at(acc, faces[:, k], un)
    elif mode == "area":
        for k in range(3):
            np.add.at(acc, faces[:, k], fn)
    elif mode == "angle":
        p = positions[faces]
        for k in range(3):
            a = unit(p[:, (k + 1) % 3] - p[:, k])
            b = unit(p[:, (k + 2) % 3] - p[:, k])
            ang = np.arccos(np.clip((a * b).sum(1), -1, 1))
            np.add.at(acc, faces[:, k], un * ang[:, None])
    else:
        raise ValueError(f"unknown normal mode {mode!r}")
    return unit(acc)


def weld(pos, faces, colors, uv, normal_mode: str, polygons=None):
    """Vertex normals need adjacency: corners at the same point (and colour) are welded (STL
    stores every triangle's corners separately).  With texture coordinates the normals are
    computed on the welded mesh (``normal_mode``; auto: face_sum), then vertices are split
    again where their texture coordinates differ, so UV seams keep smooth normals
    (``polygons``: per face, its polygon, for face_sum; faces keep their order).
    (pos, normals or None, faces, colors, uv)."""
    key = pos if colors is None else np.c_[pos, colors]
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    wf = inverse.reshape(-1)[faces]
    wpos, wcol = pos[first], None if colors is None else colors[first]
    if uv is None:
        return wpos, None, wf, wcol, None
    nrm = vertex_normals(wpos, wf, "face_sum" if normal_mode == "auto" else normal_mode,
                         polygons)
    corner = np.c_[wf.reshape(-1), uv[faces.reshape(-1)]]
    _, first2, inverse2 = np.unique(corner, axis=0, return_index=True, return_inverse=True)
    rows = wf.reshape(-1)[first2]
    cols = None if wcol is None else wcol[rows]
    return (wpos[rows], nrm[rows], inverse2.reshape(faces.shape), cols,
            uv[faces.reshape(-1)[first2]])
