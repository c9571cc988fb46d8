"""What a scene needs from the GPU: the shader variant (override constants) and the packed
light, material, frame and per-draw arrays.  Nothing here knows about wgpu."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import chain
from operator import attrgetter

import numpy as np

from ..assets import Prepared
from ..assets.photometry import DISTRIBUTION_SAMPLES
from ..scene import (
    ALPHA_MODES,
    ATTENUATION_FORMS,
    Light,
    Material,
    Scene,
    transforms,
)
from . import baked
from .baked import Values
from .shadows import ShadowMaps, shadow_maps
from .structs import ALL_ATTENUATION_FORMS, wgsl_constants, zeros

_FOG = {"none": 0, "linear": 1, "depth_cue": 1, "exp": 2, "exp2": 3}


def cone_scale_offset(inner_deg: float, outer_deg: float) -> tuple[float, float]:
    """KHR_lights_punctual's smooth cone t = clamp(cos_a * scale + offset, 0, 1), as the
    extension's text computes it (the 0.001 keeps a zero-width cone finite)."""
    cos_in, cos_out = math.cos(math.radians(inner_deg)), math.cos(math.radians(outer_deg))
    scale = 1.0 / max(0.001, cos_in - cos_out)
    return scale, -cos_out * scale


@dataclass(frozen=True)
class Plan:
    constants: dict[str, float]  # override constants shared by every draw of the scene
    frame: np.ndarray  # the WGSL Frame uniform (pack_frame_uniform)
    lights: np.ndarray  # Light[n]
    materials: np.ndarray  # Material[m]
    material_index: dict  # Material -> row in ``materials``
    view: np.ndarray  # float64 world -> eye
    projection: np.ndarray  # float64 eye -> clip
    tables: np.ndarray = field(default_factory=lambda: np.zeros(4, np.float32))  # pack_tables
    values: Values | None = None  # render.specialize = values: what the module compiles in
    shadows: ShadowMaps | None = None  # lights[i].shadow: the maps (plan.shadows)


def eye_lights(scene: Scene, view: np.ndarray) -> list[dict]:
    """Each light's position (4-vector) and unit spot direction in eye space, float64."""
    out = []
    for light in scene.lights:
        m = view if light.space == "world" else np.eye(4)
        pos = m @ np.asarray(light.position, np.float64)
        if pos[3] != 0:
            pos = pos / pos[3]  # a homogeneous point: the shaders take xyz with w = 1
        else:
            pos[:3] /= np.linalg.norm(pos[:3])  # a direction: unit, so shaders need not
        sd = m[:3, :3] @ np.asarray(light.spot_direction, np.float64)  # GL: upper 3x3, not inv-T
        n = np.linalg.norm(sd)
        out.append({"position": pos, "spot_direction": sd / n if n > 0 else sd})
    return out


def mesh_material_refs(scene: Scene) -> list:
    """The meshes' material references (material, back_material: names, inline Materials,
    None), each object once, in the order the meshes first name them: what the per-mesh
    loops over materials need, for a thousand meshes sharing one material a list of one."""
    get = attrgetter("material", "back_material")
    return list({id(r): r for r in chain.from_iterable(map(get, scene.meshes))}.values())


def scene_materials(scene: Scene, refs: list | None = None) -> list[Material]:
    """Row 0 is the default material; then named ones; then inline ones, each once.  ``refs``:
    mesh_material_refs(scene), if the caller has it."""
    rows = dict.fromkeys([Material(), *scene.materials.values()])  # ordered, each once
    for ref in mesh_material_refs(scene) if refs is None else refs:
        if isinstance(ref, Material):
            rows.setdefault(ref)
    return list(rows)


def light_flags(light: Light) -> int:
    """Light.flags: the LIGHT_* bits of wgsl/structs.wgsl."""
    c = wgsl_constants()
    return ((0 if light.directional else c["LIGHT_POSITIONAL"])
            | (c["LIGHT_SPOT"] if light.is_spot else 0)
            | (c["LIGHT_SMOOTH_CONE"] if light.smooth_cone else 0)
            | (c["LIGHT_DISTRIBUTION"] if light.distribution is not None else 0))


