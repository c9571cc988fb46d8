"""What a draw costs, estimated before any work: the seconds of a mesh's draw in an opaque pass
on lavapipe (llvmpipe on this project's 2-core machine, shared with other work), from the
pixels it may cover, the samples, lights, spectral bins and its triangles.  It decides whether
a frame that may be stopped is submitted in chunks and what goes in each (gpu.chunks); the
chunks then scale by the time they take, so a faster or slower device changes their number,
not their length.

A point (pixel or sample) costs a fixed part and a part per light (rgb), or per bin and per
light and bin (``spectral:N``).  A mesh's pixels are those of its screen rectangle, taken as
covered once.  A triangle costs its setup, and llvmpipe shades 4×4 blocks, each partly covered
one under MSAA per sample: a triangle adds about one point at 1 sample and ten at 4, which is
what a fine mesh costs (327,680 triangles on a few hundred thousand pixels: 6× the time at
MSAA 4 as at 1).  Under Gouraud or flat shading the lighting is per vertex: about one a
triangle, three when flat.  The constants were measured here with full-screen planes (1 to 64
lights, rgb, spectral:16 and :64, 64² to 512²) and icospheres of 1,280 to 327,680 triangles."""

from __future__ import annotations

from ..scene import Scene

# seconds, measured on lavapipe here (see the module docstring)
POINT_S = 30e-9  # a shaded point, rgb, beyond its lights
LIGHT_S = 16e-9  # one light at one point, rgb
BIN_S = 250e-9  # one spectral bin at one point, beyond its lights
BIN_LIGHT_S = 7.5e-9  # one light in one spectral bin at one point
TRIANGLE_S = 0.3e-6  # a triangle's vertices, setup and binning
TRIANGLE_POINTS = (1.0, 3.0)  # points a triangle adds: at 1 sample, and per further sample
VERTEX_LIT = 2.0  # a lit vertex against a lit point


def point_s(scene: Scene) -> float:
    """Shading one point with all the scene's lights."""
    n, bins = len(scene.lights), scene.render.spectral_bins
    if bins:
        return POINT_S + bins * (BIN_S + n * BIN_LIGHT_S)
    return POINT_S + n * LIGHT_S


def draw_s(scene: Scene, pixels: float, triangles: int, samples: int) -> float:
    """One mesh's draw: ``triangles`` over ``pixels`` of the screen, ``samples`` a pixel."""
    fixed, area = draw_parts_s(scene, pixels, triangles, samples)
    return fixed + area


def draw_parts_s(scene: Scene, pixels: float, triangles: int, samples: int) -> tuple:
    """:func:`draw_s` as (what the draw costs wherever it is scissored: its vertices and
    triangle setup, vertex lighting included; what its points cost, which a scissor rectangle
    cuts in proportion to its area)."""
    lit = point_s(scene)
    points = pixels + triangles * (TRIANGLE_POINTS[0] + TRIANGLE_POINTS[1] * (samples - 1))
    vertex = 0.0
    if scene.render.shading != "phong":  # lit per vertex; a point then only interpolates
        vertex = triangles * (3 if scene.render.shading == "flat" else 1) * VERTEX_LIT * lit
        lit = POINT_S
    return triangles * TRIANGLE_S + vertex, points * lit
