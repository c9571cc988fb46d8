"""The float64 reference renderer: the same Scene to the same Image, computed exactly in numpy.

It shares no code with the shaders: its own rasteriser (near/far clipping in homogeneous
coordinates, edge functions at sample positions, perspective-correct barycentrics, depth test in
draw order), its own lighting (OpenGL 2.1 §2.14.1, written from the specification) and fog.  It
is the oracle of the tests and of the speed/accuracy benchmarks.

Besides the image, ``info`` carries per-pixel bookkeeping the tests use to state what they
compare: ``mesh_id`` (index of the visible mesh, -1 for background), ``edge_distance`` (distance
in pixels from the pixel centre to the nearest edge of the visible triangle),
``transparent_edge_distance`` (to the nearest edge of any transparent triangle covering it) and
``mask_margin`` (the smallest |alpha − cutoff| of the alpha_mode mask tests at the pixel: near
0 the GPU's 8-bit texture filtering may decide the other way)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import colorimetry as cm
from ..assets import geometry, photometry, textures
from ..assets import spectra as spectral
from ..assets.gltf_lights import add_file_lights
from ..assets.obj import expand_file_materials
from ..image import Image, to_8bit
from ..scene import Material, Scene, transforms

# Vulkan's standard sample positions (pixel-relative): 1 sample at the centre, 4 in a rotated grid
SAMPLES = {1: [(0.5, 0.5)], 4: [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)]}
SUBPIXEL = 256
ON_SURFACE, SPECULAR_GATE = 1e-6, 1e-5  # see wgsl/lighting.wgsl
_CMP = {
    "less": np.less, "less-equal": np.less_equal, "greater": np.greater,
    "greater-equal": np.greater_equal, "equal": np.equal, "not-equal": np.not_equal,
    "always": lambda a, b: np.ones(np.broadcast(a, b).shape, bool),
    "never": lambda a, b: np.zeros(np.broadcast(a, b).shape, bool),
}


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


@dataclass
class _Lights:
    """Eye-space light parameters, one row per light."""

    pos: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    spot_dir: np.ndarray
    spot_exp: np.ndarray
    spot_cutoff: np.ndarray
    k: np.ndarray
    form: list
    light: list  # the scene's Light of each row
    distribution: list  # per light: photometry table or None


def _eye_lights(scene: Scene, view: np.ndarray) -> _Lights:
    rows = []
    for i, lt in enumerate(scene.lights):
        m = view if lt.space == "world" else np.eye(4)
        sd = m[:3, :3] @ np.asarray(lt.spot_direction, float)
        rows.append((m @ np.asarray(lt.position, float), lt.ambient[:3],
                     scene.light_diffuse(i)[:3], scene.light_specular(i)[:3], _unit(sd),
                     lt.spot_exponent, lt.spot_cutoff,
                     (lt.constant_attenuation, lt.linear_attenuation, lt.quadratic_attenuation),
                     lt.attenuation))
    cols = list(zip(*rows, strict=True)) if rows else [[]] * 9
    arr = [np.asarray(c, float) for c in cols[:8]]
    nb = scene.render.spectral_bins
    if nb and rows:  # spectral: the colours are per-bin spectra
        terms = np.stack([spectral.light_terms(scene, i, nb) for i in range(len(rows))])
        arr[1:4] = terms[:, 0], terms[:, 1], terms[:, 2]
    dist = [spectral.distribution_table(scene, i) for i in range(len(rows))]
    return _Lights(*arr, list(cols[8]), list(scene.lights), dist)


def light_points(scene: Scene, lights: _Lights, p: np.ndarray, n: np.ndarray, mat: Material,
                 vcolor: np.ndarray | None, modulated: bool = False):
    """OpenGL 2.1 eq. 2.1 at eye-space points p with normals n (any length): (k, 4) RGBA;
    with ``modulated`` also the (k, 3) part a diffuse texture scales (see lighting.wgsl)."""
    k = len(p)
    ka = np.broadcast_to(np.asarray(mat.ambient[:3]), (k, 3))
    kd = np.broadcast_to(np.asarray(mat.diffuse[:3]), (k, 3))
    alpha = np.full(k, mat.opacity)
    if vcolor is not None:
        ka = kd = vcolor[:, :3]
        alpha = vcolor[:, 3]
    ks, ke = np.asarray(mat.specular[:3]), np.asarray(mat.emission[:3])
    global_ambient = np.asarray(scene.light_model.ambient[:3])
    nb = scene.render.spectral_bins
    if nb:  # the same equation per wavelength bin, integrated to linear sRGB at the end
        ka, kd, ks, ke = spectral.material_terms(mat, nb)
        ka, kd = np.broadcast_to(ka, (k, nb)), np.broadcast_to(kd, (k, nb))
        if vcolor is not None:  # the colour's spectrum: a combination of the primaries'
            ka = kd = vcolor[:, :3] @ cm.vertex_color_basis(nb)
        global_ambient = spectral.global_ambient(scene, nb)
    n = _unit(n)
    v = _unit(-p) if scene.local_viewer else np.broadcast_to([0.0, 0.0, 1.0], (k, 3))
    c = ke + ka * global_ambient
    mod = ka * global_ambient  # the part a texture scales (RGB only)
    blinn = scene.render.specular == "blinn"
    for i in range(len(lights.pos)):
        lp = lights.pos[i]
        scale = np.ones(k)
        if lp[3] != 0:
            vp = lp[:3] / lp[3] - p  # homogeneous position: the point xyz / w
            d = np.linalg.norm(vp, axis=1)
            # the shaders' f32 tolerances, as rules: a light within 1e-6 of the point's eye
            # distance is on the surface (no direction), specular needs N·L > 1e-5
            on_surface = d <= ON_SURFACE * np.linalg.norm(p, axis=1)
            l_dir = np.where(on_surface[:, None], 0.0, _unit(vp))
            if lights.form[i] == "inverse_square":
                scale = 1.0 / np.maximum(d * d, 1e-30)
            elif lights.form[i] == "range_window":  # KHR_lights_punctual
                window = np.clip(1.0 - (d / lights.light[i].range) ** 4, 0.0, 1.0)
                scale = window / np.maximum(d * d, 1e-30)
            else:
                c1, c2, c3 = lights.k[i]
                scale = 1.0 / np.maximum(c1 + c2 * d + c3 * d * d, 1e-30)
                if lights.form[i] == "clamped":
                    scale = np.minimum(scale, 1.0)
        else:
            l_dir = np.broadcast_to(_unit(lp[:3]), (k, 3))
        if lights.light[i].smooth_cone:  # KHR_lights_punctual's text, 0.001 included
            cos_a = (-l_dir) @ lights.spot_dir[i]
            cos_out = math.cos(math.radians(lights.light[i].spot_outer_angle))
            cos_in = math.cos(math.radians(lights.light[i].spot_inner_angle))
            t = np.clip((cos_a - cos_out) / max(0.001, cos_in - cos_out), 0.0, 1.0)
            scale = scale * t * t
        elif lights.spot_cutoff[i] != 180:
            cos_a = (-l_dir) @ lights.spot_dir[i]
            inside = cos_a >= math.cos(math.radians(lights.spot_cutoff[i]))
            scale = scale * np.where(inside, np.maximum(cos_a, 0.0) ** lights.spot_exp[i], 0.0)
        if lights.distribution[i] is not None:
            scale = scale * photometry.lookup(lights.distribution[i], (-l_dir) @ lights.spot_dir[i])
        ndl = (n * l_dir).sum(1)
        term = ka * lights.ambient[i] + np.maximum(ndl, 0)[:, None] * kd * lights.diffuse[i]
        mod = mod + scale[:, None] * term
        if blinn:
            s = np.maximum((n * _unit(l_dir + v)).sum(1), 0.0)
        else:
            s = np.maximum(((2 * ndl[:, None] * n - l_dir) * v).sum(1), 0.0)
        spec = np.where(ndl > SPECULAR_GATE, s**mat.shininess, 0.0)  # numpy: 0**0 == 1 (GL)
        term = term + spec[:, None] * ks * lights.specular[i]
        c = c + scale[:, None] * term
    if nb:
        c, mod = c @ spectral.weights(nb), mod @ spectral.weights(nb)
    if scene.clamp_color:
        c = np.clip(c, 0.0, 1.0)
    rgba = np.concatenate([c, alpha[:, None]], 1)
    return (rgba, mod) if modulated else rgba


def fog_factor(scene: Scene, z: np.ndarray) -> np.ndarray:
    """s in I = s·I + (1 - s)·I_dc at eye depth z."""
    f = scene.fog
    if f.mode in ("linear", "depth_cue"):
        zb, zf, sb, sf = (f.z_b, f.z_f, f.s_b, f.s_f) if f.mode == "depth_cue" else (
            f.end, f.start, 0.0, 1.0)
        if zf == zb:
            t = (z <= zf).astype(float)
        else:
            t = np.clip((z - zb) / (zf - zb), 0.0, 1.0)
        return sb + t * (sf - sb)
    if f.mode == "exp":
        return np.clip(np.exp(-f.density * z), 0, 1)
    return np.clip(np.exp(-((f.density * z) ** 2)), 0, 1)


def _clip_polygon(verts: np.ndarray) -> list[np.ndarray]:
    """Clip a triangle (rows: clip-space x, y, z, w then attributes) to 0 <= z <= w."""
    poly = list(verts)
    for plane in (lambda v: v[2], lambda v: v[3] - v[2]):
        out = []
        for j in range(len(poly)):
            a, b = poly[j], poly[(j + 1) % len(poly)]
            da, db = plane(a), plane(b)
            if da >= 0:
                out.append(a)
            if (da >= 0) != (db >= 0):
                out.append(a + (b - a) * (da / (da - db)))
        poly = out
        if len(poly) < 3:
            return []
    return [np.stack([poly[0], poly[j], poly[j + 1]]) for j in range(1, len(poly) - 1)]


def _owned_edges(x: np.ndarray, y: np.ndarray, area: float) -> np.ndarray:
    """Which edges (edge i is opposite vertex i) own the pixel centres lying exactly on them: a
    tie rule under which an edge shared by two triangles belongs to exactly one of them (each
    walks it the other way), as the GPU's top-left rule does."""
    sign = 1.0 if area > 0 else -1.0
    owned = []
    for i in range(3):
        dx = (x[(i + 2) % 3] - x[(i + 1) % 3]) * sign
        dy = (y[(i + 2) % 3] - y[(i + 1) % 3]) * sign
        owned.append(dy > 0 or (dy == 0 and dx < 0))
    return np.array(owned)


