"""The float64 reference renderer: the same prepared scene to the same Image, with its own
rasteriser and lighting equation in numpy, so that it stays an independent oracle for the GPU."""

from .reference import render_reference

__all__ = ["render_reference"]
