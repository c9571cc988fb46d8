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

import difflib
import json
import math
import re
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    Strict,
    ValidationError,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from ..colorimetry import MAX_BINS as MAX_SPECTRAL_BINS
from ..colorimetry import srgb_decode
from . import sources, transforms

MAX_LIGHTS = 512  # the uniform array's size; wgsl/structs.wgsl declares the same (a test checks)
MIN_BINS, MAX_BINS = 4, MAX_SPECTRAL_BINS  # render.color = spectral:N (N = 405: 1 nm bins)


class SceneError(ValueError):
    """An invalid scene. The message names each offending field path and its allowed range."""


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError("must be a finite number (no NaN or inf)")
    return v


def _number(v: Any) -> Any:
    """Numbers are numbers: a boolean or a string is refused, not read as 1 or as "64" (field
    by field; model-wide strict mode would refuse the JSON lists the schema holds as tuples)."""
    if isinstance(v, (bool, np.bool_)):
        raise ValueError("must be a number, not a boolean")
    if isinstance(v, (str, bytes)):
        raise ValueError("must be a number, not a string")
    return v


Number = BeforeValidator(_number)
Finite = Annotated[float, Number, AfterValidator(_finite)]
NonNeg = Annotated[float, Number, AfterValidator(_finite), Field(ge=0)]
Unit = Annotated[float, Number, AfterValidator(_finite), Field(ge=0, le=1)]
Bool = Annotated[bool, Strict()]  # true or false, not 1 or "yes"


def _listed(v: Any) -> Any:
    """numpy arrays (and scalars) become plain lists, so the Python API takes them too."""
    return v.tolist() if isinstance(v, (np.ndarray, np.generic)) else v


def _rgba(v: Any) -> Any:
    """Accept RGB or RGBA (RGB gets alpha 1), or a CSS colour name or hex string."""
    v = _listed(v)
    if isinstance(v, str):
        return named_color(v)
    if isinstance(v, (list, tuple)) and len(v) == 3:
        return [*v, 1.0]
    if isinstance(v, (list, tuple)) and len(v) != 4:
        raise ValueError("a colour is [r, g, b] or [r, g, b, a] in 0..1, or a name or hex "
                         "string such as 'white' or '#ff8000'")
    return v


def named_color(text: str) -> list[float]:
    """A CSS colour name or hex string (Pillow's ImageColor) as linear RGBA: CSS colours are
    sRGB, so they are decoded as three.js decodes them ('#808080' is 0.216 linear, which the
    default sRGB output writes back as 128)."""
    from PIL import ImageColor

    try:
        rgba = ImageColor.getrgb(text)
    except ValueError:
        raise ValueError(f"unknown colour {text!r}{did_you_mean(text, ImageColor.colormap)}: "
                         "a CSS name ('white', 'teal'), '#rrggbb', '#rrggbbaa' or "
                         "[r, g, b(, a)] in 0..1") from None
    rgb = srgb_decode(np.asarray(rgba[:3], np.float64) / 255.0)
    return [*map(float, rgb), rgba[3] / 255.0 if len(rgba) == 4 else 1.0]


def did_you_mean(name: str, known: Any) -> str:
    """'; did you mean 'x'?' for the nearest known name, or ''."""
    close = difflib.get_close_matches(str(name).lower(), [str(k) for k in known], n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _point(v: Any) -> Any:
    """A position of three numbers is a point light: w = 1."""
    v = _listed(v)
    if isinstance(v, (list, tuple)) and len(v) == 3:
        return [*v, 1.0]
    if isinstance(v, (list, tuple)) and len(v) != 4:
        raise ValueError(f"position needs [x, y, z] (a point) or [x, y, z, w]: w = 1 point, "
                         f"w = 0 directional ({len(v)} numbers given)")
    return v


Listed = BeforeValidator(_listed)
RGBA = Annotated[tuple[Finite, Finite, Finite, Finite], BeforeValidator(_rgba)]
Vec3 = Annotated[tuple[Finite, Finite, Finite], Listed]
Vec4 = Annotated[tuple[Finite, Finite, Finite, Finite], Listed]
_POSITION_DOC = ("[x, y, z, w]: w = 1 a point, w = 0 a direction (towards the light); "
                 "[x, y, z] is a point (w = 1)")
Position = Annotated[tuple[Finite, Finite, Finite, Finite], BeforeValidator(_point),
                     WithJsonSchema({"type": "array", "items": {"type": "number"},
                                     "minItems": 3, "maxItems": 4,
                                     "description": _POSITION_DOC})]

WHITE = (1.0, 1.0, 1.0, 1.0)
BLACK = (0.0, 0.0, 0.0, 1.0)


class _Model(BaseModel):
    # each field's docstring is its schema description (the docs' scene reference shows them)
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)

    def __setattr__(self, name: str, value: Any) -> None:
        where = _FIELD_OF_SCENE.get(type(self).__name__, "")
        raise AttributeError(
            f"{type(self).__name__}.{name} cannot be assigned: a Scene and its parts are "
            f"immutable (renderers cache by them); make a changed copy with "
            f"scene = scene.set({where + name!r}, {value!r})")


