"""The prepared scene: everything a scene refers to, loaded once a frame, in one place.  The
plan, the GPU renderer and the reference read what they draw from a :class:`Prepared` and
open no file themselves (pbrt-v4's ``BasicScene`` -> ``Create*`` step is the model): the
expanded scene, each mesh's built geometry and texture, the meshes' opacity for the
opaque / transparent split, the lights' intensity diagrams and the spectral terms."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from .. import colorimetry as cm
from ..memory import Held, LruCache, MiB
from ..scene import Material, Mesh, Scene
from ..scene.paths import resolve
from . import geometry, spectra, textures
from .cache import register
from .geometry import MeshData
from .images import Scope
from .textures import Texture


@dataclass(frozen=True)
class MaterialPairs:
    """Each mesh's (material, back_material) references as ``kinds[mesh]``, an index into the
    scene's distinct pairs (by identity: the scene holds the objects, so ids stay), with
    ``firsts[kind]``, the first mesh naming that pair, and the pair resolved: ``fronts[kind]``
    and ``backs[kind]`` (Scene.material_of; the back is the front when none is named).  What
    depends on a mesh's materials alone is computed once a kind."""

    kinds: np.ndarray  # (meshes,) intp
    firsts: list[int]
    fronts: list[Material]
    backs: list[Material]

    @classmethod
    def of(cls, scene: Scene) -> MaterialPairs:
        seen: dict = {}  # (id, id) -> kind, numbered in order of first appearance
        firsts: list[int] = []
        fronts: list[Material] = []
        backs: list[Material] = []
        kinds = []
        material_of = scene.material_of
        for i, (a, b) in enumerate(map(attrgetter("material", "back_material"), scene.meshes)):
            k = seen.get((id(a), id(b)))
            if k is None:
                k = seen[(id(a), id(b))] = len(firsts)
                firsts.append(i)
                front = material_of(a)
                fronts.append(front)
                backs.append(front if b is None else material_of(b))
            kinds.append(k)
        return cls(np.array(kinds, np.intp), firsts, fronts, backs)

    def each(self, values: list) -> list:
        """Per-kind ``values`` as a per-mesh list."""
        return [values[k] for k in self.kinds.tolist()]


@dataclass(frozen=True, eq=False)
class Geometry:
    """A mesh's arrays as drawn: ``data`` (indexed, model space) and, under flat shading,
    ``flat`` (geometry.flat_arrays: de-indexed, one shade point a face).  ``key`` is what
    they are a pure function of, so device buffers are kept by it."""

    key: tuple
    data: MeshData
    flat: tuple | None = None

    @property
    def nbytes(self) -> int:
        arrays = (*vars(self.data).values(), *(self.flat or ()))
        return sum(a.nbytes for a in arrays if isinstance(a, np.ndarray))


@dataclass(frozen=True, eq=False)
class Spectra:
    """render.color = spectral:N: the scene's colours per wavelength bin (spectra.py)."""

    weights: np.ndarray  # (n, 3): per-bin power -> linear sRGB
    global_ambient: np.ndarray  # (n,)
    vertex_basis: np.ndarray  # (3, n): the sRGB primaries' reflectances
    lights: list[np.ndarray]  # per light (3, n): ambient, diffuse, specular power
    materials: dict[Material, np.ndarray]  # (4, n) for every material a mesh can name


@dataclass(frozen=True, eq=False)
class Prepared:
    """A scene with what it refers to loaded: see the module's docstring.  Per-mesh lists are
    in ``scene.meshes``' order; meshes sharing a source share one object."""

    scene: Scene  # expanded: file lights and materials, spectra reduced for rgb, framing
    pairs: MaterialPairs
    mapped: list[Material | None]  # per mesh: the material whose texture it samples
    geometry: list[Geometry]
    textures: list[Texture | None]
    opacity: np.ndarray  # per mesh: the materials' opacity times a blended texture's lowest
    distributions: list[np.ndarray | None]  # per light: its resampled intensity diagram
    spectra: Spectra | None  # render.color = spectral:N only
    texels: int  # what this preparation decoded (images.texel_budget's count)


# built geometry by key: a repeated frame builds none (bytes of its arrays, then entries)
GEOMETRY = register(LruCache("geometry", 256 * MiB, 256))


def load(scene: Scene, scope: Scope) -> Prepared:
    """What the expanded ``scene`` refers to, loaded, within the texel budget ``scope``."""
    pairs = MaterialPairs.of(scene)
    kinds = list(zip(pairs.fronts, pairs.backs, pairs.firsts, strict=True))
    mapped = pairs.each([textures.pair_material(f, b, i) for f, b, i in kinds])
    built = _geometry(scene, mapped)
    if scene.render.spectral_bins:
        for i, t in enumerate(mapped):
            spectra.check_rgb_only(scene.render, f"meshes.{i}", t is not None)
    texs = _textures(scene, mapped)
    opacity = np.array([_opacity(f, b, mapped[i], texs[i]) for f, b, i in kinds],
                       np.float64).reshape(-1)[pairs.kinds]
    dist = [spectra.distribution_table(scene, i) for i in range(len(scene.lights))]
    return Prepared(scene, pairs, mapped, built, texs, opacity, dist, _spectra(scene),
                    scope.used)


