"""glTF 2.0 / GLB mesh files: their meshes and PBR materials as scene meshes and Phong materials.

trimesh 5.2 loads the file (meshfiles.py; node transforms from its scene graph are baked into
the vertices; TEXCOORD_0 comes with v flipped to OpenGL's lower-left origin).  Each primitive
becomes one inline mesh with a :class:`~wgpu_shade.scene.Material` by this mapping from
metallic-roughness (base colour b = baseColorFactor, metallic m, roughness r; glTF's defaults
1, 1, 1):

* diffuse k_d = b·(1 − m) (metals have no diffuse reflection), ambient k_a = k_d (glTF has no
  ambient colour: the surface colour reflects ambient light too), alpha = b's alpha;
* specular k_s = mix(0.04, b, m): 4 % is the Fresnel reflectance at normal incidence of a
  dielectric (glTF 2.0 spec, Appendix B), metals reflect their base colour;
* shininess n = 2/α² − 2 with α = r², clamped to GL's [0, 128]: the Blinn-Phong exponent whose
  lobe matches a Beckmann distribution of roughness α (Walter et al. 2007, "Microfacet Models
  for Refraction through Rough Surfaces", §5.2; B. Karis, "Specular BRDF Reference", 2013);
* emission = emissiveFactor; ``baseColorTexture`` → ``diffuse_texture`` (it scales k_a and
  k_d; its alpha the alpha), ``alphaMode`` / ``alphaCutoff`` → ``alpha_mode`` /
  ``alpha_cutoff``;
* a ``metallicRoughnessTexture`` is not sampled: its mean metallic (blue) and roughness (green)
  scale the factors, one value per material.  Normal, occlusion and emissive textures are
  ignored.
* ``doubleSided``: the mesh is drawn without culling and lit two-sided (back faces with −N);
  otherwise its back faces are culled (``Mesh.cull`` / ``Mesh.two_side``).

Embedded images need no file: a material's texture is the reference ``"<file>#<geometry>"``,
which :func:`embedded_image` resolves by loading the file again (cached).

KHR_lights_punctual lights are not read here: :func:`.gltf_lights.add_file_lights` adds a file's
lights to the scene (before this module expands the file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..memory import LruCache, MiB, array_bytes
from ..scene import Material, Mesh, SceneError
from . import meshfiles
from .cache import register
from .images import check_size, reopened

GLTF_SUFFIXES = (".glb", ".gltf")


def _loaded_bytes(entry) -> int:
    """A loaded file's size: its geometry's arrays and the file's bytes (its images stay
    encoded, as read)."""
    loaded, file_bytes = entry
    geometry = getattr(loaded, "geometry", {}).values()
    return file_bytes + array_bytes(*[(g.vertices, g.faces, getattr(g.visual, "uv", None))
                                      for g in geometry])


# trimesh's Scenes of glTF files, by path and stamp (their images opened, never decoded here)
CACHE = register(LruCache("mesh_files", 256 * MiB, 8, _loaded_bytes))


def _load(path: Path):
    """trimesh's Scene of the file, cached by path and stamp."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    hit = CACHE.get(key)
    if hit is None:
        hit = CACHE.put(key, (meshfiles.load(path), st.st_size))
    return hit[0]


def embedded_image(path: Path, geometry: str, where: str):
    """The base colour texture (PIL image, opened, not decoded: decode a
    :func:`~.images.reopened` copy) of geometry ``geometry`` in glTF file ``path``."""
    g = _load(path).geometry.get(geometry)
    image = getattr(getattr(getattr(g, "visual", None), "material", None), "baseColorTexture",
                    None)
    if image is None:
        raise SceneError(f"{where}: {path.name} has no base colour texture for {geometry!r}")
    if not _is_image(image):  # what the file's material names is not an image
        raise SceneError(f"{where}: in {path.name}, {geometry!r}'s baseColorTexture is not "
                         f"an image")
    return image


def _is_image(obj: object) -> bool:
    from PIL import Image as PILImage

    return isinstance(obj, PILImage.Image)