class Camera(_Model):
    """gluLookAt + gluPerspective, or glOrtho (``left/right/bottom/top`` or a view ``height``)."""

    projection: Literal["perspective", "orthographic"] = "perspective"
    """perspective (gluPerspective: eye, center, up, fovy, near, far) or orthographic (glOrtho: a
    view height, or left/right/bottom/top)."""
    eye: Vec3 = (0.0, 0.0, 5.0)
    """Camera position in world coordinates (gluLookAt's eye)."""
    center: Vec3 = (0.0, 0.0, 0.0)
    """The point looked at (gluLookAt's center); must differ from eye."""
    up: Vec3 = (0.0, 1.0, 0.0)
    """Up direction (gluLookAt's up); not parallel to center − eye."""
    fovy: Annotated[float, Number, Field(gt=0, lt=180)] = 45.0
    """Perspective: vertical field of view in degrees; the horizontal one follows from width /
    height."""
    near: Finite = 0.1
    """Near clipping distance in front of the eye (> 0 for perspective; < far)."""
    far: Finite = 100.0
    """Far clipping distance in front of the eye (> near)."""
    height: Annotated[float, Number, Field(gt=0)] = 2.0
    """Orthographic: height of the view volume in world units (its width follows from width /
    height); ignored when left/right/bottom/top are given."""
    left: Finite | None = None
    """Orthographic: glOrtho's left (left, right, bottom and top go together)."""
    right: Finite | None = None
    """Orthographic: glOrtho's right."""
    bottom: Finite | None = None
    """Orthographic: glOrtho's bottom."""
    top: Finite | None = None
    """Orthographic: glOrtho's top."""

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
    """Samples: evenly spaced over 380–780 nm, or at ``wavelengths``; at least 2, each >= 0."""
    wavelengths: Annotated[tuple[Finite, ...], Listed] | None = None
    """Where ``values`` are sampled (nm, increasing, within 300–900); one per value."""
    named: Literal["D65", "E"] | None = None
    """A built-in spectrum: D65 (daylight, white) or E (equal energy)."""
    peak_nm: Annotated[Finite, Field(ge=300, le=900)] | None = None
    """Gaussian band: centre wavelength in nm (with ``fwhm_nm``)."""
    fwhm_nm: Annotated[Finite, Field(gt=0, le=1000)] | None = None
    """Gaussian band: full width at half maximum in nm (with ``peak_nm``)."""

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
    """Angles from ``spot_direction`` in degrees, increasing, within 0..180 (with ``intensity``)."""
    intensity: Annotated[tuple[NonNeg, ...], Listed] | None = None
    """Intensity at each angle (>= 0, any unit, not all 0): only I(θ) / max I is used."""
    ies: str | None = None
    """An IES LM-63 file (TILT=NONE, photometric type C) instead of the table; relative to the
    scene file."""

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

    Textures (see wgpu_shade/assets/textures.py): ``diffuse_texture`` is an image file (PNG,
    JPEG, ...; relative to the scene file, for the service an uploaded file), sRGB-encoded,
    mipmapped and sampled trilinearly with repeat wrapping at the mesh's texture coordinates.
    Its colour multiplies k_a and k_d (the surface's colour), its alpha the fragment's alpha;
    ``alpha_texture`` (MTL ``map_d``) is one more alpha factor.  Emission and specular are not
    textured.  ``alpha_mode`` (glTF's): ``blend`` composites alpha < 1 (the transparency modes);
    ``mask`` discards fragments whose alpha is below ``alpha_cutoff`` and draws the rest opaque;
    ``opaque`` ignores alpha (drawn with alpha 1)."""

    ambient: RGBA = (0.2, 0.2, 0.2, 1.0)
    """k_a: reflectance for ambient light (RGB or RGBA)."""
    diffuse: RGBA = (0.8, 0.8, 0.8, 1.0)
    """k_d: Lambert reflectance, k_d·I·(N·L); its alpha is the fragment's alpha unless ``alpha``
    or ``absorption`` is given."""
    specular: RGBA = (0.0, 0.0, 0.0, 1.0)
    """k_s: specular colour, k_s·I·(N·H)^n (Blinn–Phong) or k_s·I·(R·V)^n (Phong)."""
    emission: RGBA = (0.0, 0.0, 0.0, 1.0)
    """Light the surface emits itself, added unlit and untextured."""
    shininess: Annotated[NonNeg, Field(description="Phong exponent n, >= 0")] = 0.0
    alpha: Unit | None = None
    """Opacity in [0, 1], overriding the diffuse alpha (alpha < 1 goes through
    render.transparency)."""
    absorption: NonNeg | None = None
    """Beer–Lambert absorption coefficient σ (with ``thickness`` t): α from σt by
    ``alpha_model``; not together with ``alpha``."""
    thickness: NonNeg = 1.0
    """Beer–Lambert slab thickness t."""
    alpha_model: Literal["exponential", "linear"] = "exponential"
    """How α follows from σt: exponential α = 1 − e^(−σt), or the lecture's linearisation α =
    min(σt, 1)."""
    # spectra (render.color = spectral:N): reflectances replace the RGB of ambient / diffuse /
    # specular; the emission spectrum is coloured by ``emission`` as a light's is (see Light)
    ambient_spectrum: SpectrumField | None = None
    """Spectral reflectance replacing ``ambient`` with render.color = spectral:N (see Spectrum)."""
    diffuse_spectrum: SpectrumField | None = None
    """Spectral reflectance replacing ``diffuse``'s RGB (alpha stays the diffuse alpha)."""
    specular_spectrum: SpectrumField | None = None
    """Spectral reflectance replacing ``specular``."""
    emission_spectrum: SpectrumField | None = None
    """Emitted spectrum, coloured by ``emission`` as a light's spectrum is by its colours."""
    diffuse_texture: Annotated[str, Field(min_length=1)] | None = None
    """Image file (PNG, JPEG, ...) whose colour multiplies k_a and k_d and whose alpha the
    fragment's alpha; sRGB-decoded, mipmapped, trilinear, repeat wrap; relative to the scene
    file."""
    alpha_texture: Annotated[str, Field(min_length=1)] | None = None
    """Image file (MTL map_d) whose alpha channel, else its grey, is one more alpha factor."""
    alpha_mode: AlphaMode = "blend"
    """glTF's: blend composites alpha < 1; mask discards fragments below ``alpha_cutoff`` and
    draws the rest opaque; opaque ignores alpha."""
    alpha_cutoff: Unit = 0.5
    """The mask test's threshold (alpha_mode mask)."""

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

    @property
    def split_opacity(self) -> float:
        """The opacity that decides opaque or transparent: :attr:`opacity`, but 1 for mask
        (what its cutoff keeps is opaque)."""
        return 1.0 if self.alpha_mode == "mask" else self.opacity


# Light.attenuation, the distance laws of positional lights, in the order of the WGSL constants
# ATT_<FORM> (plan/structs.py makes them and the all-forms mask from ATTENUATION_FORMS; the
# shader has one function per form): the Literal is the one list, the tuple its values.
AttenuationForm = Literal["gl", "clamped", "inverse_square", "range_window"]
ATTENUATION_FORMS: tuple[str, ...] = get_args(AttenuationForm)


MAX_SHADOW_SIZE = 4096  # a shadow map's side, texels (WebGPU's default 2D texture limit is 8192)


class Shadow(_Model):
    """A shadow map for one light (``lights[i].shadow``; off unless given): the scene's depth
    seen from the light, rendered before the frame, and each shade point lit by that light only
    where the light sees it.  Point lights get six maps (a cube), spot lights one perspective
    map over their cone, directional lights one orthographic map over the scene's bounds.
    Shadows scale the light's diffuse and specular terms, never its ambient one (the lecture's
    ambient stands for light arriving from everywhere)."""

    size: Annotated[int, Field(ge=16, le=MAX_SHADOW_SIZE)] = 1024
    """Texels along each side of the map (each cube face of a point light)."""
    pcf: Literal[1, 3, 5] = 3
    """Percentage-closer filtering: the k × k neighbourhood of map texels averaged (each tap
    itself a bilinear 2 × 2 comparison), so edges are soft over about k texels."""
    bias: Annotated[Finite, Field(ge=0, le=64)] = 1.5
    """Normal offset in map texels: the point looked up is moved this many texels' width along
    its normal, which keeps a lit surface from shadowing itself (acne); too much detaches
    shadows from their casters (peter-panning).  The depth test adds a slope-scaled bias of 1."""


class Light(_Model):
    """glLight. ``position`` w = 0 is a directional light (xyz points *towards* the light);
    three numbers ``[x, y, z]`` are a point light (w = 1).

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

    position: Position = (0.0, 0.0, 1.0, 0.0)
    """Homogeneous position (x, y, z, w): w = 0 is a directional light whose xyz points towards
    the light; w = 1 a point or spot light at xyz. Three numbers [x, y, z] are a point (w = 1)."""
    ambient: RGBA = (0.0, 0.0, 0.0, 1.0)
    """I_a: this light's ambient contribution (times k_a, attenuated and spot-weighted like the
    rest)."""
    diffuse: RGBA | None = None
    """I_d: diffuse intensity (RGB or RGBA); left out it depends on the profile (see the table's
    defaults)."""
    specular: RGBA | None = None
    """I_s: specular intensity; left out it depends on the profile."""
    spot_direction: Vec3 = (0.0, 0.0, -1.0)
    """Spot axis L' (and the axis of ``distribution``), in the light's space; need not be unit
    length."""
    spot_exponent: NonNeg = 0.0
    """OpenGL spot exponent p: (−L·L')^p inside the cone."""
    spot_cutoff: Annotated[Finite, Field(ge=0, le=180)] = 180.0
    """OpenGL spot cone half-angle in degrees: 0..90, or 180 for no spot (a point light)."""
    constant_attenuation: NonNeg = 1.0
    """c1 of 1/(c1 + c2·d + c3·d²) (attenuation gl or clamped)."""
    linear_attenuation: NonNeg = 0.0
    """c2 of 1/(c1 + c2·d + c3·d²)."""
    quadratic_attenuation: NonNeg = 0.0
    """c3 of 1/(c1 + c2·d + c3·d²)."""
    attenuation: AttenuationForm = "gl"
    """Distance law of a positional light: gl 1/(c1 + c2·d + c3·d²); clamped min(that, 1), the
    lecture's; inverse_square 1/d²; range_window max(min(1 − (d/range)⁴, 1), 0)/d² (glTF, needs
    ``range``)."""
    range: Annotated[Finite, Field(gt=0)] | None = None
    """Where range_window attenuation reaches 0 (only with attenuation range_window)."""
    spot_inner_angle: Annotated[Finite, Field(ge=0, lt=90)] = 0.0
    """Smooth cone (glTF): full intensity inside this half-angle in degrees (<
    ``spot_outer_angle``)."""
    spot_outer_angle: Annotated[Finite, Field(gt=0, le=90)] | None = None
    """Smooth cone (glTF): zero outside this half-angle in degrees, t² falloff between; replaces
    spot_exponent / spot_cutoff."""
    space: Literal["world", "camera"] = "world"
    """world: placed in the world, moving with the scene (glLight after gluLookAt); camera: a
    headlight in eye coordinates."""
    spectrum: SpectrumField | None = None
    """Spectral power for render.color = spectral:N (relative, scaled to D65's luminance; default
    D65, white); the colours filter it."""
    distribution: Distribution | None = None
    """An intensity diagram (table or IES file) about ``spot_direction``, multiplying the spot
    term."""
    shadow: Shadow | None = None
    """A shadow map for this light (standard profile); ``true`` gives the defaults."""

    @field_validator("shadow", mode="before")
    @classmethod
    def _shadow_shorthand(cls, v: Any) -> Any:
        return {} if v is True else (None if v is False else v)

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
    """glLightModel: the global ambient light, the viewer and two-sided lighting."""

    ambient: RGBA = (0.2, 0.2, 0.2, 1.0)
    """Global ambient light I_a (glLightModel's LIGHT_MODEL_AMBIENT), times each material's k_a."""
    local_viewer: Bool | None = None
    """Specular view vector from the surface point to the eye (true) or the constant (0, 0, 1) of
    an infinite viewer (false); left out it depends on the profile."""
    two_side: Bool = False
    """Light back faces with the flipped normal and the back material (glLightModel's TWO_SIDE)."""


class Fog(_Model):
    """OpenGL fog (``linear`` with start/end, ``exp`` / ``exp2`` with density) or the lecture's
    depth cue (``depth_cue``): I = s·I + (1 - s)·I_dc, s = s_b + (z - z_b)(s_f - s_b)/(z_f - z_b)
    for z_b <= z <= z_f and s held at s_b / s_f beyond.  z is the eye-space depth, the distance in
    front of the camera (OpenGL's |z_e|); so z_f < z_b for a fog that thickens with distance."""

    mode: Literal["none", "linear", "exp", "exp2", "depth_cue"] = "linear"
    """linear f = (end − z)/(end − start); exp f = e^(−density·z); exp2 f = e^(−(density·z)²);
    depth_cue the lecture's s (see Fog); none: off. The colour is f·I + (1 − f)·color."""
    color: RGBA = (0.0, 0.0, 0.0, 0.0)
    """Fog colour (the lecture's I_dc)."""
    start: NonNeg = 0.0
    """Linear fog: eye depth where fog starts."""
    end: NonNeg = 1.0
    """Linear fog: eye depth where fog is complete."""
    density: NonNeg = 1.0
    """exp / exp2 fog density."""
    s_b: Unit = 0.0
    """Depth cue: the factor s held beyond z_b (the back)."""
    s_f: Unit = 1.0
    """Depth cue: the factor s held in front of z_f (the front)."""
    z_b: NonNeg = 10.0
    """Depth cue: back depth (eye-space distance)."""
    z_f: NonNeg = 0.0
    """Depth cue: front depth (eye-space distance)."""


class Transform(_Model):
    """``matrix`` (4×4, row-major, column vectors as in OpenGL) or translate · rotate · scale.
    ``rotate`` is glRotate's [angle in degrees, x, y, z]."""

    matrix: Annotated[tuple[Vec4, Vec4, Vec4, Vec4], Listed] | None = None
    """A 4×4 model matrix, row-major, acting on column vectors (OpenGL's convention); replaces
    translate / rotate / scale."""
    translate: Vec3 = (0.0, 0.0, 0.0)
    """Translation, applied last: M = T · R · S."""
    rotate: Vec4 = (0.0, 0.0, 0.0, 1.0)
    """glRotate's [angle in degrees, axis x, y, z], about the origin."""
    scale: Vec3 | Finite = (1.0, 1.0, 1.0)
    """Scale factors (x, y, z), or one number for all three; non-zero."""

    def to_matrix(self) -> np.ndarray:
        return transforms.compose(self)

    @model_validator(mode="after")
    def _check(self) -> Transform:
        s = self.scale
        sx, sy, sz = (s, s, s) if isinstance(s, int | float) else s
        if (self.matrix is None and self.rotate[0] == 0  # T · S, |det| = |sx sy sz|: no need
                and 1e-50 <= abs(sx) <= 1e50 and 1e-50 <= abs(sy) <= 1e50  # to build it (20 us
                and 1e-50 <= abs(sz) <= 1e50):  # a mesh) when it is surely far from 0
            return self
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
        if a is None or a.dtype.kind not in "iuf" or (a.size and a.ndim != 2):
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
    edge ``size``; plane in z = 0 facing +z, edge ``size``, 2^``subdivisions`` cells a side; torus
    of ``radius`` / ``tube_radius``, ``subdivisions`` scales its sections), inline arrays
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
    (see :mod:`wgpu_shade.assets.gltf_lights`); false leaves them out.

    ``cull`` and ``two_side`` override ``render.cull`` and ``light_model.two_side`` for this
    mesh (glTF's ``doubleSided`` sets them: none + two-sided, or back-face culling).
    """

    primitive: Literal["sphere", "cube", "plane", "torus"] | None = None
    """A built-in shape, centred at the origin: sphere (icosphere of ``radius``), cube (edge
    ``size``, faces on the axes), plane (z = 0 facing +z, edge ``size``) or torus (ring of
    ``radius`` about +z in the xy plane, tube ``tube_radius``)."""
    subdivisions: Annotated[int, Number, Field(ge=0, le=8)] | None = None
    """Primitive detail n: sphere 20·4^n triangles (default 3); plane 2^n cells a side (default:
    one cell, two triangles; at most 2^8 = 256); torus 6·2^n quads around the ring × 3·2^n around
    the tube, n capped at 5 (default 3); the cube ignores it."""
    radius: Annotated[float, Number, Field(gt=0)] = 1.0
    """Sphere radius; torus ring radius (centre of the tube)."""
    tube_radius: Annotated[float, Number, Field(gt=0)] = 0.35
    """Torus tube radius."""
    size: Annotated[float, Number, Field(gt=0)] = 2.0
    """Cube edge length; plane edge length (the plane spans ±size/2 in x and y)."""
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True,
                              use_attribute_docstrings=True)

    vertices: _rows("vertices", (3,)) | None = None
    """Inline positions, one row (x, y, z) per vertex (with ``faces``)."""
    faces: _rows("faces", (3,), integer=True) | None = None
    """Inline triangles: rows of 3 vertex indices, counter-clockwise seen from the front."""
    normals: _rows("normals", (3,)) | None = None
    """Inline vertex normals, one per vertex (else made by ``normal_mode``)."""
    colors: _rows("colors", (3, 4)) | None = None
    """Inline vertex colours (RGB or RGBA), replacing the material's ambient and diffuse
    (glColorMaterial AMBIENT_AND_DIFFUSE)."""
    uvs: _rows("uvs", (2,)) | None = None
    """Inline texture coordinates (u, v) per vertex; (0, 0) is the image's lower-left corner."""
    file: str | None = None
    """A mesh file: OBJ (+ MTL), glTF / GLB, PLY, STL, ... via trimesh; relative to the scene
    file; an OBJ with materials is split into one mesh per material."""
    file_lights: Bool = True
    """Whether a glTF file's KHR_lights_punctual lights join the scene's lights."""
    polygons: PolygonIds | None = None
    """One integer per inline face: faces with the same number are one polygon, counted once by
    face_sum normals."""
    normal_mode: Literal["auto", "face_sum", "area", "angle"] = "auto"
    """auto keeps given normals, else face_sum; face_sum the lecture's ΣN_i/|ΣN_i| over unit face
    (polygon) normals; area and angle weight face normals by area or corner angle."""
    material: str | Material | None = None
    """The name of a scene material, or a Material inline (default: a default Material); for a
    mesh file it overrides every part's."""
    back_material: str | Material | None = None
    """Material of back faces when two-sided lighting is on (default: ``material``)."""
    transform: Transform = Transform()
    """The model transform (matrix, or translate · rotate · scale)."""
    cull: Literal["none", "back", "front"] | None = None
    """Overrides render.cull for this mesh (glTF doubleSided sets it)."""
    two_side: Bool | None = None
    """Overrides light_model.two_side for this mesh."""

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
# the one list of transparency modes' names: each has a pass registered against it
# (gpu.passes.register), and the front ends read it when they build their choices
TRANSPARENCY_MODES = ["none", "sorted", "weighted", "peel", "exact"]


def add_transparency_mode(name: str) -> None:
    """Accept ``render.transparency = name`` from now on; its pass registers under the name
    (wgpu_shade.gpu.passes.register), and renderers made after that draw it."""
    if not name.isidentifier() or name in TRANSPARENCY_MODES:
        raise ValueError(f"transparency mode {name!r}: a new identifier, not one of "
                         f"{', '.join(TRANSPARENCY_MODES)}")
    TRANSPARENCY_MODES.append(name)


def remove_transparency_mode(name: str) -> None:
    """Undo :func:`add_transparency_mode` (the built-in modes stay)."""
    if name in BUILTIN_TRANSPARENCY_MODES:
        raise ValueError(f"transparency mode {name!r} is built in")
    TRANSPARENCY_MODES.remove(name)


BUILTIN_TRANSPARENCY_MODES = tuple(TRANSPARENCY_MODES)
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
    """How the frame is rendered: image size, shading, specular model, profile, depth, culling,
    transparency and colour.  Fields left out as null take the ``profile``'s defaults."""

    width: Annotated[int, Number, Field(ge=1, le=16384)] = 512
    """Image width in pixels."""
    height: Annotated[int, Number, Field(ge=1, le=16384)] = 512
    """Image height in pixels."""
    background: RGBA | None = None
    """Clear colour (RGB or RGBA); left out it depends on the profile."""
    shading: Literal["flat", "gouraud", "phong"] = "phong"
    """Where the lighting runs: flat once per triangle, gouraud per vertex (colours
    interpolated), phong per fragment (normals interpolated)."""
    interpolation: Literal["perspective", "screen"] = Field(
        "perspective", description="how every varying (colour, normal, position, texture "
        "coordinates, fog depth) is interpolated across a triangle: perspective-correct (GL "
        "hardware's rule) or linearly in screen space (the lecture's scan-line rule, WGSL "
        "@interpolate(linear)'s rule); on a triangle the near or far plane cuts, screen is "
        "linear in the window between the clipped polygon's corners, each corner's values "
        "taken at its window position along its edge (Vulkan's NoPerspective clipping rule), "
        "so a triangle with a corner behind the eye is defined too")
    specular: Literal["phong", "blinn"] = "blinn"
    """Specular model: phong (R·V)^n or blinn (N·H)^n."""
    msaa: Literal[1, 4] = 1
    """Samples per pixel: 1 or 4 (transparency modes other than sorted need 1)."""
    output: Literal["linear", "srgb"] | None = None
    """Encoding of the 8-bit image: linear or srgb; left out it depends on the profile."""
    profile: Literal["standard", "gl"] = "standard"
    """standard, or gl (OpenGL 2.1 to the letter: its defaults, clamping and flat-shading rule);
    decides the defaults of the fields left out."""
    hdr: Bool = Field(False, description="also return float32 colour (linear, unclamped)")
    depth: Bool = Field(False, description="also return the depth buffer")
    clamp_color: Bool | None = None
    """Clamp lit colours to [0, 1] where fixed-function OpenGL does (per vertex before
    interpolation); left out it depends on the profile."""
    cull: Literal["none", "back", "front"] = "none"
    """Face culling: none, back or front."""
    front_face: Literal["ccw", "cw"] = "ccw"
    """Which winding is the front: ccw or cw (seen in the window)."""
    depth_test: Literal["less", "less-equal", "greater", "greater-equal", "equal",
                        "not-equal", "always", "never"] = "less"
    """Depth comparison (less: nearer passes), whatever reversed_z does."""
    depth_write: Bool = True
    """Whether opaque meshes write depth."""
    specialize: Literal["values"] | Bool = Field(
        True, description="true: shaders specialised to the kinds of light, attenuation forms "
        "and specular the scene uses; false: an ubershader, every feature-presence switch on "
        "(behaviour switches: fog mode, two-sided, viewer, specular model, clamping stay "
        "constants); values: as true, and the light colours, attenuation, spot shape, global "
        "ambient and (when every mesh uses one) the material compiled in as constants: the "
        "fastest frames, one compile for each new set of those values (camera and light "
        "positions stay free)")
    precision: Literal["f16", "f32", "f64"] = Field(
        "f32", description="lighting arithmetic: f16 / f64 need shader-f16 / shader-f64")
    reversed_z: Bool | None = Field(
        None, description="depth 1 at near, 0 at far (default: on; gl profile: off)")
    transparency: Annotated[str, AfterValidator(Transparency.parse),
                            PlainSerializer(str, return_type=str)] | None = Field(
        None, description="none | sorted | weighted | peel:N | exact (default: exact; gl: none)")
    oit_weight: Literal["alpha", "eq7", "eq8", "eq9", "eq10"] = "eq7"
    """Weighted transparency's weight: alpha alone, or McGuire & Bavoil's equations 7–10 on eye
    depth."""
    oit_precision: Literal["f16", "f32"] = "f16"
    """Weighted transparency's accumulation targets: f16 (rgba16float) or f32."""
    oit_max_fragments: Annotated[int, Number, Field(ge=1)] = 1 << 24
    """Exact transparency: most fragments kept (the node pool grows to this; beyond it
    info['oit_fragments_lost'] counts the dropped)."""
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
    """A whole scene: camera, render settings, lights, materials, meshes and fog.  Every field
    may be left out; ``Scene.parse`` reads a dict, JSON text or a JSON file."""

    camera: Camera = Camera()
    """The camera (view and projection)."""
    render: RenderSettings = RenderSettings()
    """Image size, shading, profile and every other render setting."""
    light_model: LightModel = LightModel()
    """Global ambient light, viewer and two-sided lighting."""
    lights: Annotated[list[Light], Field(max_length=MAX_LIGHTS)] = []
    """The lights, up to 512 (light 0 first: the gl profile's defaults differ for it)."""
    materials: dict[str, Material] = {}
    """Named materials, referred to by meshes' ``material`` / ``back_material``."""
    meshes: list[Mesh] = []
    """The meshes: primitives, inline arrays or files."""
    fog: Fog | None = None
    """Fog or depth cue (none when left out)."""
    up: Literal["y", "z"] | None = None
    """The world's up axis for a fitted camera (a scene with neither camera nor lights): y, or
    z (CAD and 3D-printing files); left out, y, except for an STL file that rests on z = 0 and
    not on y = 0, taken as z-up (see wgpu_shade.assets.framing)."""
    base_dir: str | None = Field(None, description="where relative mesh files are looked up")

    @model_validator(mode="after")
    def _check(self) -> Scene:
        for i, m in enumerate(self.meshes):
            for key in ("material", "back_material"):
                name = getattr(m, key)
                if isinstance(name, str) and name not in self.materials:
                    known = ", ".join(map(repr, sorted(self.materials))) or "none"
                    raise ValueError(f"meshes.{i}.{key}: unknown material {name!r}"
                                     f"{did_you_mean(name, self.materials)} (materials "
                                     f"defined: {known})")
        if self.render.profile == "gl":  # (OpenGL's fixed function has no shadows)
            for i, light in enumerate(self.lights):
                if light.shadow is not None:
                    raise ValueError(f"lights.{i}.shadow: shadow maps are the standard "
                                     f"profile's (render.profile = gl has none)")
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
    def has_shadows(self) -> bool:
        """Some light has a shadow map."""
        return any(light.shadow is not None for light in self.lights)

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
        return min(m.split_opacity for m in (self.material_of(mesh.material),
                                             self.material_of(mesh.back_material
                                                              or mesh.material)))

    # -- construction ---------------------------------------------------------------------
    def set(self, path: str, value: Any) -> Scene:
        """A new, validated Scene with the field at the dotted ``path`` (``render.shading``,
        ``materials.m.shininess``, ``lights.0.position``) set to ``value``; this one is
        unchanged.  A SceneError names the path's first unknown key (and the keys there) or the
        invalid field."""
        return self.update({path: value})

    def update(self, changes: dict[str, Any]) -> Scene:
        """A new, validated Scene with every dotted path of ``changes`` set to its value (in
        order), parsed once; the errors are :meth:`set`'s."""
        from .edit import PathError, assign

        given, full = self.model_dump(exclude_unset=True), self.model_dump()
        try:
            for path, value in changes.items():
                given = assign(given, full, path, value)
        except PathError as e:
            raise SceneError(str(e)) from None
        return Scene.parse(given)

    @classmethod
    def parse(cls, data: Scene | dict | str | Path, base_dir: str | Path | None = None) -> Scene:
        """A Scene from a Scene, a dict, JSON text, a scene file's path, a mesh file's path or
        a trimesh object (scene.sources: what each becomes)."""
        if isinstance(data, Scene):
            return data
        try:
            data, folder = sources.scene_data(data)
        except ValueError as e:
            raise SceneError(str(e)) from None
        base_dir = base_dir or folder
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


def _field_prefixes() -> dict[str, str]:
    """Where each part of a Scene sits in it, for the frozen-assignment message: RenderSettings
    at 'render.', Light at 'lights.0.', Material at 'materials.m.'."""
    out = {"Scene": ""}
    for name, f in Scene.model_fields.items():
        kind = _unwrap(f.annotation)
        model = _model_in(kind)
        if model is not None:
            item = {list: "0.", dict: "m."}.get(get_origin(kind), "")
            out.setdefault(model.__name__, f"{name}.{item}")
    return out


def format_errors(e: ValidationError) -> str:
    """One line per mistake, each with its field path: an unknown field gets the nearest known
    name, a tuple too short one line (not one per missing item)."""
    lines: dict[str, None] = {}
    errors = e.errors()
    for err in [err for err in errors if _branch_fits(err)] or errors:
        loc = [p for p in err["loc"] if not str(p).startswith("function-") and p not in _TAGS]
        msg = err["msg"].removeprefix("Value error, ")
        got = err.get("input")
        if err["type"] == "extra_forbidden":
            fields = fields_at(loc)
            msg = (f"unknown field{did_you_mean(loc[-1], fields)} (fields here: "
                   f"{', '.join(fields)})")
        elif err["type"] == "missing" and loc and isinstance(loc[-1], int):
            loc, msg = loc[:-1], "too few numbers"  # a tuple's missing items: one line
            got = _at(e, loc)
        path = ".".join(map(str, loc))
        # an object's own check names its fields and values in the message: the object itself
        # (every field of it) would bury them
        shown = "" if isinstance(got, dict) or got is _NOTHING else f" (got {_short(got)})"
        named = not path and _NAMED.match(msg)  # the scene's own check names the field
        lines[f"{msg}" if named else f"{path or '<scene>'}: {msg}{shown}"] = None
    return "invalid scene:\n  " + "\n  ".join(lines)


def _branch_fits(err: dict) -> bool:
    """False for a union member's refusal of an input of another kind ("should be a valid
    string" for a material given as an object): the mistake is in the member that fits."""
    tag = err["loc"][-1] if err["loc"] else None
    if tag not in _TAGS:
        return True
    return (tag == "str") == isinstance(err.get("input"), str)


_NAMED = re.compile(r"^[\w.]+: ")
_NOTHING = object()


def _at(e: ValidationError, loc: list) -> Any:
    """What the input held at ``loc`` (a missing tuple item's tuple), from the error list."""
    for err in e.errors():
        if [p for p in err["loc"] if not str(p).startswith("function-")][:len(loc)] == loc:
            return err.get("input", _NOTHING)
    return _NOTHING


def fields_at(loc: list) -> list[str]:
    """The field names of the model that holds the last key of ``loc`` (a path into Scene)."""
    kind: Any = Scene
    for key in loc[:-1]:
        kind = _step(kind, key)
    model = _model_in(kind)
    return list(model.model_fields) if model else []


def _model_in(kind: Any) -> type[BaseModel] | None:
    if isinstance(kind, type) and issubclass(kind, BaseModel):
        return kind
    for arg in get_args(kind):
        found = _model_in(arg)
        if found:
            return found
    return None


def _unwrap(kind: Any) -> Any:
    """Annotated[X, ...] and X | None as X."""
    while True:
        args = [a for a in get_args(kind) if a is not type(None)]
        if get_origin(kind) is Annotated or (get_origin(kind) in (Union, UnionType)
                                             and len(args) == 1):
            kind = args[0]
        else:
            return kind


def _step(kind: Any, key: Any) -> Any:
    """The type one key further into ``kind``: a model's field, a list's or dict's item."""
    kind = _unwrap(kind)
    if get_origin(kind) in (list, tuple):
        return get_args(kind)[0]
    if get_origin(kind) is dict:
        return get_args(kind)[1]
    model = _model_in(kind)
    if model is not None and isinstance(key, str) and key in model.model_fields:
        return model.model_fields[key].annotation
    if model is not None and isinstance(key, str) and key == model.__name__:
        return model  # a union member's tag
    return kind  # list index or dict key: the item's type holds the model


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 80 else s[:77] + "..."



_FIELD_OF_SCENE = _field_prefixes()
# pydantic's names for a union's members in an error's path (str | Material: "str", "Material")
_TAGS = {"str", *(m.__name__ for m in _Model.__subclasses__())}
