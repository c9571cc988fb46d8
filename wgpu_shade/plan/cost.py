"""What a frame costs, estimated from the prepared scene before any work: the time of one opaque
pass on lavapipe (llvmpipe on this project's 2-core machine, shared), from the pixels, samples,
lights, spectral bins and triangles.  It decides whether a frame that may be stopped is
submitted in chunks, and how large the first chunk is (gpu.chunks); the chunks then adapt to
the time they take, so a faster or slower device changes only their number.

The model is an upper bound on coverage: every pixel is taken as shaded once.  llvmpipe shades
4×4 blocks, and under MSAA it shades the samples of partly covered blocks, so small triangles
cost more: the shaded samples grow from one a pixel to ``msaa`` a pixel as the triangles per
16 pixels go from 0 to 1.  A point costs a fixed part and a part per light (rgb), or per bin
and per light and bin (``spectral:N``).  Every triangle costs its setup in every pass, and under
Gouraud or flat shading its vertices their lighting.  Measured with full-screen planes and
icospheres of 1,280 to 327,680 triangles at 64² to 512² (see tests/test_timeout.py)."""

from __future__ import annotations

from dataclasses import dataclass

from ..scene import Scene

# seconds, measured on lavapipe here (see the module docstring)
POINT_S = 30e-9  # a shaded point (pixel or sample), rgb, beyond its lights
LIGHT_S = 16e-9  # one light at one point, rgb
BIN_S = 250e-9  # one spectral bin at one point, beyond its lights
BIN_LIGHT_S = 7.5e-9  # one light in one spectral bin at one point
TRIANGLE_S = 0.3e-6  # a triangle's vertices, setup and binning, in every pass
VERTEX_LIT = 2.0  # a lit vertex against a lit pixel


@dataclass(frozen=True)
class Cost:
    """One opaque pass: a part every pass pays whatever it covers, and a part per pixel
    (covered, at the frame's density of triangles)."""

    per_pass_s: float
    per_pixel_s: float
    width: int
    height: int

    @property
    def seconds(self) -> float:
        return self.per_pass_s + self.per_pixel_s * self.width * self.height


def point_s(scene: Scene) -> float:
    """Shading one point with all the scene's lights."""
    n, bins = len(scene.lights), scene.render.spectral_bins
    if bins:
        return POINT_S + bins * (BIN_S + n * BIN_LIGHT_S)
    return POINT_S + n * LIGHT_S


def estimate(scene: Scene, triangles: int, samples: int | None = None) -> Cost:
    """The cost of one opaque pass of ``scene`` drawing ``triangles`` triangles with
    ``samples`` samples a pixel (default: the scene's MSAA)."""
    r = scene.render
    samples = r.msaa if samples is None else samples
    pixels = r.width * r.height
    density = min(1.0, 16 * triangles / pixels)  # triangles per 4×4 block
    per_point = point_s(scene)
    per_pass = TRIANGLE_S * triangles
    if r.shading != "phong":  # lit per vertex: about one a triangle, three when flat
        per_pass += triangles * (3 if r.shading == "flat" else 1) * VERTEX_LIT * per_point
        per_point = POINT_S
    return Cost(per_pass, per_point * (1 + (samples - 1) * density), r.width, r.height)
