"""The float64 reference renderer: the same prepared scene (:func:`wgpu_shade.assets.prepare`)
to the same Image, computed exactly in numpy.

It shares no code with the shaders, nor with :mod:`wgpu_shade.plan` / :mod:`wgpu_shade.gpu`: its
own rasteriser (near/far clipping in homogeneous coordinates, edge functions at sample
positions, perspective-correct barycentrics, depth test in draw order), its own lighting
(OpenGL 2.1 §2.14.1, written from the specification) and fog, so that it stays an independent
oracle: of the tests and of the speed/accuracy benchmarks.

Modules, in the order a frame uses them: ``frame`` (the frame's state), ``meshes`` (a mesh to
eye space, clipped, culled, rasterised), ``raster`` (clipping, coverage, depth test),
``lighting`` (the light's incident part and the reflection model), ``shading`` (per fragment:
lighting or interpolated corners, texture, fog), ``texturing``, ``fog``, ``composite`` (exact
compositing of transparent fragments) and ``render`` (render_reference, the steps in order).

Besides the image, ``info`` carries per-pixel bookkeeping the tests use to state what they
compare: ``mesh_id`` (index of the visible mesh, -1 for background), ``edge_distance`` (distance
in pixels from the pixel centre to the nearest edge of the visible triangle),
``transparent_edge_distance`` (to the nearest edge of any transparent triangle covering it) and
``mask_margin`` (the smallest |alpha − cutoff| of the alpha_mode mask tests at the pixel: near
0 the GPU's 8-bit texture filtering may decide the other way)."""

from .render import render_reference

__all__ = ["render_reference"]