def _pack_light(row: np.ndarray, light: Light, eye: dict) -> None:
    """One Light row, but for the colours (the scene derives the diffuse and specular ones)."""
    row["position"] = eye["position"]
    row["ambient"] = light.ambient
    row["spot_direction"] = eye["spot_direction"]
    row["spot_exponent"] = light.spot_exponent
    row["spot_cos_cutoff"] = math.cos(math.radians(light.spot_cutoff))
    row["attenuation"] = (
        (light.range, 0.0, 0.0) if light.attenuation == "range_window" else
        (light.constant_attenuation, light.linear_attenuation, light.quadratic_attenuation)
    )
    row["flags"] = light_flags(light)
    if light.smooth_cone:
        row["cone_scale"], row["cone_offset"] = cone_scale_offset(
            light.spot_inner_angle, light.spot_outer_angle)
    row["attenuation_form"] = ATTENUATION_FORMS.index(light.attenuation)


def pack_lights(scene: Scene, view: np.ndarray) -> tuple[np.ndarray, int]:
    """The Light array (one zero row when there are no lights) and the ATTENUATION_FORMS mask:
    bit k for each form k a positional light uses."""
    lights = zeros("Light", max(len(scene.lights), 1))
    forms = 0
    for i, (light, eye) in enumerate(zip(scene.lights, eye_lights(scene, view), strict=True)):
        _pack_light(lights[i], light, eye)
        lights[i]["diffuse"] = scene.light_diffuse(i)
        lights[i]["specular"] = scene.light_specular(i)
        if not light.directional:
            forms |= 1 << ATTENUATION_FORMS.index(light.attenuation)
    return lights, forms


def pack_materials(mats: list[Material]) -> np.ndarray:
    """The Material array, row i for mats[i] (its spectra are row i of the tables too)."""
    mat_arr = zeros("Material", len(mats))
    for i, m in enumerate(mats):
        mat_arr[i]["ambient"] = m.ambient
        mat_arr[i]["diffuse"] = m.diffuse
        mat_arr[i]["specular"] = m.specular
        mat_arr[i]["emission"] = m.emission
        mat_arr[i]["shininess"] = m.shininess
        mat_arr[i]["alpha"] = m.opacity
        mat_arr[i]["spectrum_row"] = i
        mat_arr[i]["alpha_cutoff"] = m.alpha_cutoff
        mat_arr[i]["alpha_mode"] = ALPHA_MODES.index(m.alpha_mode)
    return mat_arr


def pack_frame_uniform(scene: Scene, proj: np.ndarray) -> np.ndarray:
    """The WGSL Frame uniform (structs.wgsl): projection, viewport, weighted-OIT depth map,
    global ambient, fog."""
    r = scene.render
    frame = zeros("Frame")
    frame["projection"] = proj.T
    frame["viewport"] = (r.width, r.height, 0, 0)
    # weighted OIT: eye depth [near, far] -> [0.1, 500], the range McGuire & Bavoil tuned for
    near, far = scene.camera.near, scene.camera.far
    a = (500 - 0.1) / (far - max(near, 0.0))
    frame["oit_weight"] = (a, 0.1 - a * max(near, 0.0), 2.0**-6 if r.oit_precision == "f16"
                           else 1.0, 0)
    frame["global_ambient"] = scene.light_model.ambient
    fog = scene.fog
    if fog is not None:
        frame["fog_color"] = fog.color
        if fog.mode == "depth_cue":
            frame["fog_range"] = (fog.z_b, fog.z_f, fog.s_b, fog.s_f)
        else:
            frame["fog_range"] = (fog.end, fog.start, 0.0, 1.0)
        frame["fog_density"] = (fog.density, 0, 0, 0)
    return frame


def _uses_specular(scene: Scene, refs: list) -> bool:
    """Some light has a specular colour and some used material reflects it."""
    used = [scene.material_of(r) for r in refs]  # each reference once
    any_spec_light = any(any(scene.light_specular(i)[:3]) for i in range(len(scene.lights)))
    return any_spec_light and any(any(m.specular[:3]) or m.specular_spectrum is not None
                                  for m in used)


