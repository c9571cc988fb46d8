"""Transparency: every mode against the float64 reference's exact per-pixel compositing,
I = Σ α_i I_i Π_{b<i}(1 − α_b) over depth-sorted fragments.

Compared pixels: all, except where an edge of a transparent triangle passes within 1/256 px of
the pixel centre (whether the GPU covers that centre depends on how its f32 vertex positions
snap to the 1/256 sub-pixel grid); the share left out is asserted below 1 %."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.reference import render_reference

from .. import oit_scenes as S

SIZE = 96


def errors(renderer, scene: dict, ref=None):
    """(per-pixel max |GPU − reference| in LSB over compared pixels, share left out, ref)."""
    gpu = renderer.render(scene)
    ref = ref or render_reference(scene)
    mask = ref.info["transparent_edge_distance"] >= 1 / 256
    diff = np.abs(gpu.color.astype(int) - ref.color.astype(int)).max(-1)
    return np.where(mask, diff, 0), 1 - mask.mean(), ref, gpu


SCENES = {
    "8_layers": lambda mode: S.layers(8, size=SIZE, mode=mode),
    "occluded": lambda mode: S.occluded(size=SIZE, mode=mode),
    "intersecting": lambda mode: S.intersecting(size=SIZE, mode=mode),
    "cyclic": lambda mode: S.cyclic(size=SIZE, mode=mode),
}


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_exact_matches_reference(renderer, name, shading):
    scene = SCENES[name]("exact")
    scene["render"]["shading"] = shading
    diff, left_out, ref, gpu = errors(renderer, scene)
    assert diff.max() <= 1, f"max {diff.max()} LSB"
    assert left_out < 0.01  # measured: quads < 0.5 %, the 1,280-triangle sphere 0.7 %
    assert gpu.info["oit_fragments"] == ref.info["transparent_fragments"]
    assert gpu.info["oit_fragments_lost"] == 0
    if name == "8_layers":
        assert ref.info["depth_complexity"].max() >= 8


def test_sorted_is_visibly_wrong_on_cyclic_overlap(renderer):
    """No back-to-front order of three cyclically overlapping quads exists: per-object sorting
    must get some overlap wrong, where exact gets it right."""
    diff, _, ref, _ = errors(renderer, S.cyclic(size=SIZE, mode="sorted"))
    assert diff.max() > 40 and (diff > 10).mean() > 0.03, (diff.max(), (diff > 10).mean())
    exact, _, _, _ = errors(renderer, S.cyclic(size=SIZE, mode="exact"), ref)
    assert exact.max() <= 1


def test_sorted_is_right_for_separable_objects(renderer):
    """Parallel, non-intersecting quads have a back-to-front order, and sorted finds it
    (8-bit blending rounds once per layer: up to 1 LSB a layer).  Colours stay below 1: an
    8-bit target clamps each blended fragment to [0, 1], where exact clamps only the sum."""
    scene = S.base(SIZE, "sorted")
    for i, col in enumerate(([0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5], [0.5, 0.5, 0])):
        scene["meshes"].append(S.quad([0.3 * i - 0.45, 0.2 * i - 0.3, -1.2 + 0.7 * i], 1.6,
                                      col, 0.5))
    scene["meshes"][1:] = scene["meshes"][:0:-1]  # submitted front to back: sorting is needed
    diff, _, _, _ = errors(renderer, scene)
    assert diff.max() <= 4


@pytest.mark.parametrize("name", sorted(SCENES))
def test_peel_equals_exact_with_enough_layers(renderer, name):
    ref = render_reference(SCENES[name]("exact"))
    depth = int(ref.info["depth_complexity"].max())
    exact = renderer.render(SCENES[name]("exact")).color.astype(int)
    peeled = renderer.render(SCENES[name](f"peel:{depth}")).color.astype(int)
    assert np.abs(peeled - exact).max() <= 1
    if depth > 1:  # and too few layers visibly miss some
        short = renderer.render(SCENES[name](f"peel:{depth // 2}")).color.astype(int)
        assert np.abs(short - exact).max() > 3


def test_alpha_zero_contributes_nothing(renderer):
    opaque_only = renderer.render(S.base(SIZE)).color
    for mode in ("exact", "peel:4", "weighted", "sorted"):
        img = renderer.render(S.layers(4, alpha=0.0, size=SIZE, mode=mode)).color
        assert np.array_equal(img, opaque_only), mode


def alpha_one_in_front(mode: str) -> dict:
    """Three α = 0.5 quads behind a quad whose front face has α = 1 (its back material α = 0.5,
    so the mesh goes through the transparency pass)."""
    scene = S.layers(3, alpha=0.5, size=SIZE, mode=mode)
    front = S.quad([0, 0, 1.8], 1.2, [1, 0.8, 0.2], 1.0)
    front["back_material"] = {"diffuse": [1, 1, 1], "alpha": 0.5}
    scene["meshes"].append(front)
    return scene


@pytest.mark.parametrize("mode", ["exact", "peel:4"])
def test_alpha_one_hides_what_is_behind(renderer, mode):
    """Behind an α = 1 fragment nothing shows: the pixel is that fragment's colour exactly."""
    img = renderer.render(alpha_one_in_front(mode)).color.astype(int)
    alone = alpha_one_in_front(mode)
    alone["meshes"] = alone["meshes"][:1] + alone["meshes"][-1:]  # backdrop + the α = 1 quad
    solo = renderer.render(alone).color.astype(int)
    centre = slice(SIZE // 2 - 8, SIZE // 2 + 8)
    assert np.abs(img[centre, centre] - solo[centre, centre]).max() <= 1
    ref = render_reference(alpha_one_in_front(mode)).color.astype(int)
    assert np.abs(img[centre, centre] - ref[centre, centre]).max() <= 1


def test_weighted_alpha_one_is_only_weighted_more(renderer):
    """Documented behaviour: weighted OIT has no order, so an α = 1 fragment does not hide the
    ones behind it; it sets revealage to 0 (nothing of the opaque image shows) and dominates the
    average only by its weight."""
    scene = alpha_one_in_front("weighted")
    img = renderer.render(scene).color.astype(int)
    ref = render_reference(scene).color.astype(int)
    centre = slice(SIZE // 2 - 8, SIZE // 2 + 8)
    err = np.abs(img[centre, centre] - ref[centre, centre]).max()
    assert err > 5  # visibly not the front colour ...
    assert err < 128  # ... but dominated by it


def test_64_layers(renderer):
    """64 layers at α = 0.5: weighted stays finite in fp16 (weights scaled by 2^-6, the average
    is unchanged); exact is still exact."""
    weighted = S.layers(64, size=SIZE, mode="weighted", hdr=True)
    img = renderer.render(weighted)
    assert np.isfinite(img.hdr).all()
    assert img.color[..., :3].std() > 10
    ref = render_reference(S.layers(64, size=SIZE))
    assert ref.info["depth_complexity"].max() >= 48
    diff, left_out, _, gpu = errors(renderer, S.layers(64, size=SIZE), ref)
    assert diff.max() <= 1 and left_out < 0.02  # 64 quads: more edges to leave out
    assert gpu.info["oit_fragments_lost"] == 0


def test_weighted_precision_variant(renderer):
    """f32 accumulation (float32-blendable) separates the weight error from fp16's: it is never
    worse than f16, and both are the weighted approximation, not exact."""
    assert "float32-blendable" in renderer.features
    scene16 = S.layers(16, size=SIZE, mode="weighted")
    scene32 = S.layers(16, size=SIZE, mode="weighted", oit_precision="f32")
    ref = render_reference(scene16)
    e16, _, _, _ = errors(renderer, scene16, ref)
    e32, _, _, _ = errors(renderer, scene32, ref)
    rms16, rms32 = np.sqrt((e16**2).mean()), np.sqrt((e32**2).mean())
    assert rms32 <= rms16 + 0.05 and e32.max() > 2


@pytest.mark.parametrize("weight", ["alpha", "eq7", "eq8", "eq9", "eq10"])
def test_weighted_weight_functions(renderer, weight):
    scene = S.layers(8, size=SIZE, mode="weighted", oit_weight=weight)
    img = renderer.render(scene)
    assert img.info["pipelines_compiled"] >= 0 and img.color[..., :3].std() > 10
    diff, _, _, _ = errors(renderer, scene)
    assert diff.max() < 128  # an approximation, but of the right picture


def test_fragment_pool_grows_or_reports_loss(renderer):
    scene = S.layers(8, size=SIZE)
    ref = render_reference(scene)
    n = ref.info["transparent_fragments"]
    capped = S.layers(8, size=SIZE, oit_max_fragments=n // 2)
    img = renderer.render(capped)
    assert img.info["oit_fragments"] == n
    assert img.info["oit_fragments_lost"] == n - n // 2  # said, not silent
    img = renderer.render(scene)
    assert img.info["oit_fragments_lost"] == 0


def test_equal_depth_ties_are_deterministic(renderer):
    """Coplanar transparent quads: order by (depth, draw, primitive), the same every frame and
    the same as the reference."""
    scene = S.base(SIZE)
    scene["meshes"] += [S.quad([0, 0, 0], 2, [1, 0, 0], 0.5), S.quad([0, 0, 0], 2, [0, 0, 1], 0.5)]
    first = renderer.render(scene).color
    for _ in range(3):
        assert np.array_equal(renderer.render(scene).color, first)
    diff, _, _, _ = errors(renderer, scene)
    assert diff.max() <= 1


def test_beer_lambert_alpha():
    """α = 1 − e^(−σt), against the linearisation α = min(σt, 1)."""
    expo = Scene.parse({"materials": {"m": {"absorption": 0.7, "thickness": 0.5}}})
    lin = Scene.parse({"materials": {"m": {"absorption": 0.7, "thickness": 0.5,
                                           "alpha_model": "linear"}}})
    assert math.isclose(expo.materials["m"].opacity, 1 - math.exp(-0.35), rel_tol=1e-15)
    assert math.isclose(lin.materials["m"].opacity, 0.35, rel_tol=1e-15)
    thick = Scene.parse({"materials": {"m": {"absorption": 3, "alpha_model": "linear"}}})
    assert thick.materials["m"].opacity == 1.0


def test_beer_lambert_render(renderer):
    images = {}
    for model in ("exponential", "linear"):
        scene = S.layers(4, size=SIZE)
        for m in scene["meshes"][1:]:
            mat = m["material"]
            mat.pop("alpha")
            mat.update(absorption=1.2, thickness=0.6, alpha_model=model)
        diff, _, _, gpu = errors(renderer, scene)
        assert diff.max() <= 1
        images[model] = gpu.color.astype(int)
    assert np.abs(images["linear"] - images["exponential"]).max() > 10


def test_more_than_64_layers_use_the_exact_fallback(renderer):
    """The resolve sorts up to 64 fragments per pixel in registers; longer lists take a
    selection walk, which must be just as exact."""
    scene = S.layers(80, alpha=0.2, size=40)
    ref = render_reference(scene)
    assert ref.info["depth_complexity"].max() > 64
    diff, left_out, _, _ = errors(renderer, scene, ref)
    assert diff.max() <= 1 and left_out < 0.05


def test_pipelines_are_shared_across_image_sizes(renderer):
    for mode in ("exact", "weighted", "peel:3"):
        renderer.render(S.layers(3, size=32, mode=mode))
        renderer.render(S.layers(3, size=48, mode=mode))
        assert renderer.render(S.layers(3, size=32, mode=mode)).info["pipelines_compiled"] == 0
        assert renderer.render(S.layers(3, size=40, mode=mode)).info["pipelines_compiled"] == 0


@pytest.mark.parametrize("name", ["8_layers", "cyclic"])
def test_exact_keeps_f32_colours_for_float_targets(renderer, name):
    """With an 8-bit target the nodes hold fp16 colours (2^-11 relative, far below an LSB);
    with a float target they hold f32, so the HDR result matches the reference to f32
    rounding (fp16 colours would be off by up to ~5e-4 here)."""
    scene = SCENES[name]("exact")
    scene["render"]["hdr"] = True
    gpu, ref = renderer.render(scene), render_reference(scene)
    mask = ref.info["transparent_edge_distance"] >= 1 / 256
    err = np.abs(gpu.hdr[..., :3] - ref.hdr[..., :3]).max(-1)[mask]
    assert err.max() < 2e-5, err.max()
    assert gpu.info["oit_fragments"] == ref.info["transparent_fragments"] > 0