def _channel_means(image, where: str) -> tuple[float, float]:
    """The mean green and blue of an image, in [0, 1], from its histogram: the image is
    decoded (a fresh copy, its size checked first) but never converted to floats.  The sum of
    the counts is exact, so this is the mean of the float64 channel to the last bit."""
    check_size(image, where)
    img = reopened(image)
    try:
        img.load()
        if img.mode not in ("RGB", "RGBA"):
            img = img.convert("RGB")
        hist = img.histogram()
    except Exception as e:  # PIL raises many kinds
        raise SceneError(f"{where}: cannot read texture: {e}") from None
    n = img.size[0] * img.size[1]
    del img

    def mean(c: int) -> float:
        total = sum(i * k for i, k in enumerate(hist[256 * c:256 * (c + 1)]))
        return float(total) / n / 255.0

    return mean(1), mean(2)


def phong_material(mat, texture: str | None, where: str = "material") -> Material:
    """The Phong Material for a trimesh PBRMaterial (the mapping in the module docstring);
    ``where`` names it in errors."""
    def factor(v, default):
        return default if v is None else float(v)

    b = mat.baseColorFactor
    base = np.ones(4) if b is None else np.asarray(b, np.float64) / (255.0 if np.asarray(
        b).dtype.kind in "ui" else 1.0)
    metallic, rough = factor(mat.metallicFactor, 1.0), factor(mat.roughnessFactor, 1.0)
    mr = getattr(mat, "metallicRoughnessTexture", None)
    if mr is not None:
        g, b = _channel_means(mr, f"{where}.metallicRoughnessTexture")
        metallic *= b
        rough *= g
    metallic, rough = min(max(metallic, 0.0), 1.0), min(max(rough, 0.0), 1.0)
    kd = base[:3] * (1 - metallic)
    ks = 0.04 * (1 - metallic) + base[:3] * metallic
    alpha2 = rough ** 4  # α = r², n = 2/α² − 2
    n = 128.0 if alpha2 <= 2 / 130 else min(max(2 / alpha2 - 2, 0.0), 128.0)
    e = mat.emissiveFactor
    emission = np.zeros(3) if e is None else np.asarray(e, np.float64)[:3]
    mode = (mat.alphaMode or "OPAQUE").lower()
    if mode not in ("opaque", "mask", "blend"):
        mode = "opaque"
    return Material(ambient=(*kd, 1.0), diffuse=(*kd, base[3]), specular=(*ks, 1.0),
                    emission=(*emission, 1.0), shininess=n, alpha=float(base[3]),
                    diffuse_texture=texture, alpha_mode=mode,
                    alpha_cutoff=factor(mat.alphaCutoff, 0.5))


def file_parts(path: Path) -> list[tuple[str, Material, Mesh]]:
    """[(material name, Material, inline Mesh)] for each primitive of a glTF / GLB file."""
    out = [_primitive(path, part) for part in meshfiles.parts(_load(path))]
    if not out:
        raise SceneError(f"mesh file {path.name} holds no triangle mesh")
    return out


def _primitive(path: Path, part: meshfiles.Part) -> tuple[str, Material, Mesh]:
    mat, uv = part.material, part.uv
    f = part.faces
    if np.linalg.det(part.matrix[:3, :3]) < 0:
        f = f[:, ::-1]  # a mirroring node keeps its faces' winding facing out
    texture, image = None, getattr(mat, "baseColorTexture", None)
    if image is not None and not _is_image(image):
        name = getattr(mat, "name", None) or part.name
        raise SceneError(f"{Path(path).name}: material {name!r}: baseColorTexture does not "
                         f"name an image of the file")
    if image is not None and uv is not None:
        texture = f"{Path(path).resolve()}#{part.name}"  # absolute: joined once
    if hasattr(mat, "baseColorFactor"):
        name = getattr(mat, "name", None) or part.name
        material = phong_material(mat, texture, f"{Path(path).name}: material {name!r}")
        double = bool(mat.doubleSided)
    else:  # no material: glTF's default, white, metallic 1, roughness 1, single-sided
        material, double = phong_material(_Default(), None), False
    fields = {"vertices": part.vertices, "faces": f, "normals": part.normals, "uvs": uv,
              "cull": "none" if double else "back", "two_side": double}
    base = Mesh(**{k: a for k, a in fields.items() if a is not None})
    return getattr(mat, "name", None) or part.name, material, base


class _Default:
    """glTF's default material (spec §3.9.6)."""

    baseColorFactor = None
    metallicFactor = roughnessFactor = alphaCutoff = emissiveFactor = alphaMode = None
    metallicRoughnessTexture = None
    doubleSided = False