def _edges(x, y, qx, qy) -> np.ndarray:
    """Barycentric coordinates of points (qx, qy) in triangle (x, y), stacked last."""
    area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
    return np.stack([((x[(i + 2) % 3] - x[(i + 1) % 3]) * (qy - y[(i + 1) % 3])
                      - (y[(i + 2) % 3] - y[(i + 1) % 3]) * (qx - x[(i + 1) % 3])) / area
                     for i in range(3)], -1)


def _covered(x, y, qx, qy) -> np.ndarray:
    """Coverage of points (qx, qy): edge functions on vertices snapped to the rasteriser's
    sub-pixel grid (8 bits, as lavapipe's), with the shared-edge tie rule.  Interpolation
    uses the unsnapped vertices, as the GPU's plane equations do."""
    xs, ys = np.round(x * SUBPIXEL) / SUBPIXEL, np.round(y * SUBPIXEL) / SUBPIXEL
    area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (xs[2] - xs[0]) * (ys[1] - ys[0])
    if area == 0:
        return np.zeros(np.shape(qx), bool)
    b = _edges(xs, ys, qx, qy)
    return ((b > 0) | ((b == 0) & _owned_edges(xs, ys, area))).all(-1)


class _Raster:
    """Per-sample visibility: depth, global triangle id, barycentrics at the pixel centre."""

    def __init__(self, w: int, h: int, samples: int, compare: str, depth_write: bool):
        self.w, self.h = w, h
        # with MSAA a last, extra sample at the centre feeds the bookkeeping (depth, mesh id)
        self.n_color = samples
        self.offsets = SAMPLES[samples] + ([(0.5, 0.5)] if samples > 1 else [])
        s = len(self.offsets)
        self.depth = np.ones((s, h, w))
        self.tri = np.full((s, h, w), -1, np.int64)
        self.bary = np.zeros((s, h, w, 3))
        self.edge = np.full((s, h, w), np.inf)
        self.transparent_edge = np.full((h, w), np.inf)  # nearest edge of any transparent tri
        self.cmp = _CMP[compare]
        self.write = depth_write

    def triangle(self, win: np.ndarray, inv_w: np.ndarray, tid: int, keep=None) -> None:
        """Rasterise one triangle given in window coordinates (x right, y down, z depth).
        ``keep(tid, rows, cols, bary)``: which pixel-centre fragments survive the fragment
        shader (alpha_mode mask discards), evaluated at the centre as the GPU does."""
        x, y, z = win[:, 0], win[:, 1], win[:, 2]
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if area == 0 or not np.isfinite(area):
            return
        x0 = max(int(math.floor(x.min() - 0.5)), 0)
        x1 = min(int(math.ceil(x.max() + 0.5)), self.w - 1)
        y0 = max(int(math.floor(y.min() - 0.5)), 0)
        y1 = min(int(math.ceil(y.max() + 0.5)), self.h - 1)
        if x0 > x1 or y0 > y1:
            return
        px, py = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        edge_len = np.array([math.hypot(x[(i + 2) % 3] - x[(i + 1) % 3],
                                        y[(i + 2) % 3] - y[(i + 1) % 3]) for i in range(3)])

        bc = _edges(x, y, px, py)  # screen-space barycentrics at pixel centres
        pc = bc * inv_w
        with np.errstate(divide="ignore", invalid="ignore"):  # far outside: never used
            pc /= pc.sum(-1, keepdims=True)  # perspective-correct, used for shading
        dist = np.min(np.abs(bc) * abs(area) / edge_len, axis=-1)
        kept = None
        if keep is not None:
            inside = _covered(x, y, px, py)
            for s_off in self.offsets:
                inside |= _covered(x, y, px - 0.5 + s_off[0], py - 0.5 + s_off[1])
            kept = np.zeros(px.shape, bool)
            kept[inside] = keep(tid, (py[inside] - 0.5).astype(np.int64),
                                (px[inside] - 0.5).astype(np.int64), pc[inside])
        for s, (ox, oy) in enumerate(self.offsets):
            qx, qy = px - 0.5 + ox, py - 0.5 + oy
            b = bc if (ox, oy) == (0.5, 0.5) else _edges(x, y, qx, qy)
            inside = _covered(x, y, qx, qy)
            zs = b @ z
            tile = (s, slice(y0, y1 + 1), slice(x0, x1 + 1))
            ok = inside & (zs >= 0) & (zs <= 1) & self.cmp(zs, self.depth[tile])
            if kept is not None:
                ok &= kept
            if not ok.any():
                continue
            if self.write:
                self.depth[tile][ok] = zs[ok]
            self.tri[tile][ok] = tid
            self.bary[tile][ok] = pc[ok]
            self.edge[tile][ok] = dist[ok]


    def fragments(self, win: np.ndarray, inv_w: np.ndarray):
        """Transparent fragments of one triangle at pixel centres that pass the depth test
        against the opaque depth: (rows, cols, depth, perspective-correct barycentrics)."""
        x, y, z = win[:, 0], win[:, 1], win[:, 2]
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        empty = (np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros((0, 3)))
        if area == 0 or not np.isfinite(area):
            return empty
        x0, x1 = max(int(math.floor(x.min())), 0), min(int(math.ceil(x.max())), self.w - 1)
        y0, y1 = max(int(math.floor(y.min())), 0), min(int(math.ceil(y.max())), self.h - 1)
        if x0 > x1 or y0 > y1:
            return empty
        py, px = np.mgrid[y0:y1 + 1, x0:x1 + 1]
        qx, qy = px + 0.5, py + 0.5
        b = _edges(x, y, qx, qy)
        zs = b @ z
        edge_len = np.array([math.hypot(x[(i + 2) % 3] - x[(i + 1) % 3],
                                        y[(i + 2) % 3] - y[(i + 1) % 3]) for i in range(3)])
        dist = b * abs(area) / edge_len  # signed, in pixels
        tile = self.transparent_edge[y0:y1 + 1, x0:x1 + 1]
        np.minimum(tile, np.where((dist >= -1).all(-1), np.abs(dist).min(-1), np.inf), out=tile)
        ok = _covered(x, y, qx, qy) & (zs >= 0) & (zs <= 1)
        ok &= self.cmp(zs, self.depth[-1, y0:y1 + 1, x0:x1 + 1])
        pc = b[ok] * inv_w
        return py[ok], px[ok], zs[ok], pc / pc.sum(-1, keepdims=True)