def _geometry(scene: Scene, mapped: list) -> list[Geometry]:
    """Each mesh's Geometry.  Primitives are looked up by their parameters first: a thousand
    copies of one cube cost a tuple and a dictionary lookup each (and share one object)."""
    flat = scene.render.shading == "flat"
    gl = flat and scene.is_gl
    seen: dict = {}
    out = []
    for i, m in enumerate(scene.meshes):
        uv = mapped[i] is not None
        if m.primitive is None:
            out.append(_built(m, i, scene, (_mesh_key(m, scene), uv, flat, gl)))
            continue
        params = _PRIMITIVE_PARAMS(m)
        g = seen.get((params, uv))
        if g is None:
            g = seen[(params, uv)] = _built(m, i, scene, (repr(params), uv, flat, gl))
        out.append(g)
    return out


_PRIMITIVE_PARAMS = attrgetter("primitive", "subdivisions", "radius", "tube_radius", "size",
                               "normal_mode")  # what a primitive's arrays are made of


def _built(mesh: Mesh, i: int, scene: Scene, key: tuple) -> Geometry:
    g = GEOMETRY.get(key)
    if g is None:
        md = geometry.build(mesh, scene.base_dir, f"meshes.{i}", uv=key[1])
        g = Geometry(key, md, geometry.flat_arrays(md, key[3]) if key[2] else None)
        GEOMETRY.put(key, g, g.nbytes)
    return g


def _mesh_key(mesh: Mesh, scene: Scene) -> str:
    """What a mesh's arrays depend on: its file (path, time and size) or its inline arrays'
    content (polygons included); with its normal mode."""
    if mesh.file is not None:
        p = resolve(mesh.file, scene.base_dir, "meshes.file")
        st = p.stat() if p.is_file() else None
        return repr((str(p), st and st.st_mtime_ns, st and st.st_size, mesh.normal_mode))
    hit = _INLINE_KEYS.get(Held(mesh))  # (Meshes are immutable: the same one, the same key)
    if hit is not None:
        return hit[0]
    h = hashlib.blake2b(mesh.normal_mode.encode(), digest_size=16)
    for a, dt in zip(_inline_arrays(mesh), _INLINE_DTYPES, strict=True):
        h.update(b"-" if a is None else np.asarray(a, dt).tobytes())
    if mesh.polygons is not None:
        h.update(b"polygons" + np.asarray(mesh.polygons, np.int64).tobytes())
    held = _held_bytes(mesh)
    _INLINE_KEYS.put(Held(mesh), (h.hexdigest(), held), held)
    return h.hexdigest()


_INLINE_DTYPES = (np.float64, np.int64, np.float64, np.float64, np.float64)


def _inline_arrays(mesh: Mesh) -> tuple:
    return mesh.vertices, mesh.faces, mesh.normals, mesh.colors, mesh.uvs


def _held_bytes(mesh: Mesh) -> int:
    """What keeping a Mesh alive for its key holds: its inline arrays."""
    return sum(np.asarray(a).nbytes for a in (*_inline_arrays(mesh), mesh.polygons)
               if a is not None)


# inline meshes' content keys by Mesh object: a repeated frame of a parsed scene hashes none.
# The entry holds the Mesh (so its id stays its own), hence a budget in the bytes it keeps.
INLINE_KEYS_BYTES = 64 << 20
_INLINE_KEYS = LruCache("inline_mesh_keys", INLINE_KEYS_BYTES, 4096)


def _textures(scene: Scene, mapped: list) -> list[Texture | None]:
    """Each mesh's texture; a material shared by many meshes is loaded once."""
    loaded: dict = {}  # id(material) -> Texture (the scene holds the materials)
    out = []
    for i, (m, t) in enumerate(zip(scene.meshes, mapped, strict=True)):
        if t is not None and id(t) not in loaded:
            loaded[id(t)] = textures.load(t, scene.base_dir, textures.material_path(m, i))
        out.append(None if t is None else loaded[id(t)])
    return out


def _opacity(front: Material, back: Material, mapped: Material | None,
             tex: Texture | None) -> float:
    """Opacity for the opaque / transparent split: the lower of the front and back materials'
    (Material.split_opacity, as Scene.material_opacity) times, for a blended mapped material,
    its texture's lowest alpha."""
    alpha = front.split_opacity
    if back is not front:
        alpha = min(alpha, back.split_opacity)
    if tex is not None and mapped.alpha_mode == "blend" and alpha > 0:
        alpha = min(alpha, alpha * tex.min_alpha)
    return alpha


def _spectra(scene: Scene) -> Spectra | None:
    n = scene.render.spectral_bins
    if not n:
        return None
    mats = dict.fromkeys([Material(), *scene.materials.values(),
                          *(r for m in scene.meshes for r in (m.material, m.back_material)
                            if isinstance(r, Material))])
    return Spectra(spectra.weights(n), spectra.global_ambient(scene, n),
                   cm.vertex_color_basis(n),
                   [spectra.light_terms(scene, i, n) for i in range(len(scene.lights))],
                   {m: spectra.material_terms(m, n) for m in mats})
