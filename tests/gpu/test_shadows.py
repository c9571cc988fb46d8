"""Shadow maps (``lights[i].shadow``) against the exact float64 reference, which casts a ray to
the light from every shade point (reference/shadows.py): equal within 1 LSB everywhere but a
band along the shadows' edges, where percentage-closer filtering and the maps' texels soften
them; a long-lived renderer draws what fresh ones draw while maps come, grow and go; what a
device cannot hold is a SceneError naming the field."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy import ndimage

from wgpu_shade import Renderer, Scene, SceneError, render_reference

from ..conftest import ADAPTER

EDGE_PX = 2  # the band left out on each side of a shadow's edge (pcf 3 at 1024² ~ 0.5 px here)
SIZE = 80


def shadowed(kind: str, shadow: dict | bool | None = True, size: int = SIZE,
             shading: str = "phong", **render) -> dict:
    # (per-vertex shading shadows the vertices: a finer plane for it)
    """A plane, a sphere and a cube lit by one light of ``kind`` (spot, point, directional)
    whose shadows fall on the plane, plus a dim unshadowed fill light and ambient."""
    light = {"position": [3, 4, 2, 1], "diffuse": [30, 30, 30], "specular": [6, 6, 6],
             "attenuation": "inverse_square"}
    if kind == "spot":
        light.update(spot_cutoff=40, spot_exponent=2, spot_direction=[-3, -4, -2])
    elif kind == "directional":
        light = {"position": [0.6, 1, 0.4, 0], "diffuse": [0.9, 0.9, 0.9],
                 "specular": [0.4, 0.4, 0.4]}
    if shadow is not None:
        light["shadow"] = shadow
    fill = {"position": [-0.5, 0.4, 1, 0], "diffuse": [0.15, 0.15, 0.2], "specular": [0, 0, 0]}
    return {"render": {"width": size, "height": size, "shading": shading, **render},
            "camera": {"eye": [0, 4, 8], "center": [0, 0.3, 0]},
            "light_model": {"ambient": [0.1, 0.1, 0.1, 1]},
            "lights": [light, fill],
            "materials": {"m": {"diffuse": [0.8, 0.6, 0.4], "specular": [0.3, 0.3, 0.3],
                                "shininess": 20}},
            "meshes": [{"primitive": "plane", "size": 8, "material": "m",
                        "subdivisions": 0 if shading == "phong" else 6,
                        "transform": {"rotate": [-90, 1, 0, 0]}},
                       {"primitive": "sphere", "radius": 0.8, "subdivisions": 3,
                        "transform": {"translate": [0, 1, 0]}},
                       {"primitive": "cube", "size": 0.8,
                        "transform": {"translate": [1.8, 0.4, 1]}}]}


def _band(with_shadow: np.ndarray, without: np.ndarray, px: int = EDGE_PX
          ) -> tuple[np.ndarray, np.ndarray]:
    """The reference's shadow (where shadowing changed a pixel) and the band of ``px`` along
    its edge."""
    shadow = np.abs(with_shadow.astype(int) - without.astype(int)).max(-1) > 2
    band = (ndimage.binary_dilation(shadow, iterations=px)
            & ~ndimage.binary_erosion(shadow, iterations=px))
    return shadow, band


@pytest.mark.parametrize("kind,shading", [("spot", "phong"), ("point", "phong"),
                                          ("directional", "phong"), ("point", "gouraud")])
def test_shadow_maps_agree_with_the_exact_reference_outside_the_edges(renderer, kind, shading):
    scene = shadowed(kind, shading=shading)
    gpu = renderer.render(scene).color
    ref = render_reference(scene).color
    # (Gouraud: a vertex by an edge shades the triangles around it, ~2 px of the plane's cells)
    shadow, band = _band(ref, render_reference(shadowed(kind, None, shading=shading)).color,
                         EDGE_PX + (2 if shading == "gouraud" else 0))
    assert 0.015 < shadow.mean() < 0.5, shadow.mean()  # a shadow is there, not the whole frame
    diff = np.abs(gpu.astype(int) - ref.astype(int)).max(-1)
    assert diff[~band].max() <= 1, f"{diff[~band].max()} LSB off the edges"
    assert band.mean() < 0.15
    # and it can fail: the same scene unshadowed is far off inside the shadow
    plain = renderer.render(shadowed(kind, None, shading=shading)).color
    assert np.abs(plain.astype(int) - ref.astype(int)).max(-1)[shadow & ~band].min() > 2


def _off(renderer: Renderer, scene: dict) -> np.ndarray:
    gpu, ref = renderer.render(scene).color, render_reference(scene).color
    return np.abs(gpu.astype(int) - ref.astype(int)).max(-1)


def test_spectral_and_f16_shadows_agree_with_the_reference(renderer):
    """Off the edges the shadowed frame is as far from the reference as the unshadowed one
    (f16 is 2-3 LSB off, and its hard spot cone flips a few pixels: those, not new ones)."""
    for render, tol in (({"color": "spectral:8"}, 1), ({"precision": "f16"}, 3)):
        if render.get("precision") == "f16" and "shader-f16" not in renderer.features:
            continue
        plain = shadowed("spot", None, **render)
        _, band = _band(render_reference(shadowed("spot", **render)).color,
                        render_reference(plain).color)
        new = (_off(renderer, shadowed("spot", **render)) > tol) & ~band
        old = ndimage.binary_dilation(_off(renderer, plain) > tol)
        assert not (new & ~old).any(), (render, np.argwhere(new & ~old)[:5].tolist())


def test_no_shadow_field_and_shadow_false_draw_the_same_bits(renderer):
    off = renderer.render(shadowed("point", False)).color
    assert np.array_equal(off, renderer.render(shadowed("point", None)).color)
    assert not np.array_equal(off, renderer.render(shadowed("point", True)).color)


def test_a_long_lived_renderer_draws_what_fresh_ones_draw():
    """Maps made, grown (a cube, a larger size), unused and used again, pipelines evicted."""
    scenes = [shadowed("spot"), shadowed("point", None), shadowed("point", {"size": 256}),
              shadowed("directional", {"size": 64, "pcf": 5}), shadowed("spot"),
              {**shadowed("spot"), "lights": [shadowed("spot")["lights"][0],
                                              {**shadowed("point")["lights"][0],
                                               "position": [-3, 5, 2, 1]}]}]
    lived = Renderer(adapter=ADAPTER, max_pipelines=1)
    for k, scene in enumerate(scenes):
        a = lived.render(copy.deepcopy(scene)).color
        b = Renderer(adapter=ADAPTER).render(copy.deepcopy(scene)).color
        assert np.array_equal(a, b), f"scene {k} differs from a fresh renderer's"


def test_what_cannot_be_held_is_a_scene_error_naming_the_field(renderer):
    with pytest.raises(SceneError, match=r"lights\.0\.shadow\.size"):
        Scene.parse(shadowed("spot", {"size": 8192}))
    with pytest.raises(SceneError, match=r"lights\.0\.shadow\.pcf"):
        Scene.parse(shadowed("spot", {"pcf": 2}))
    gl = {"render": {"profile": "gl"}, "lights": [{"position": [0, 1, 0, 0], "shadow": True}]}
    with pytest.raises(SceneError, match=r"lights\.0\.shadow: shadow maps are the standard"):
        Scene.parse(gl)
    many = shadowed("point")
    many["lights"] = [{**many["lights"][0], "shadow": {"size": 2048}}] * 12  # 72 layers, 1.1 GiB
    with pytest.raises(SceneError, match=r"shadow maps of 72 layers at 2048² take 1152 MiB"):
        renderer.render(many)
    r = Renderer(adapter=ADAPTER)
    r.limits = {**r.limits, "max-texture-dimension-2d": 512}
    with pytest.raises(SceneError, match=r"lights\.0\.shadow\.size: 1024 exceeds"):
        r.render(shadowed("spot"))


def test_no_seam_of_a_point_lights_cube_lets_light_through(renderer):
    """A shadow across the edge between two cube faces stays whole (a lookup rounded a hair
    past its face's edge once lit a line through it)."""
    scene = {"render": {"width": 160, "height": 160},
             "camera": {"eye": [0, 3, 6], "center": [0, 0.4, 0], "fovy": 40},
             "lights": [{"position": [2.5, 4, 1.5, 1], "diffuse": [12, 12, 12],
                         "attenuation": "inverse_square", "shadow": True}],
             "meshes": [{"primitive": "plane", "size": 6, "transform": {"rotate": [-90, 1, 0, 0]}},
                        {"primitive": "sphere", "subdivisions": 3, "radius": 0.7,
                         "transform": {"translate": [0, 1.0, 0]}}]}
    ref = render_reference(scene).color
    plain = render_reference({**scene, "lights": [{**scene["lights"][0], "shadow": None}]})
    shadow, _ = _band(ref, plain.color)
    deep = ndimage.binary_erosion(shadow, iterations=3)
    assert deep.sum() > 500
    diff = np.abs(renderer.render(scene).color.astype(int) - ref.astype(int)).max(-1)
    assert diff[deep].max() <= 1, np.argwhere(deep & (diff > 1))[:5].tolist()