def composite_exact(fragments: dict, under: np.ndarray) -> np.ndarray:
    """The lecture's I = Σ α_i I_i Π_{b<i}(1 − α_b) + Π(1 − α_b)·I_under per pixel, fragments
    sorted by (depth, draw, primitive); ``under`` is the opaque image (H, W, 4)."""
    h, w = under.shape[:2]
    pix = fragments["row"] * w + fragments["col"]
    order = np.lexsort((fragments["primitive"], fragments["draw"], fragments["depth"], pix))
    pix, rgba = pix[order], fragments["rgba"][order]
    first = np.r_[0, np.flatnonzero(np.diff(pix)) + 1]
    rank = np.arange(len(pix)) - np.repeat(first, np.diff(np.r_[first, len(pix)]))
    acc = np.zeros((h * w, 4))
    trans = np.ones(h * w)
    for k in range(int(rank.max()) + 1 if len(rank) else 0):
        sel = rank == k
        p, c = pix[sel], rgba[sel]
        a = c[:, 3]
        acc[p, :3] += (trans[p] * a)[:, None] * c[:, :3]
        acc[p, 3] += trans[p] * a
        trans[p] *= 1 - a
    return (acc + trans[:, None] * under.reshape(-1, 4)).reshape(h, w, 4)


def _is_transparent(scene: Scene, mesh, md, index: int) -> bool:
    if scene.transparency == "none":
        return False
    vertex_alpha = 1.0 if md.colors is None else float(md.colors[:, 3].min())
    return min(textures.mesh_opacity(scene, mesh, index), vertex_alpha) < 1


