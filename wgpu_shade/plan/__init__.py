"""The plan: what a prepared scene needs from the GPU, with no wgpu in it: the shader variant
(override constants) and the packed frame, light, material and per-draw arrays, laid out as the
WGSL structs declare (structs.py reads wgsl/structs.wgsl)."""

from .plan import Plan, make_plan

__all__ = ["Plan", "make_plan"]
