"""Shadows in float64, exactly: a shadowed light (``lights[i].shadow``) reaches a point when
the segment from the point to it (a ray, for a directional light) crosses no triangle of a
mesh that casts (the meshes of the opaque pass: the GPU's shadow-map rule, gpu/passes/shadow.py).
This is what a shadow map approximates: the hard shadow, no filter, no bias.  The GPU's maps
differ from it along shadow edges (over about the filter's width in map texels) and where a
map's resolution cannot tell a caster from its receiver; the tests compare outside that band."""

from __future__ import annotations

import numpy as np

from ..assets import Prepared

CHUNK = 256  # points tested against every triangle at once (memory: CHUNK × triangles)
EPS = 1e-6  # of the segment's length: what touches the point itself (its own face) is no occluder


def occluders(prepared: Prepared, view: np.ndarray) -> np.ndarray:
    """The casting meshes' triangles in eye space, (T, 3, 3) float64."""
    scene, tris = prepared.scene, []
    for i, (mesh, g) in enumerate(zip(scene.meshes, prepared.geometry, strict=True)):
        md = g.data
        alpha = 1.0 if md.colors is None else float(md.colors[:, 3].min())
        if scene.transparency != "none" and min(float(prepared.opacity[i]), alpha) < 1:
            continue
        mv = view @ mesh.transform.to_matrix()
        pe = md.positions @ mv[:3, :3].T + mv[:3, 3]
        tris.append(pe[md.faces])
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def visible(tris: np.ndarray, p: np.ndarray, to_light: np.ndarray, directional: bool
            ) -> np.ndarray:
    """(k,) 1.0 where nothing of ``tris`` lies between points ``p`` (k, 3) and the light
    (``to_light``: the vector to it, or the unit direction for a directional light), else 0.0
    (Möller–Trumbore, both faces)."""
    out = np.ones(len(p))
    if not len(tris) or not len(p):
        return out
    a, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    top = np.inf if directional else 1.0
    scale = np.maximum(np.abs(p).max(1), 1.0) if directional else np.ones(len(p))
    for s in range(0, len(p), CHUNK):
        d = to_light[s:s + CHUNK, None, :]  # (k, 1, 3)
        o = p[s:s + CHUNK, None, :]
        h = np.cross(d, e2[None])  # (k, T, 3)
        det = (e1[None] * h).sum(2)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        t0 = o - a[None]
        u = (t0 * h).sum(2) * inv
        q = np.cross(t0, e1[None])
        v = (d * q).sum(2) * inv
        t = (e2[None] * q).sum(2) * inv
        near = EPS * (scale[s:s + CHUNK, None] if directional else 1.0)
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > near) & (t < top - EPS)
        out[s:s + CHUNK][hit.any(1)] = 0.0
    return out