class _Texturing:
    """Per triangle (global id): window corners, 1/w and corner texture coordinates, so the
    texture coordinates can be evaluated anywhere in the window, as the GPU's 2×2 quads do."""

    def __init__(self, lod: str = "quad"):
        self.win, self.inv_w, self.uv, self.cw = [], [], [], []
        self.analytic = lod == "analytic"

    def add(self, win, inv_w, uv, cw) -> None:
        self.win.append(win[:, :2])
        self.inv_w.append(inv_w)
        self.uv.append(np.zeros((3, 2)) if uv is None else uv)
        self.cw.append(cw)

    def freeze(self) -> None:
        """Lists to arrays, once every triangle is in."""
        if isinstance(self.win, list):
            n = len(self.win)
            self.win = np.asarray(self.win).reshape(n, 3, 2)
            self.inv_w = np.asarray(self.inv_w).reshape(n, 3)
            self.uv = np.asarray(self.uv).reshape(n, 3, 2)
            self.cw = np.asarray(self.cw).reshape(n, 3, 3)

    def _get(self, tids: np.ndarray):
        """(window xy, 1/w, corner uv, corner weights) rows for ``tids``: from the lists while
        triangles are still being added (one triangle: the mask test), then from arrays."""
        if isinstance(self.win, list):
            if len(tids) and (tids == tids[0]).all():
                t = int(tids[0])
                return tuple(np.broadcast_to(a[t], (len(tids), *np.shape(a[t])))
                             for a in (self.win, self.inv_w, self.uv, self.cw))
            self.freeze()
        return self.win[tids], self.inv_w[tids], self.uv[tids], self.cw[tids]

    def uv_at(self, tids: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        """Perspective-correct (u, v) of triangles ``tids`` at window points (extrapolated
        outside the triangle, as helper invocations are)."""
        win, inv_w, uv, cw = self._get(tids)
        x, y = win[:, :, 0], win[:, :, 1]
        b = np.stack([(x[:, (i + 2) % 3] - x[:, (i + 1) % 3]) * (qy - y[:, (i + 1) % 3])
                      - (y[:, (i + 2) % 3] - y[:, (i + 1) % 3]) * (qx - x[:, (i + 1) % 3])
                      for i in range(3)], 1) * inv_w
        b /= b.sum(1, keepdims=True)
        wts = np.einsum("kp,kpo->ko", b, cw)
        return np.einsum("ko,koc->kc", wts, uv)

    def texel(self, tex, tids, rows, cols, bary) -> np.ndarray:
        """The texture at the fragments: λ from the differences across each pixel's 2×2 quad
        (coarse derivatives: the quad's top-left pixel and its right / lower neighbours, as
        lavapipe), or with ``lod="analytic"`` the exact derivatives at the pixel centre."""
        _, _, uvc, cw = self._get(tids)
        wts = np.einsum("kp,kpo->ko", bary, cw)
        uv = np.einsum("ko,koc->kc", wts, uvc)
        if self.analytic:  # central differences of the exact plane equation, h = 1/64 px
            qx, qy, h = cols + 0.5, rows + 0.5, 1 / 64
            dx = (self.uv_at(tids, qx + h, qy) - self.uv_at(tids, qx - h, qy)) / (2 * h)
            dy = (self.uv_at(tids, qx, qy + h) - self.uv_at(tids, qx, qy - h)) / (2 * h)
            return textures.sample(tex, uv, textures.lod(tex, dx, dy))
        qx, qy = (cols & ~1) + 0.5, (rows & ~1) + 0.5
        base = self.uv_at(tids, qx, qy)
        lam = textures.lod(tex, self.uv_at(tids, qx + 1, qy) - base,
                           self.uv_at(tids, qx, qy + 1) - base)
        return textures.sample(tex, uv, lam)


def render_reference(scene: Scene | dict | str, lod: str = "quad") -> Image:
    """The exact image of ``scene`` in float64.  ``lod``: how texture LOD derivatives are
    taken, ``quad`` (differences across 2×2 pixel quads, as the GPU) or ``analytic``."""
    t0 = time.perf_counter()
    # files' materials (OBJ + MTL: one mesh a material) and lights (glTF)
    scene = expand_file_materials(add_file_lights(Scene.parse(scene)))
    scene = spectral.prepare(scene)  # rgb: spectra reduced to RGB
    r = scene.render
    w, h = r.width, r.height
    view = transforms.view_matrix(scene.camera)
    proj = transforms.projection_matrix(scene.camera, w / h)
    lights = _eye_lights(scene, view)
    ras = _Raster(w, h, r.msaa, r.depth_test, r.depth_write)

    # per triangle (global id): mesh index, corner attributes for shading, facing
    tri_mesh, tri_front, corners = [], [], []  # corners: (mesh, face, weights of its corners)
    per_mesh = {}
    texturing = _Texturing(lod)

    def side_material(mi: int, front: np.ndarray) -> tuple:
        """Front or back material of mesh mi per fragment (back only when two-sided)."""
        m = scene.meshes[mi]
        two = scene.mesh_two_side(m)
        return np.asarray(front) | (not two), scene.material_of(m.material), \
            scene.material_of(m.back_material or m.material)

    def masked(mi: int) -> bool:
        m = scene.meshes[mi]
        return mi in mesh_tex and "mask" in (scene.material_of(m.material).alpha_mode,
                                              scene.material_of(m.back_material
                                                                or m.material).alpha_mode)

    def keep(tid: int, rows, cols, bary) -> np.ndarray:
        """alpha_mode mask: fragments whose alpha (material or vertex, times texel) is at least
        the cutoff (the GPU's test in mesh.wgsl apply_texture)."""
        if not len(rows):
            return np.zeros(0, bool)
        mi = tri_mesh[tid]
        tids = np.full(len(rows), tid)
        t = texturing.texel(mesh_tex[mi], tids, rows, cols, bary)
        fr, fm, bm = side_material(mi, np.full(len(rows), tri_front[tid]))
        alpha = np.where(fr, fm.opacity, bm.opacity)
        cols_v = per_mesh_colors[mi]
        if cols_v is not None:
            f = scene_faces[mi][corners[tid][1]]
            wts = bary @ corners[tid][2]
            alpha = wts @ cols_v[f, 3]
        a = alpha * t[:, 3]
        cut = np.where(fr, fm.alpha_cutoff, bm.alpha_cutoff)
        mode_mask = np.where(fr, fm.alpha_mode == "mask", bm.alpha_mode == "mask")
        np.minimum.at(mask_margin, (rows, cols), np.where(mode_mask, np.abs(a - cut), np.inf))
        return ~mode_mask | (a >= cut)

    mask_margin = np.full((h, w), np.inf)  # per pixel: min |alpha − cutoff| of mask tests
    per_mesh_colors: dict = {}
    scene_faces: dict = {}
    mesh_tex = {}  # mesh index -> (Texture, material index per facing) for textured meshes
    pending = []  # transparent triangles: (tid, window coords, 1/w), after all opaque ones
    gl_flat = scene.is_gl
    for mi, mesh in enumerate(scene.meshes):
        mapped = textures.mesh_material(scene, mesh, f"meshes.{mi}")
        md = geometry.build(mesh, scene.base_dir, f"meshes.{mi}", uv=mapped is not None)
        spectral.check_rgb_only(r, f"meshes.{mi}", mapped is not None)
        transparent = _is_transparent(scene, mesh, md, mi)
        if mapped is not None:
            mesh_tex[mi] = textures.load(mapped, scene.base_dir,
                                         textures.material_path(mesh, mi))
        mv = view @ mesh.transform.to_matrix()
        nm = np.linalg.inv(mv[:3, :3]).T
        pe = md.positions @ mv[:3, :3].T + mv[:3, 3]
        ne = md.normals @ nm.T
        front_m = scene.material_of(mesh.material)
        back_m = scene.material_of(mesh.back_material or mesh.material)
        faces = md.faces
        cols = md.colors
        per_mesh_colors[mi], scene_faces[mi] = cols, faces
        # lit colours where shading is not per fragment: per vertex, or per face for flat
        lit = None
        if r.shading == "gouraud":
            lit = _lit_both(scene, lights, pe, ne, cols, front_m, back_m, mesh)
            lit = (lit[0][faces], lit[1][faces])  # (F, 3, 4) each
        elif r.shading == "flat":
            tri_p = pe[faces]
            if gl_flat:
                sp, sn = tri_p[:, 2], ne[faces[:, 2]]
                sc = None if cols is None else cols[faces[:, 2]]
            else:
                sp = tri_p.mean(1)
                sn = np.cross(tri_p[:, 1] - tri_p[:, 0], tri_p[:, 2] - tri_p[:, 0])
                sc = None if cols is None else cols[faces].mean(1)
            fl = _lit_both(scene, lights, sp, sn, sc, front_m, back_m, mesh)
            lit = (np.repeat(fl[0][:, None], 3, 1), np.repeat(fl[1][:, None], 3, 1))
        clip = np.c_[pe, np.ones(len(pe))] @ proj.T
        for fi, f in enumerate(faces):
            attrs = np.c_[clip[f], np.eye(3)]  # carry corner weights through clipping
            for piece in _clip_polygon(attrs):
                wv = piece[:, 3]
                ndc = piece[:, :3] / wv[:, None]
                win = np.c_[(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h, ndc[:, 2]]
                sa = ((ndc[1, 0] - ndc[0, 0]) * (ndc[2, 1] - ndc[0, 1])
                      - (ndc[2, 0] - ndc[0, 0]) * (ndc[1, 1] - ndc[0, 1]))
                front = (sa > 0) == (r.front_face == "ccw")
                cull = scene.mesh_cull(mesh)
                if (cull == "back" and not front) or (cull == "front" and front):
                    continue
                tid = len(tri_mesh)
                tri_mesh.append(mi)
                tri_front.append(front)
                corners.append((mi, fi, piece[:, 4:7]))
                texturing.add(win, 1.0 / wv, None if md.uv is None else md.uv[f], piece[:, 4:7])
                if transparent:
                    pending.append((tid, win, 1.0 / wv))
                else:
                    ras.triangle(win, 1.0 / wv, tid, keep if masked(mi) else None)
        per_mesh[mi] = (pe, ne, cols, faces, front_m, back_m, lit)

    tri_mesh_a = np.asarray(tri_mesh, np.int64)
    tri_front_a = np.asarray(tri_front, bool)

    texturing.freeze()

    def shade(tids: np.ndarray, bary: np.ndarray, rows: np.ndarray,
              cols_px: np.ndarray) -> np.ndarray:
        """Lit, fogged RGBA of triangles ``tids`` at perspective-correct barycentrics, at
        window pixels (rows, cols_px)."""
        out = np.zeros((len(tids), 4))
        if not len(tids):
            return out
        # corner weights of each clipped piece, mapped back onto the original triangle corners
        cw = np.stack([corners[t][2] for t in tids])  # (k, 3 piece corners, 3 orig corners)
        wts = np.einsum("kp,kpo->ko", bary, cw)
        face_idx = np.array([corners[t][1] for t in tids])
        meshes = tri_mesh_a[tids]
        fronts = tri_front_a[tids]
        eye_z = np.zeros(len(tids))
        for mi in np.unique(meshes):
            pe, ne, cols, faces, front_m, back_m, lit = per_mesh[mi]
            k = meshes == mi
            f = faces[face_idx[k]]
            wk = wts[k][:, :, None]
            p = (pe[f] * wk).sum(1)
            eye_z[k] = -p[:, 2]
            two = scene.mesh_two_side(scene.meshes[mi])
            fr = fronts[k] if two else np.ones(k.sum(), bool)
            if r.shading == "phong":
                n = (ne[f] * wk).sum(1)
                vc = None if cols is None else (cols[f] * wk).sum(1)
                res = np.zeros((k.sum(), 7))
                for side, mat, sign in ((fr, front_m, 1.0), (~fr, back_m, -1.0)):
                    if side.any():
                        res[side] = np.concatenate(light_points(
                            scene, lights, p[side], sign * n[side], mat,
                            None if vc is None else vc[side], modulated=True), 1)
            else:
                fsel = face_idx[k]
                front_c = (lit[0][fsel] * wk).sum(1)
                back_c = (lit[1][fsel] * wk).sum(1)
                res = np.where(fr[:, None], front_c, back_c)
            if mi in mesh_tex:  # mesh.wgsl apply_texture
                t = texturing.texel(mesh_tex[mi], tids[k], rows[k], cols_px[k], bary[k])
                rgb = res[:, :3] + (t[:, :3] - 1) * res[:, 4:7]
                if scene.clamp_color:
                    rgb = np.clip(rgb, 0.0, 1.0)
                modes = np.where(fr, front_m.alpha_mode, back_m.alpha_mode)
                alpha = np.where(modes == "blend", res[:, 3] * t[:, 3], 1.0)
                res = np.c_[rgb, alpha]
            out[k] = res[:, :4]
        if scene.fog is not None and scene.fog.mode != "none":
            s = fog_factor(scene, eye_z)[:, None]
            out[:, :3] = s * out[:, :3] + (1 - s) * np.asarray(scene.fog.color[:3])
        return out

    hdr = np.zeros((len(ras.offsets), h, w, 4))
    hdr[:] = scene.background
    sel = np.nonzero(ras.tri >= 0)
    hdr[sel] = shade(ras.tri[sel], ras.bary[sel], sel[1], sel[2])
    samples = hdr[: ras.n_color]
    if not r.hdr:  # an 8-bit target stores every sample clamped to [0, 1]; then the resolve
        samples = np.clip(samples, 0.0, 1.0)
    hdr_px = samples.mean(0)
    layers = np.zeros((h, w), np.int64)  # transparent depth complexity per pixel
    if pending:
        frags = {k: [] for k in ("row", "col", "depth", "draw", "primitive", "tid", "bary")}
        for tid, win, inv_w in pending:
            rows, cols, zs, bc = ras.fragments(win, inv_w)
            for key, val in (("row", rows), ("col", cols), ("depth", zs), ("bary", bc),
                             ("tid", np.full(len(zs), tid)),
                             ("draw", np.full(len(zs), corners[tid][0])),
                             ("primitive", np.full(len(zs), corners[tid][1]))):
                frags[key].append(val)
        frags = {k: np.concatenate(v) for k, v in frags.items()}
        np.add.at(layers, (frags["row"], frags["col"]), 1)
        frags["rgba"] = shade(frags["tid"], frags["bary"], frags["row"], frags["col"])
        # an 8-bit framebuffer holds the opaque image clamped to [0, 1] before anything is
        # composited over it; a float one holds it as computed
        under = hdr_px if r.hdr else np.clip(hdr_px, 0.0, 1.0)
        hdr_px = composite_exact(frags, under)
    centre = ras.tri[-1]
    mesh_id = np.where(centre >= 0, tri_mesh_a[np.maximum(centre, 0)]
                       if len(tri_mesh_a) else -1, -1)
    color = to_8bit(hdr_px, scene.output)
    depth = ras.depth[-1].astype(np.float32) if r.depth else None
    info = {"adapter": "reference (float64 numpy)", "mesh_id": mesh_id,
            "edge_distance": ras.edge[-1], "transparent_edge_distance": ras.transparent_edge,
            "mask_margin": mask_margin,
            "transparent_fragments": int(layers.sum()), "depth_complexity": layers,
            "ms": {"total": 1e3 * (time.perf_counter() - t0)}}
    return Image(color, hdr_px, depth, info)



def _lit_both(scene, lights, p, n, cols, front_m, back_m, mesh):
    """Front and back (k, 7) rows: RGBA and the part a texture scales."""
    front = np.concatenate(light_points(scene, lights, p, n, front_m, cols, modulated=True), 1)
    if not scene.mesh_two_side(mesh):
        return front, front
    return front, np.concatenate(light_points(scene, lights, p, -n, back_m, cols,
                                              modulated=True), 1)
