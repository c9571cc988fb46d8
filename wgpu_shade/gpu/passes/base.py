"""The pass interface: one :class:`TransparencyPass` subclass a transparency mode, registered
under the mode's name (scene.TRANSPARENCY_MODES lists the names the schema accepts; the
registry must hold exactly those)."""

from __future__ import annotations

from typing import ClassVar

from ...scene import SceneError
from ...scene.schema import BUILTIN_TRANSPARENCY_MODES, TRANSPARENCY_MODES
from ..bindings import Group
from ..chunks import WHOLE, Part
from ..draws import Draws
from ..frame import Frame, back_to_front
from ..pipelines import CompositeVariant
from ..shaders import ShaderPart

PASSES: dict[str, type[TransparencyPass]] = {}


def register(cls: type[TransparencyPass]) -> type[TransparencyPass]:
    """Register the pass of a mode scene.TRANSPARENCY_MODES names (a new one:
    scene.add_transparency_mode first); Renderers made from now on draw it."""
    if cls.name not in TRANSPARENCY_MODES:
        raise ValueError(f"transparency pass {cls.name!r}: not a mode of "
                         f"scene.TRANSPARENCY_MODES ({', '.join(TRANSPARENCY_MODES)}; add it "
                         f"with scene.add_transparency_mode)")
    PASSES[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Undo :func:`register` for a mode added at run time."""
    if name in BUILTIN_TRANSPARENCY_MODES:
        raise ValueError(f"transparency pass {name!r} is built in")
    del PASSES[name]


def pass_for(passes: dict[str, TransparencyPass], mode: str) -> TransparencyPass:
    """The pass of ``mode``; an unknown one is an error, never a fallback."""
    if mode not in passes:
        raise SceneError(f"render.transparency: unknown mode {mode!r} (registered: "
                         + ", ".join(passes) + ")")
    return passes[mode]


class TransparencyPass:
    """A transparency mode: how a frame's meshes split between the opaque pass and this one,
    what it adds to the mesh shaders, and how it records (and, if need be, reruns) its passes.
    What it keeps per render target lives in ``frame.target.state[name]`` and goes with the
    target."""

    name: ClassVar[str]
    shader: ClassVar[ShaderPart | None] = None  # its WGSL, bind group and fragment outputs
    features: ClassVar[tuple[str, ...]] = ()  # device features the mode needs
    # one step's cost against one shaded draw of the transparent meshes (plan.cost), for
    # cutting the pass into parts (gpu.chunks.PassParts) when the frame may be stopped
    cost_factor: ClassVar[float] = 1.0

    def __init__(self, draws: Draws) -> None:
        self.draws = draws  # the device, its features and limits, the layouts; draw recording

    @classmethod
    def shader_for(cls, features: set[str]) -> ShaderPart | None:
        """What the pass adds to the mesh modules on a device with ``features``."""
        return cls.shader

    def split(self, frame: Frame, transparent: list[int]) -> None:
        """Set ``frame.opaque / transparent / blended`` from the meshes with alpha < 1
        (``frame.opaque`` holds the others): by default this pass draws them."""
        frame.transparent = transparent

    def state(self, frame: Frame, *variant) -> dict | None:
        """This pass's state for the frame's target (and ``variant``), None if not made yet."""
        return frame.target.state.get((self.name, *variant))

    def keep(self, frame: Frame, state: dict, *variant) -> dict:
        frame.target.state[(self.name, *variant)] = state
        return state

    def steps(self, frame: Frame) -> int:
        """The pass's sequential steps, each drawing every transparent mesh (peel: layers)."""
        return 1

    def encode(self, frame: Frame, enc, part: Part = WHOLE) -> None:
        """Record the passes that put ``frame.transparent`` over the opaque image, or the
        ``part`` of them: its draws scissored to ``part.rect``, its steps only, clearing only
        when ``part.first``, compositing only when ``part.last``."""

    def needs_rerun(self, frame: Frame) -> bool:
        """After the frame was submitted: whether it must be rendered again."""
        return False

    def composite(self, frame: Frame, enc, entry: str, group: Group, bind) -> None:
        """Full-screen premultiplied "over" of the transparent result onto the colour target,
        scissored to the transparent meshes' window rectangle."""
        rect = frame.transparent_rect()
        if rect[2] == 0 or rect[3] == 0:
            return  # nothing transparent on screen
        pass_ = enc.begin_render_pass(color_attachments=[{
            "view": frame.target.color_view, "load_op": "load", "store_op": "store"}])
        pass_.set_scissor_rect(*rect)
        cv = CompositeVariant(entry, frame.fmt, "premultiplied_over", group,
                              frame.scene.reversed_z)
        pass_.set_pipeline(self.draws.composite_pipeline(cv).gpu)
        pass_.set_bind_group(0, bind)
        pass_.draw(3)
        pass_.end()


@register
class NonePass(TransparencyPass):
    """transparency = none: alpha is written, not composited (GL_BLEND off); every mesh is
    opaque, in scene order."""

    name = "none"

    def split(self, frame: Frame, transparent: list[int]) -> None:
        frame.opaque = sorted(frame.opaque + transparent)


@register
class SortedPass(TransparencyPass):
    """transparency = sorted: the transparent meshes go after the opaque ones in the opaque pass,
    blended "over", back to front by their centres."""

    name = "sorted"

    def split(self, frame: Frame, transparent: list[int]) -> None:
        frame.blended = back_to_front(frame.plan, frame.models, transparent)
        frame.opaque = frame.opaque + frame.blended


def scissor(pass_, part: Part) -> None:
    """A part's rectangle on the pass (none: the whole target)."""
    if part.rect is not None:
        pass_.set_scissor_rect(*part.rect)
