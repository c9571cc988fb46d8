"""render_reference: the frame's steps, in order."""

from __future__ import annotations

import time

import numpy as np

from ..assets import prepare
from ..image import Image, to_8bit
from ..scene import Scene
from .composite import collect_fragments, composite_exact, depth_complexity
from .frame import DeferredFrame
from .meshes import draw_mesh
from .shading import shade


def render_reference(scene: Scene | dict | str, lod: str = "quad") -> Image:
    """The exact image of ``scene`` in float64.  ``lod``: how texture LOD derivatives are
    taken, ``quad`` (differences across 2×2 pixel quads, as the GPU) or ``analytic``."""
    t0 = time.perf_counter()
    frame = DeferredFrame.start(prepare(scene), lod)
    for mi, mesh in enumerate(frame.scene.meshes):
        draw_mesh(frame, mi, mesh)  # opaque triangles rasterised, transparent ones kept
    frame.finish()
    hdr_px = resolve(frame, shade_samples(frame))
    layers = np.zeros(hdr_px.shape[:2], np.int64)  # transparent depth complexity per pixel
    if frame.pending:
        hdr_px, layers = composite_transparent(frame, hdr_px)
    return _image(frame, hdr_px, layers, t0)


def shade_samples(frame: DeferredFrame) -> np.ndarray:
    """(samples, H, W, 4): every covered sample shaded, the background elsewhere."""
    ras, r = frame.raster, frame.scene.render
    hdr = np.zeros((len(ras.offsets), r.height, r.width, 4))
    hdr[:] = frame.scene.background
    sel = np.nonzero(ras.tri >= 0)
    hdr[sel] = shade(frame, ras.tri[sel], ras.bary[sel], sel[1], sel[2])
    return hdr


def resolve(frame: DeferredFrame, hdr: np.ndarray) -> np.ndarray:
    """The pixels: the mean of the colour samples (the bookkeeping sample left out)."""
    samples = hdr[: frame.raster.n_color]
    if not frame.scene.render.hdr:  # an 8-bit target stores every sample clamped to [0, 1]
        samples = np.clip(samples, 0.0, 1.0)
    return samples.mean(0)


def composite_transparent(frame: DeferredFrame,
                          hdr_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The transparent fragments shaded and composited exactly over the opaque pixels; also
    their count per pixel."""
    frags = collect_fragments(frame.raster, frame.pending, frame.corners)
    layers = depth_complexity(frags, *hdr_px.shape[:2])
    frags["rgba"] = shade(frame, frags["tid"], frags["bary"], frags["row"], frags["col"])
    # an 8-bit framebuffer holds the opaque image clamped to [0, 1] before anything is
    # composited over it; a float one holds it as computed
    under = hdr_px if frame.scene.render.hdr else np.clip(hdr_px, 0.0, 1.0)
    return composite_exact(frags, under), layers


def _image(frame: DeferredFrame, hdr_px: np.ndarray, layers: np.ndarray, t0: float) -> Image:
    """The Image with its bookkeeping (see the package docstring)."""
    ras, scene, tri_mesh = frame.raster, frame.scene, frame.tri_mesh_a
    centre = ras.tri[-1]
    mesh_id = np.where(centre >= 0, tri_mesh[np.maximum(centre, 0)] if len(tri_mesh) else -1, -1)
    color = to_8bit(hdr_px, scene.output)
    depth = ras.depth[-1].astype(np.float32) if scene.render.depth else None
    info = {"adapter": "reference (float64 numpy)", "mesh_id": mesh_id,
            "edge_distance": ras.edge[-1], "transparent_edge_distance": ras.transparent_edge,
            "mask_margin": frame.mask_margin,
            "transparent_fragments": int(layers.sum()), "depth_complexity": layers,
            "ms": {"total": 1e3 * (time.perf_counter() - t0)}}
    return Image(color, hdr_px, depth, info, scene)
