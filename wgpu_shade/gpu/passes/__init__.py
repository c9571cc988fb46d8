"""Render passes beyond the opaque one: one :class:`TransparencyPass` a transparency mode,
registered under the mode's name in ``PASSES`` (none and sorted draw in the opaque pass; the
others put the transparent meshes over the opaque image already in the colour target)."""

from ...scene import TRANSPARENCY_MODES
from . import exact, peel, weighted
from .base import PASSES, TransparencyPass, pass_for, register, unregister
from .opaque import opaque_pass, resolve_pass
from .shadow import shadow_pass

if sorted(PASSES) != sorted(TRANSPARENCY_MODES):  # every mode the schema accepts is drawn
    raise RuntimeError(f"transparency passes {sorted(PASSES)} != the scene's modes "
                       f"{sorted(TRANSPARENCY_MODES)}")

__all__ = ["PASSES", "TransparencyPass", "exact", "opaque_pass", "pass_for", "peel",
           "register", "resolve_pass", "shadow_pass", "unregister", "weighted"]
