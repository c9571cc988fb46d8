"""What this device allows a scene, checked before anything is drawn (the schema checks what
does not depend on the device), and the colour target format it renders the scene into."""

from __future__ import annotations

from ..plan import Plan
from ..plan.shadows import layer_count, map_size, texels
from ..plan.structs import wgsl_constants
from ..scene import Scene, SceneError
from .frame import MAX_UNIFORM_MATERIALS

MAX_SHADOW_LAYERS = wgsl_constants()["MAX_SHADOW_LAYERS"]  # wgsl/structs.wgsl

PRECISION_FEATURE = {"f16": "shader-f16", "f64": "shader-f64"}
MAX_SHADOW_BYTES = 512 * 2**20  # a frame's shadow maps (one depth32float array): 4 B a texel


def check_scene(scene: Scene, limits, features: set[str], max_draw_records: int,
                pass_features: tuple[str, ...]) -> None:
    """The image size, the precision's feature, the meshes a frame may draw and the
    transparency pass's features (``pass_features``)."""
    lim = limits["max-texture-dimension-2d"]
    r = scene.render
    if r.width > lim or r.height > lim:
        raise SceneError(f"render.width/height: {r.width}x{r.height} exceeds this device's "
                         f"limit of {lim} pixels a side (allowed range 1..{lim})")
    need = PRECISION_FEATURE.get(r.precision)
    if need and need not in features:
        raise SceneError(f"render.precision: {r.precision!r} needs the device feature "
                         f"{need}, which this adapter lacks (allowed here: f32"
                         + "".join(f", {p}" for p, f in PRECISION_FEATURE.items()
                                   if f in features) + ")")
    if len(scene.meshes) > max_draw_records:
        raise SceneError(f"meshes: {len(scene.meshes)} meshes, files' included; this "
                         f"renderer draws up to {max_draw_records} a frame (max_draw_records; "
                         f"allowed range 0..{max_draw_records})")
    if scene.has_shadows:
        check_shadows(scene, limits)
    mode = scene.transparency.mode
    for need in pass_features:
        if need not in features:
            raise SceneError(f"render.transparency: {mode!r} needs the device feature "
                             f"{need}, which this adapter lacks (use peel:N)")


def check_shadows(scene: Scene, limits) -> None:
    """Shadow maps: their size within the device's texture side, their layers within its
    array layers, their bytes within MAX_SHADOW_BYTES."""
    shadowed = [(i, light) for i, light in enumerate(scene.lights) if light.shadow is not None]
    size = map_size(scene)
    side = limits["max-texture-dimension-2d"]
    if size > side:
        i = next(i for i, light in shadowed if light.shadow.size == size)
        raise SceneError(f"lights.{i}.shadow.size: {size} exceeds this device's limit of "
                         f"{side} texels a side (allowed range 16..{side})")
    layers = sum(layer_count(light) for _, light in shadowed)
    most = min(limits["max-texture-array-layers"], MAX_SHADOW_LAYERS)
    if layers > most:
        raise SceneError(f"lights: {len(shadowed)} shadowed lights need {layers} shadow maps "
                         f"(a point light 6, others 1); this device holds up to {most}")
    nbytes = 4 * texels(scene)
    if nbytes > MAX_SHADOW_BYTES:
        raise SceneError(f"lights: shadow maps of {layers} layers at {size}² take "
                         f"{nbytes / 2**20:.0f} MiB, over the budget of "
                         f"{MAX_SHADOW_BYTES // 2**20} MiB (lower lights[i].shadow.size)")


def check_materials(plan: Plan, limits) -> None:
    """More materials than a uniform array holds: their storage array within the device's
    storage binding size."""
    lim = limits["max-storage-buffer-binding-size"]
    if len(plan.materials) > MAX_UNIFORM_MATERIALS and plan.materials.nbytes > lim:
        most = lim // plan.materials.itemsize
        raise SceneError(f"materials: {len(plan.materials)} distinct materials, files' "
                         f"included; this device holds up to {most} (allowed range "
                         f"1..{most}, one of them the default)")


def color_format(scene: Scene, features: set[str]) -> str:
    r = scene.render
    if not r.hdr:
        return "rgba8unorm-srgb" if scene.output == "srgb" else "rgba8unorm"
    if r.msaa > 1 or "float32-blendable" not in features:
        return "rgba16float"  # rgba32float can be neither resolved nor (here) blended
    return "rgba32float"