def shader_constants(scene: Scene, forms: int, refs: list | None = None,
                     mats: list[Material] | None = None) -> dict[str, float]:
    """The override constants: the shader variant.  ``forms``: the ATTENUATION_FORMS mask;
    ``refs``, ``mats``: mesh_material_refs(scene) and scene_materials(scene), if known."""
    r = scene.render
    lights = scene.lights
    refs = mesh_material_refs(scene) if refs is None else refs
    mats = scene_materials(scene, refs) if mats is None else mats
    constants = {
        "N_LIGHTS": len(lights),
        "HAS_POSITIONAL": any(not light.directional for light in lights),
        "HAS_DIRECTIONAL": any(light.directional for light in lights),
        "HAS_SPOT": any(light.is_spot for light in lights),
        "HAS_SMOOTH_CONE": any(light.smooth_cone for light in lights),
        "ATTENUATION_FORMS": forms,
        "USE_SPECULAR": _uses_specular(scene, refs),
        "SPECULAR_BLINN": r.specular == "blinn",
        "LOCAL_VIEWER": scene.local_viewer,
        "CLAMP_COLOR": scene.clamp_color,
        "TWO_SIDE": scene.light_model.two_side,  # per mesh: Scene.mesh_two_side (renderer)
        "FOG_MODE": _FOG[scene.fog_mode],
        "OIT_WEIGHT": ("alpha", "eq7", "eq8", "eq9", "eq10").index(r.oit_weight),
        "REVERSED_Z": scene.reversed_z,
        # uniform reads the scene makes needless: left out (lighting.wgsl)
        "HAS_EMISSION": any(any(m.emission[:3]) for m in mats),
    }
    # spectral colour and intensity diagrams: set only where used (rgb variants keep their names)
    if r.spectral_bins:
        constants["SPECTRAL_BINS"] = r.spectral_bins
    if any(light.distribution is not None for light in lights):
        constants["HAS_DISTRIBUTION"] = True
    if not r.specialize:  # the ubershader: every switch on, the per-light data decides
        constants.update(HAS_POSITIONAL=True, HAS_DIRECTIONAL=True, HAS_SPOT=True,
                         HAS_SMOOTH_CONE=True, ATTENUATION_FORMS=ALL_ATTENUATION_FORMS,
                         USE_SPECULAR=True, HAS_EMISSION=True)
    return {k: float(v) for k, v in constants.items()}


# Light fields a shader may read once for all lights (lighting.wgsl SHARED_*), by packed column
SHARED_FIELDS = {1: ("ambient",), 2: ("diffuse",), 4: ("specular",),
                 8: ("attenuation", "attenuation_form")}


def shared_light_fields(lights: np.ndarray) -> int:
    """SHARED_LIGHT: bit k for each field every packed light row has alike."""
    bits = 0
    for bit, names in SHARED_FIELDS.items():
        if all(np.array_equal(lights[n], np.broadcast_to(lights[n][:1], lights[n].shape))
               for n in names):
            bits |= bit
    return bits


def pack_tables(prepared: Prepared, materials: list[Material]) -> np.ndarray:
    """The shaders' ``tables`` (float32), in the order wgsl/lighting.wgsl reads it: per-bin
    weights (3 a bin), global ambient, the vertex-colour basis (3 spectra), each light's three
    term spectra, each light's distribution (when any light has one), each material's four
    term spectra."""
    sp, parts = prepared.spectra, []
    if sp is not None:
        parts += [sp.weights.ravel(), sp.global_ambient, sp.vertex_basis.ravel()]
        parts += [t.ravel() for t in sp.lights]
    tabs = prepared.distributions
    if any(t is not None for t in tabs):
        parts += [np.zeros(DISTRIBUTION_SAMPLES) if t is None else t for t in tabs]
    if sp is not None:
        parts += [sp.materials[m].ravel() for m in materials]
    if not parts:
        return np.zeros(4, np.float32)
    return np.concatenate(parts).astype(np.float32)


def make_plan(prepared: Prepared) -> Plan:
    scene = prepared.scene
    r = scene.render
    view = transforms.view_matrix(scene.camera)
    proj = transforms.projection_matrix(scene.camera, r.width / r.height)
    if scene.reversed_z:
        proj = transforms.REVERSE_Z @ proj
    lights, forms = pack_lights(scene, view)
    refs = mesh_material_refs(scene)  # (one pass over the meshes for the three uses)
    mats = scene_materials(scene, refs)
    mat_arr = pack_materials(mats)
    constants = shader_constants(scene, forms, refs, mats)
    if r.specialize:  # (the ubershader reads every light's own)
        constants["SHARED_LIGHT"] = float(shared_light_fields(lights))
    frame, index = pack_frame_uniform(scene, proj), {m: i for i, m in enumerate(mats)}
    maps = shadow_maps(prepared, view)
    if maps is not None:  # (set only where used: variants without shadows keep their names)
        constants["HAS_SHADOWS"] = 1.0
    vals = None
    if r.specialize == "values":
        vals = baked.values(lights, frame, mat_arr, baked.single_material(scene, index))
    return Plan(constants, frame, lights, mat_arr, index, view, proj,
                pack_tables(prepared, mats), vals, maps)
