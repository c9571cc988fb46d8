"""The scene description: one validated, immutable schema for the Python API and JSON files.

Field names follow glLight / glMaterial.  Fields left out take the defaults of the scene's
``render.profile``:

* ``gl``: OpenGL 2.1's defaults (light 0 white diffuse and specular, other lights black; material
  ambient 0.2, diffuse 0.8; global ambient 0.2; infinite viewer; linear output; clear colour 0;
  lit colours clamped to [0, 1] where fixed-function OpenGL clamps them; flat shading takes the
  colour of each triangle's last vertex, GL's provoking vertex; no blending: alpha is written,
  not composited, as with GL_BLEND disabled).
* ``standard`` (the default): every light defaults to white diffuse and specular, local viewer,
  sRGB-encoded output, opaque black background, no clamping before the final encode, flat shading
  evaluates the lighting once per face at its centroid with the face normal, and surfaces with
  alpha < 1 composited exactly (``transparency`` = ``exact``; ``sorted`` with MSAA).

Errors are pydantic ``ValidationError``\\ s wrapped in :class:`SceneError`, whose message names the
field path (``lights.0.spot_cutoff``) and the allowed range.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from ..colorimetry import MAX_BINS as MAX_SPECTRAL_BINS
from . import transforms

MAX_LIGHTS = 512  # the uniform array's size; wgsl/structs.wgsl declares the same (a test checks)
MAX_MATERIALS = 256
MIN_BINS, MAX_BINS = 4, MAX_SPECTRAL_BINS  # render.color = spectral:N (N = 405: 1 nm bins)


class SceneError(ValueError):
    """An invalid scene. The message names each offending field path and its allowed range."""


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError("must be a finite number (no NaN or inf)")
    return v


Finite = Annotated[float, AfterValidator(_finite)]
NonNeg = Annotated[float, AfterValidator(_finite), Field(ge=0)]
Unit = Annotated[float, AfterValidator(_finite), Field(ge=0, le=1)]


def _listed(v: Any) -> Any:
    """numpy arrays (and scalars) become plain lists, so the Python API takes them too."""
    return v.tolist() if isinstance(v, (np.ndarray, np.generic)) else v


def _rgba(v: Any) -> Any:
    """Accept RGB or RGBA; RGB gets alpha 1."""
    v = _listed(v)
    if isinstance(v, (list, tuple)) and len(v) == 3:
        return [*v, 1.0]
    return v


Listed = BeforeValidator(_listed)
RGBA = Annotated[tuple[Finite, Finite, Finite, Finite], BeforeValidator(_rgba)]
Vec3 = Annotated[tuple[Finite, Finite, Finite], Listed]
Vec4 = Annotated[tuple[Finite, Finite, Finite, Finite], Listed]

WHITE = (1.0, 1.0, 1.0, 1.0)
BLACK = (0.0, 0.0, 0.0, 1.0)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Camera(_Model):
    """gluLookAt + gluPerspective, or glOrtho (``left/right/bottom/top`` or a view ``height``)."""

    projection: Literal["perspective", "orthographic"] = "perspective"
    eye: Vec3 = (0.0, 0.0, 5.0)
    center: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fovy: Annotated[float, Field(gt=0, lt=180)] = 45.0
    near: Finite = 0.1
    far: Finite = 100.0
    height: Annotated[float, Field(gt=0)] = 2.0
    left: Finite | None = None
    right: Finite | None = None
    bottom: Finite | None = None
    top: Finite | None = None

    @model_validator(mode="after")
    def _check(self) -> Camera:
        if not self.near < self.far:
            raise ValueError(f"near ({self.near}) must be < far ({self.far})")
        if self.projection == "perspective" and self.near <= 0:
            raise ValueError(f"near ({self.near}) must be > 0 for a perspective camera")
        view = np.subtract(self.center, self.eye)
        if np.linalg.norm(view) == 0:
            raise ValueError("eye and center must differ")
        up = np.asarray(self.up, float)
        if np.linalg.norm(up) == 0:
            raise ValueError("up must be a non-zero vector")
        if np.linalg.norm(np.cross(view, up)) <= 1e-12 * np.linalg.norm(view) * np.linalg.norm(up):
            raise ValueError("up must not be parallel to the view direction (center - eye)")
        ortho = [self.left, self.right, self.bottom, self.top]
        if any(v is not None for v in ortho):
            if any(v is None for v in ortho):
                raise ValueError("left, right, bottom and top must be given together")
            if not (self.left < self.right and self.bottom < self.top):
                raise ValueError("need left < right and bottom < top")
        return self


def _spectrum_shorthand(v: Any) -> Any:
    """A list is ``values``; a string names a built-in spectrum."""
    v = _listed(v)
    if isinstance(v, (list, tuple)):
        return {"values": v}
    if isinstance(v, str):
        return {"named": v}
    return v


class Spectrum(_Model):
    """A function of wavelength (nm), one of: ``values`` evenly spaced over 380–780 nm (at least
    2; a list is accepted for the whole object), ``wavelengths`` + ``values`` (increasing, in
    300–900 nm), ``named`` ``D65`` / ``E`` (equal energy), or a Gaussian band ``peak_nm`` with
    ``fwhm_nm`` (narrow-band sources: sodium lamps, lasers).  Values are linear between samples
    and held at the ends.  For lights and emission they are relative spectral power (normalised to
    the luminance of D65); for reflectances the reflectance itself."""

    values: Annotated[tuple[NonNeg, ...], Listed] | None = None
    wavelengths: Annotated[tuple[Finite, ...], Listed] | None = None
    named: Literal["D65", "E"] | None = None
    peak_nm: Annotated[Finite, Field(ge=300, le=900)] | None = None
    fwhm_nm: Annotated[Finite, Field(gt=0, le=1000)] | None = None

    @model_validator(mode="after")
    def _check(self) -> Spectrum:
        kinds = [self.values is not None, self.named is not None, self.peak_nm is not None]
        if sum(kinds) != 1:
            raise ValueError("give exactly one of values (+ wavelengths), named, or peak_nm "
                             "(+ fwhm_nm)")
        if (self.peak_nm is None) != (self.fwhm_nm is None):
            raise ValueError("peak_nm and fwhm_nm go together")
        if self.values is not None:
            if len(self.values) < 2:
                raise ValueError(f"values needs at least 2 samples (got {len(self.values)})")
            if self.wavelengths is not None:
                wl = np.asarray(self.wavelengths)
                if len(wl) != len(self.values):
                    raise ValueError(f"wavelengths has {len(wl)} entries, values "
                                     f"{len(self.values)}: need one per value")
                if np.any(np.diff(wl) <= 0) or wl[0] < 300 or wl[-1] > 900:
                    raise ValueError("wavelengths must increase, within 300..900 nm")
        elif self.wavelengths is not None:
            raise ValueError("wavelengths belong with values")
        return self

    def sampled(self) -> tuple[np.ndarray, np.ndarray]:
        """(wavelengths, values) to interpolate linearly."""
        from ..colorimetry import LAMBDA_MAX, LAMBDA_MIN, tables

        if self.named == "D65":
            wl, _, d65 = tables()
            return wl, d65
        if self.named == "E":
            return np.array([LAMBDA_MIN, LAMBDA_MAX]), np.ones(2)
        if self.peak_nm is not None:
            wl = np.arange(300.0, 900.01, 0.25)
            sigma = self.fwhm_nm / (2 * math.sqrt(2 * math.log(2)))
            return wl, np.exp(-0.5 * ((wl - self.peak_nm) / sigma) ** 2)
        v = np.asarray(self.values, float)
        wl = (np.asarray(self.wavelengths, float) if self.wavelengths is not None
              else np.linspace(LAMBDA_MIN, LAMBDA_MAX, len(v)))
        return wl, v


SpectrumField = Annotated[Spectrum, BeforeValidator(_spectrum_shorthand)]


class Distribution(_Model):
    """A light's intensity diagram about its ``spot_direction`` (axially symmetric): a table
    ``angles_deg`` (increasing, 0..180) with ``intensity`` (>= 0, any unit), or ``ies``, an IES
    LM-63 file (relative paths: relative to the scene file; several horizontal planes are
    averaged over the azimuth).  It multiplies the light by I(θ) / max I (see photometry.py)."""

    angles_deg: Annotated[tuple[Finite, ...], Listed] | None = None
    intensity: Annotated[tuple[NonNeg, ...], Listed] | None = None
    ies: str | None = None

    @model_validator(mode="after")
    def _check(self) -> Distribution:
        table = self.angles_deg is not None or self.intensity is not None
        if table == (self.ies is not None):
            raise ValueError("give angles_deg + intensity, or ies")
        if table:
            a, i = self.angles_deg or (), self.intensity or ()
            if len(a) < 2 or len(a) != len(i):
                raise ValueError(f"angles_deg and intensity need the same length >= 2 "
                                 f"(got {len(a)} and {len(i)})")
            if np.any(np.diff(a) <= 0) or a[0] < 0 or a[-1] > 180:
                raise ValueError("angles_deg must increase, within 0..180")
            if not any(i):
                raise ValueError("intensity must not be all 0")
        return self


# Material.alpha_mode, in the order of the WGSL constants ALPHA_<MODE> (plan/structs.py makes
# them from ALPHA_MODES): the Literal is the one list, the tuple its values.
AlphaMode = Literal["blend", "mask", "opaque"]
ALPHA_MODES: tuple[str, ...] = get_args(AlphaMode)


class Material(_Model):
    """glMaterial: colours are RGBA (RGB accepted).  The fragment's alpha is the diffuse alpha,
    overridden by ``alpha`` when given, or derived from Beer–Lambert absorption: a slab of
    ``thickness`` t with absorption coefficient ``absorption`` σ passes e^(−σt) of the light
    behind it, so α = 1 − e^(−σt) (``alpha_model`` = ``exponential``), or the lecture's
    linearisation α = min(σt, 1) (``linear``).

    Textures (see wgpu_shade/textures.py): ``diffuse_texture`` is an image file (PNG, JPEG, ...;
    relative to the scene file, for the service an uploaded file), sRGB-encoded, mipmapped and
    sampled trilinearly with repeat wrapping at the mesh's texture coordinates.  Its colour
    multiplies k_a and k_d (the surface's colour), its alpha the fragment's alpha;
    ``alpha_texture`` (MTL ``map_d``) is one more alpha factor.  Emission and specular are not
    textured.  ``alpha_mode`` (glTF's): ``blend`` composites alpha < 1 (the transparency modes);
    ``mask`` discards fragments whose alpha is below ``alpha_cutoff`` and draws the rest opaque;
    ``opaque`` ignores alpha (drawn with alpha 1)."""

    ambient: RGBA = (0.2, 0.2, 0.2, 1.0)
    diffuse: RGBA = (0.8, 0.8, 0.8, 1.0)
    specular: RGBA = (0.0, 0.0, 0.0, 1.0)
    emission: RGBA = (0.0, 0.0, 0.0, 1.0)
    shininess: Annotated[NonNeg, Field(description="Phong exponent n, >= 0")] = 0.0
    alpha: Unit | None = None
    absorption: NonNeg | None = None
    thickness: NonNeg = 1.0
    alpha_model: Literal["exponential", "linear"] = "exponential"
    # spectra (render.color = spectral:N): reflectances replace the RGB of ambient / diffuse /
    # specular; the emission spectrum is coloured by ``emission`` as a light's is (see Light)
    ambient_spectrum: SpectrumField | None = None
    diffuse_spectrum: SpectrumField | None = None
    specular_spectrum: SpectrumField | None = None
    emission_spectrum: SpectrumField | None = None
    diffuse_texture: Annotated[str, Field(min_length=1)] | None = None
    alpha_texture: Annotated[str, Field(min_length=1)] | None = None
    alpha_mode: AlphaMode = "blend"
    alpha_cutoff: Unit = 0.5

    @model_validator(mode="after")
    def _check(self) -> Material:
        if self.alpha is not None and self.absorption is not None:
            raise ValueError("give alpha or absorption (Beer–Lambert), not both")
        return self

    @property
    def opacity(self) -> float:
        """The material's alpha (1 for ``alpha_mode`` opaque); for mask, the value the
        cutoff tests (times the texture's alpha, per fragment)."""
        if self.alpha_mode == "opaque":
            return 1.0
        if self.absorption is not None:
            st = self.absorption * self.thickness
            return -math.expm1(-st) if self.alpha_model == "exponential" else min(st, 1.0)
        return self.diffuse[3] if self.alpha is None else self.alpha


# Light.attenuation, the distance laws of positional lights, in the order of the WGSL constants
# ATT_<FORM> (plan/structs.py makes them and the all-forms mask from ATTENUATION_FORMS; the
# shader has one function per form): the Literal is the one list, the tuple its values.
AttenuationForm = Literal["gl", "clamped", "inverse_square", "range_window"]
ATTENUATION_FORMS: tuple[str, ...] = get_args(AttenuationForm)


class Light(_Model):
    """glLight. ``position`` w = 0 is a directional light (xyz points *towards* the light).

    ``attenuation`` picks the distance law for positional lights:
    ``gl`` 1/(c1 + c2·d + c3·d²) with c1..c3 = constant/linear/quadratic_attenuation;
    ``clamped`` min(that, 1), the lecture's form; ``inverse_square`` 1/d²;
    ``range_window`` max(min(1 − (d/range)⁴, 1), 0)/d², glTF KHR_lights_punctual's (needs
    ``range``: the light reaches nothing beyond it).
    ``space`` = ``world`` (glLight after gluLookAt) or ``camera`` (a headlight: position and
    spot direction are in eye coordinates, as with an identity modelview).
    A spot light is any light with ``spot_cutoff`` != 180 (degrees, in [0, 90]): OpenGL's
    cone, (−L·L')^p inside, 0 outside; or any light with ``spot_outer_angle``: KHR_lights_punctual's
    smooth cone, t² with t = clamp((−L·L' − cos outer)/(cos inner − cos outer), 0, 1), angles in
    degrees with 0 <= ``spot_inner_angle`` < ``spot_outer_angle`` <= 90 (it replaces
    ``spot_exponent`` and ``spot_cutoff``).
    ``spectrum``: the light's spectral power (relative, scaled to D65's luminance; default D65,
    which is white); its ambient, diffuse and specular colours filter it (their reflectance-like
    spectra multiply it), so white colours give the spectrum itself.  ``distribution``: an
    intensity diagram about ``spot_direction``, multiplying the spot term.
    """

    position: Vec4 = (0.0, 0.0, 1.0, 0.0)
    ambient: RGBA = (0.0, 0.0, 0.0, 1.0)
    diffuse: RGBA | None = None
    specular: RGBA | None = None
    spot_direction: Vec3 = (0.0, 0.0, -1.0)
    spot_exponent: NonNeg = 0.0
    spot_cutoff: Annotated[Finite, Field(ge=0, le=180)] = 180.0
    constant_attenuation: NonNeg = 1.0
    linear_attenuation: NonNeg = 0.0
    quadratic_attenuation: NonNeg = 0.0
    attenuation: AttenuationForm = "gl"
    range: Annotated[Finite, Field(gt=0)] | None = None
    spot_inner_angle: Annotated[Finite, Field(ge=0, lt=90)] = 0.0
    spot_outer_angle: Annotated[Finite, Field(gt=0, le=90)] | None = None
    space: Literal["world", "camera"] = "world"
    spectrum: SpectrumField | None = None
    distribution: Distribution | None = None

    @model_validator(mode="after")
    def _check(self) -> Light:
        if self.distribution is not None and not any(self.spot_direction):
            raise ValueError("spot_direction must be non-zero for a light with a distribution")
        if 90 < self.spot_cutoff < 180:
            raise ValueError(f"spot_cutoff ({self.spot_cutoff}) must be in [0, 90] or exactly 180")
        if self.spot_outer_angle is not None:
            if self.spot_cutoff != 180:
                raise ValueError("give spot_cutoff (OpenGL cone) or spot_outer_angle (smooth "
                                 "cone), not both")
            if not self.spot_inner_angle < self.spot_outer_angle:
                raise ValueError(f"spot_inner_angle ({self.spot_inner_angle}) must be less than "
                                 f"spot_outer_angle ({self.spot_outer_angle})")
        elif self.spot_inner_angle:
            raise ValueError("spot_inner_angle needs spot_outer_angle (the smooth cone)")
        if self.is_spot and not any(self.spot_direction):
            raise ValueError("spot_direction must be non-zero for a spot light")
        if (self.attenuation == "range_window") != (self.range is not None):
            raise ValueError("range goes with attenuation = range_window (and it needs one)")
        if self.position[3] != 0 and self.attenuation in ("gl", "clamped"):
            k = (self.constant_attenuation, self.linear_attenuation, self.quadratic_attenuation)
            if not any(k):
                raise ValueError("constant/linear/quadratic_attenuation must not all be 0")
        if self.position[3] == 0 and not any(self.position[:3]):
            raise ValueError("a directional light (w = 0) needs a non-zero direction xyz")
        return self

    @property
    def directional(self) -> bool:
        return self.position[3] == 0

    @property
    def is_spot(self) -> bool:
        return self.spot_cutoff != 180 or self.spot_outer_angle is not None

    @property
    def smooth_cone(self) -> bool:
        return self.spot_outer_angle is not None


class LightModel(_Model):
    ambient: RGBA = (0.2, 0.2, 0.2, 1.0)
    local_viewer: bool | None = None
    two_side: bool = False


class Fog(_Model):
    """OpenGL fog (``linear`` with start/end, ``exp`` / ``exp2`` with density) or the lecture's
    depth cue (``depth_cue``): I = s·I + (1 - s)·I_dc, s = s_b + (z - z_b)(s_f - s_b)/(z_f - z_b)
    for z_b <= z <= z_f and s held at s_b / s_f beyond.  z is the eye-space depth, the distance in
    front of the camera (OpenGL's |z_e|); so z_f < z_b for a fog that thickens with distance."""

    mode: Literal["none", "linear", "exp", "exp2", "depth_cue"] = "linear"
    color: RGBA = (0.0, 0.0, 0.0, 0.0)
    start: NonNeg = 0.0
    end: NonNeg = 1.0
    density: NonNeg = 1.0
    s_b: Unit = 0.0
    s_f: Unit = 1.0
    z_b: NonNeg = 10.0
    z_f: NonNeg = 0.0


class Transform(_Model):
    """``matrix`` (4×4, row-major, column vectors as in OpenGL) or translate · rotate · scale.
    ``rotate`` is glRotate's [angle in degrees, x, y, z]."""

    matrix: Annotated[tuple[Vec4, Vec4, Vec4, Vec4], Listed] | None = None
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec4 = (0.0, 0.0, 0.0, 1.0)
    scale: Vec3 | Finite = (1.0, 1.0, 1.0)

    def to_matrix(self) -> np.ndarray:
        return transforms.compose(self)

    @model_validator(mode="after")
    def _check(self) -> Transform:
        m = self.to_matrix()
        if abs(np.linalg.det(m[:3, :3])) < 1e-300:
            raise ValueError("the transform must be invertible (non-zero scale)")
        return self


PRIMITIVES = ("sphere", "cube", "plane", "torus")


def _rows(name: str, widths: tuple[int, ...], integer: bool = False):
    """Validator of an inline per-vertex (or per-face) array, in numpy rather than per
    element (a 40k-vertex mesh: ~2 ms instead of ~130): a read-only float64 (int64) array of
    shape (n, width); RGB colours get alpha 1; errors name the first bad row."""
    def check(v: Any) -> np.ndarray:
        try:
            a = np.asarray(v.tolist() if isinstance(v, np.ndarray) and v.dtype == object else v)
        except (ValueError, TypeError):
            a = None
        if a is None or a.dtype.kind not in "iufb" or (a.size and a.ndim != 2):
            raise ValueError(f"{name} must be a list of rows of {' or '.join(map(str, widths))} "
                             f"numbers")
        a = a.reshape(0, widths[0]) if a.size == 0 else a
        if a.size and a.shape[1] not in widths:
            raise ValueError(f"{name} rows have {a.shape[1]} numbers "
                             f"(allowed: {' or '.join(map(str, widths))})")
        f = a.astype(np.float64)
        bad = ~np.isfinite(f).all(1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name}[{i}] = {f[i].tolist()}: must be finite numbers (no NaN or "
                             f"inf)")
        if integer:
            if (f != np.round(f)).any():
                i = int(np.argmax((f != np.round(f)).any(1)))
                raise ValueError(f"{name}[{i}] = {f[i].tolist()}: must be integers")
            out = f.astype(np.int64)
        else:
            out = f
            if a.size and a.shape[1] == 3 and 4 in widths:  # RGB -> RGBA
                out = np.concatenate([f, np.ones((len(f), 1))], 1)
        out.flags.writeable = False
        return out

    item = {"type": "integer" if integer else "number"}
    schema = {"type": "array", "items": {"type": "array", "items": item,
                                         "minItems": min(widths), "maxItems": max(widths)}}
    return Annotated[np.ndarray, BeforeValidator(check), WithJsonSchema(schema),
                     PlainSerializer(lambda a: a.tolist(), return_type=list)]


def _polygon_ids(v: Any) -> np.ndarray:
    """Validator of ``polygons``: one integer >= 0 per face, as a read-only int64 array."""
    try:
        a = np.asarray(v.tolist() if isinstance(v, np.ndarray) and v.dtype == object else v)
    except (ValueError, TypeError):
        a = None
    if a is None or a.ndim != 1 or a.dtype.kind not in "iuf" or (a.size and (
            not np.isfinite(a).all() or (a != np.round(a)).any() or a.min() < 0)):
        raise ValueError("polygons must be a list of integers >= 0, one per face")
    out = a.astype(np.int64)
    out.flags.writeable = False
    return out


PolygonIds = Annotated[np.ndarray, BeforeValidator(_polygon_ids),
                       WithJsonSchema({"type": "array", "items": {"type": "integer",
                                                                  "minimum": 0}}),
                       PlainSerializer(lambda a: a.tolist(), return_type=list)]


class Mesh(_Model):
    """One of: ``primitive`` (sphere: icosphere of ``subdivisions`` 0..8 and ``radius``; cube of
    edge ``size``; plane in z = 0 facing +z, edge ``size``, ``subdivisions`` cells a side; torus of
    ``radius`` / ``tube_radius``, ``subdivisions`` scales its sections), inline arrays
    (``vertices``, ``faces``, optional ``normals``, ``colors`` and ``uvs``) or a ``file`` (OBJ,
    PLY, STL, GLB, ... through trimesh; relative paths are relative to the scene file).

    Texture coordinates (used when the material has a texture; (0, 0) is the image's lower-left
    corner): inline ``uvs``, a file's own (OBJ ``vt``, glTF TEXCOORD_0), or the primitive's:
    plane u, v = x / size + ½, y / size + ½; cube each face's square 0..1; torus u around the
    ring, v around the tube; sphere u = ½ + atan2(x, z) / 2π, v = ½ + asin(y) / π (longitude /
    latitude about +y; seam and pole vertices split so no triangle wraps).

    ``normal_mode``: ``auto`` keeps given normals (inline, file, or a primitive's exact ones) and
    otherwise uses ``face_sum``; ``face_sum`` is the lecture's N_v = ΣN_i/|ΣN_i| over unit face
    normals; ``area`` and ``angle`` weight the face normals by area or by corner angle.
    ``face_sum`` counts each polygon once: inline ``polygons`` (one integer per face; faces with
    the same number are the triangles of one polygon, e.g. an OBJ quad) says which faces make
    one; a polygon's normal is the unit sum of its triangles' area vectors (Newell's normal,
    whatever the triangulation).  Without it every face is its own polygon.  OBJ faces of 4
    or more corners and the primitives' quads are polygons of their own.

    Per-vertex ``colors`` replace the material's ambient and diffuse colour, like
    glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE).

    ``file_lights``: a glTF file's KHR_lights_punctual lights join the scene's lights
    (see :mod:`wgpu_shade.gltf_lights`); false leaves them out.

    ``cull`` and ``two_side`` override ``render.cull`` and ``light_model.two_side`` for this
    mesh (glTF's ``doubleSided`` sets them: none + two-sided, or back-face culling).
    """

    primitive: Literal["sphere", "cube", "plane", "torus"] | None = None
    subdivisions: Annotated[int, Field(ge=0, le=8)] | None = None
    radius: Annotated[float, Field(gt=0)] = 1.0
    tube_radius: Annotated[float, Field(gt=0)] = 0.35
    size: Annotated[float, Field(gt=0)] = 2.0
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    vertices: _rows("vertices", (3,)) | None = None
    faces: _rows("faces", (3,), integer=True) | None = None
    normals: _rows("normals", (3,)) | None = None
    colors: _rows("colors", (3, 4)) | None = None
    uvs: _rows("uvs", (2,)) | None = None
    file: str | None = None
    file_lights: bool = True
    polygons: PolygonIds | None = None
    normal_mode: Literal["auto", "face_sum", "area", "angle"] = "auto"
    material: str | Material | None = None
    back_material: str | Material | None = None
    transform: Transform = Transform()
    cull: Literal["none", "back", "front"] | None = None
    two_side: bool | None = None

    @model_validator(mode="after")
    def _check(self) -> Mesh:
        sources = [self.primitive is not None, self.vertices is not None, self.file is not None]
        if sum(sources) != 1:
            raise ValueError("give exactly one of primitive, vertices (+ faces) or file")
        if self.vertices is not None:
            n = len(self.vertices)
            if n == 0:
                raise ValueError("vertices must not be empty")
            if self.faces is None or not len(self.faces):
                raise ValueError("faces must be given and non-empty (a mesh with no faces)")
            f = self.faces
            if f.min() < 0 or f.max() >= n:
                bad = int(np.argmax((f < 0).any(1) | (f >= n).any(1)))
                raise ValueError(
                    f"faces[{bad}] = {f[bad].tolist()} indexes outside the {n} vertices "
                    f"(allowed range 0..{n - 1})"
                )
            for name in ("normals", "colors", "uvs"):
                arr = getattr(self, name)
                if arr is not None and len(arr) != n:
                    raise ValueError(f"{name} has {len(arr)} entries, need one per vertex ({n})")
            if self.polygons is not None and len(self.polygons) != len(f):
                raise ValueError(f"polygons has {len(self.polygons)} entries, need one per face "
                                 f"({len(f)})")
        elif (self.faces is not None or self.normals is not None or self.uvs is not None
              or self.polygons is not None):
            raise ValueError("faces / normals / uvs / polygons belong with inline vertices")
        return self


def _color_mode(c: str) -> str:
    n = c.removeprefix("spectral:")
    if c != "rgb" and not (c.startswith("spectral:") and n.isdigit()
                           and MIN_BINS <= int(n) <= MAX_BINS):
        raise ValueError(f"must be rgb or spectral:N with N in {MIN_BINS}..{MAX_BINS}")
    return c


# The transparency modes, in one place: wgpu_shade/gpu/passes registers one pass under each name
# (a test checks the two agree); the scene layer keeps the names so it imports nothing above it.
TRANSPARENCY_MODES = ("none", "sorted", "weighted", "peel", "exact")
MAX_PEEL_LAYERS = 256


class Transparency(str):
    """``render.transparency``: a mode of TRANSPARENCY_MODES, ``peel`` written ``peel:N`` with
    its layer count N.  A ``str`` subclass, so the scene JSON (and ``model_dump``) keeps the
    same strings and comparisons such as ``t == "exact"`` keep working."""

    mode: str
    layers: int  # peel:N's N, 0 for the other modes

    def __new__(cls, value: str) -> Transparency:
        mode, sep, n = value.partition(":")
        if mode not in TRANSPARENCY_MODES or (mode == "peel") != bool(sep):
            names = ", ".join("peel:N" if m == "peel" else m for m in TRANSPARENCY_MODES)
            raise ValueError(f"unknown transparency mode: must be one of {names} "
                             f"(N in 1..{MAX_PEEL_LAYERS})")
        if sep and not (n.isdigit() and 1 <= int(n) <= MAX_PEEL_LAYERS):
            raise ValueError(f"peel:N needs N in 1..{MAX_PEEL_LAYERS}")
        t = super().__new__(cls, value)
        t.mode, t.layers = mode, int(n) if sep else 0
        return t

    @classmethod
    def parse(cls, value: str) -> Transparency:
        return value if isinstance(value, cls) else cls(value)


class RenderSettings(_Model):
    width: Annotated[int, Field(ge=1, le=16384)] = 512
    height: Annotated[int, Field(ge=1, le=16384)] = 512
    background: RGBA | None = None
    shading: Literal["flat", "gouraud", "phong"] = "phong"
    interpolation: Literal["perspective", "screen"] = Field(
        "perspective", description="how every varying (colour, normal, position, texture "
        "coordinates, fog depth) is interpolated across a triangle: perspective-correct (GL "
        "hardware's rule) or linearly in screen space (the lecture's scan-line rule, WGSL "
        "@interpolate(linear)); a triangle with a corner behind the eye has no screen-space "
        "image, so there screen depends on the clipper")
    specular: Literal["phong", "blinn"] = "blinn"
    msaa: Literal[1, 4] = 1
    output: Literal["linear", "srgb"] | None = None
    profile: Literal["standard", "gl"] = "standard"
    hdr: bool = Field(False, description="also return float32 colour (linear, unclamped)")
    depth: bool = Field(False, description="also return the depth buffer")
    clamp_color: bool | None = None
    cull: Literal["none", "back", "front"] = "none"
    front_face: Literal["ccw", "cw"] = "ccw"
    depth_test: Literal["less", "less-equal", "greater", "greater-equal", "equal",
                        "not-equal", "always", "never"] = "less"
    depth_write: bool = True
    specialize: bool = Field(
        True, description="false: an ubershader, every feature-presence switch on (light kinds, "
        "attenuation forms, specular); behaviour switches (fog mode, two-sided, viewer, "
        "specular model, clamping) stay constants")
    precision: Literal["f16", "f32", "f64"] = Field(
        "f32", description="lighting arithmetic: f16 / f64 need shader-f16 / shader-f64")
    reversed_z: bool | None = Field(
        None, description="depth 1 at near, 0 at far (default: on; gl profile: off)")
    transparency: Annotated[str, AfterValidator(Transparency.parse),
                            PlainSerializer(str, return_type=str)] | None = Field(
        None, description="none | sorted | weighted | peel:N | exact (default: exact; gl: none)")
    oit_weight: Literal["alpha", "eq7", "eq8", "eq9", "eq10"] = "eq7"
    oit_precision: Literal["f16", "f32"] = "f16"
    oit_max_fragments: Annotated[int, Field(ge=1)] = 1 << 24
    color: Annotated[str, AfterValidator(_color_mode)] = Field(
        "rgb", description=f"rgb | spectral:N (N wavelength bins over 377.5–782.5 nm, "
        f"{MIN_BINS}..{MAX_BINS}; {MAX_BINS}: 1 nm): lighting per wavelength, integrated with the "
        "CIE 1931 observer")

    @model_validator(mode="after")
    def _check(self) -> RenderSettings:
        t = self.transparency
        if t not in (None, "none", "sorted") and self.msaa != 1:
            raise ValueError(f"transparency {t!r} needs msaa 1 (sorted works with msaa 4)")
        return self

    @property
    def spectral_bins(self) -> int:
        """Wavelength bins of ``color`` (0: rgb)."""
        return 0 if self.color == "rgb" else int(self.color.removeprefix("spectral:"))

    @property
    def peel_layers(self) -> int:
        return self.transparency.layers


class Scene(_Model):
    camera: Camera = Camera()
    render: RenderSettings = RenderSettings()
    light_model: LightModel = LightModel()
    lights: Annotated[list[Light], Field(max_length=MAX_LIGHTS)] = []
    materials: Annotated[dict[str, Material], Field(max_length=MAX_MATERIALS - 1)] = {}
    meshes: list[Mesh] = []
    fog: Fog | None = None
    base_dir: str | None = Field(None, description="where relative mesh files are looked up")

    @model_validator(mode="after")
    def _check(self) -> Scene:
        for i, m in enumerate(self.meshes):
            for key in ("material", "back_material"):
                name = getattr(m, key)
                if isinstance(name, str) and name not in self.materials:
                    known = ", ".join(sorted(self.materials)) or "none defined"
                    raise ValueError(f"meshes.{i}.{key}: unknown material {name!r} ({known})")
        return self

    # -- profile defaults: one place --------------------------------------------------------
    @property
    def is_gl(self) -> bool:
        return self.render.profile == "gl"

    def light_diffuse(self, i: int) -> tuple:
        light = self.lights[i]
        if light.diffuse is not None:
            return light.diffuse
        return WHITE if (i == 0 or not self.is_gl) else BLACK

    def light_specular(self, i: int) -> tuple:
        light = self.lights[i]
        if light.specular is not None:
            return light.specular
        return WHITE if (i == 0 or not self.is_gl) else BLACK

    @property
    def local_viewer(self) -> bool:
        lv = self.light_model.local_viewer
        return (not self.is_gl) if lv is None else lv

    @property
    def output(self) -> str:
        return self.render.output or ("linear" if self.is_gl else "srgb")

    @property
    def background(self) -> tuple:
        bg = self.render.background
        return bg if bg is not None else ((0.0, 0.0, 0.0, 0.0) if self.is_gl else BLACK)

    @property
    def clamp_color(self) -> bool:
        c = self.render.clamp_color
        return self.is_gl if c is None else c

    @property
    def reversed_z(self) -> bool:
        """Reversed-Z: far/near ratios of 1e11 keep f32 depth precision (default on; gl: off).
        ``depth_test`` keeps its meaning (``less`` = nearer passes) and ``Image.depth`` stays
        OpenGL's window depth (0 near, 1 far) either way."""
        rz = self.render.reversed_z
        return (not self.is_gl) if rz is None else rz

    @property
    def transparency(self) -> Transparency:
        t = self.render.transparency
        if t is not None:
            return t
        return Transparency("none" if self.is_gl else
                            ("exact" if self.render.msaa == 1 else "sorted"))

    @property
    def fog_mode(self) -> str:
        return "none" if self.fog is None else self.fog.mode

    def material_of(self, ref: str | Material | None) -> Material:
        if ref is None:
            return Material()
        return self.materials[ref] if isinstance(ref, str) else ref

    def mesh_cull(self, mesh: Mesh) -> str:
        return self.render.cull if mesh.cull is None else mesh.cull

    def mesh_two_side(self, mesh: Mesh) -> bool:
        return self.light_model.two_side if mesh.two_side is None else mesh.two_side

    def material_opacity(self, mesh: Mesh) -> float:
        """The lower opacity of the mesh's front and back materials (vertex colours and
        textures aside); a mask material counts as 1: what its cutoff keeps is opaque."""
        return min(1.0 if m.alpha_mode == "mask" else m.opacity
                   for m in (self.material_of(mesh.material),
                             self.material_of(mesh.back_material or mesh.material)))

    # -- construction ---------------------------------------------------------------------
    def set(self, path: str, value: Any) -> Scene:
        """A new, validated Scene with the field at the dotted ``path`` (``render.shading``,
        ``materials.m.shininess``, ``lights.0.position``) set to ``value``; this one is
        unchanged.  A SceneError names the path's first unknown key (and the keys there) or the
        invalid field."""
        from .edit import PathError, assign

        try:
            data = assign(self.model_dump(exclude_unset=True), self.model_dump(), path, value)
        except PathError as e:
            raise SceneError(str(e)) from None
        return Scene.parse(data)

    @classmethod
    def parse(cls, data: Scene | dict | str | Path, base_dir: str | Path | None = None) -> Scene:
        """A Scene from a Scene, a dict, a JSON string or a JSON file path."""
        if isinstance(data, Scene):
            return data
        if isinstance(data, Path) or (isinstance(data, str) and not data.lstrip().startswith("{")):
            path = Path(data)
            try:
                text = path.read_text()
            except OSError as e:
                raise SceneError(f"cannot read scene file {path}: {e.strerror}") from None
            base_dir = base_dir or path.resolve().parent
            data = text
        if isinstance(data, str):
            try:
                data = json.loads(data)
            except json.JSONDecodeError as e:
                raise SceneError(f"scene is not valid JSON: {e}") from None
        if not isinstance(data, dict):
            raise SceneError("a scene must be a JSON object")
        if base_dir is not None and "base_dir" not in data:
            data = {**data, "base_dir": str(base_dir)}
        try:
            return cls.model_validate(data)
        except ValidationError as e:
            raise SceneError(format_errors(e)) from None


def format_errors(e: ValidationError) -> str:
    lines = []
    for err in e.errors():
        path = ".".join(str(p) for p in err["loc"] if not str(p).startswith("function-"))
        msg = err["msg"].removeprefix("Value error, ")
        lines.append(f"{path or '<scene>'}: {msg} (got {_short(err.get('input'))})")
    return "invalid scene:\n  " + "\n  ".join(lines)


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 80 else s[:77] + "..."
