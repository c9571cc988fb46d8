"""The rendered image and its encodings."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

# the transfer functions live with the encoders; the renderers and assets import them from here
from .encode import encode, eye_depth, format_for, png8_pillow, srgb_encode, to_8bit, to_16bit

__all__ = ["Image", "srgb_encode", "to_8bit", "to_16bit"]


@dataclass
class Image:
    """``color``: (H, W, 4) uint8, row 0 at the top, encoded as the scene's ``output`` says.
    ``hdr``: (H, W, 4) float linear colour, unclamped (when asked for, always from the reference).
    ``depth``: (H, W) window depth in [0, 1], 1 where nothing was drawn (when asked for); see
    :attr:`eye_depth` for distances.  ``info``: adapter, shader variant, timings in ms.
    ``scene``: the prepared scene it was rendered from (fitted camera and headlight included),
    or None: what ``save`` reads the output encoding, the camera and the background from."""

    color: np.ndarray
    hdr: np.ndarray | None = None
    depth: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    scene: Any = field(default=None, repr=False, compare=False)

    @property
    def height(self) -> int:
        return self.color.shape[0]

    @property
    def width(self) -> int:
        return self.color.shape[1]

    @property
    def eye_depth(self) -> np.ndarray | None:
        """(H, W) float32 linear eye-space depth: the distance in front of the camera along its
        view axis, in scene units; inf where nothing was drawn.  (Window depth crowds near 1:
        for a camera with near 0.1 and far 100, everything from 3 to 100 units away lies in
        [0.967, 1].)  None without depth or the scene."""
        if self.depth is None or self.scene is None:
            return None
        return eye_depth(self.depth, self.scene.camera)

    def save(self, path: str | Path, format: str | None = None,
             output: str | None = None) -> Path:
        """Writes the image in ``format`` (a name in :data:`wgpu_shade.encode.FORMATS`), by
        default the file name's: ``.png`` an 8-bit RGBA PNG of ``color``; ``.npy`` the float
        colour if there is one, else ``color`` (rgba8); ``.depth.npy`` window depth;
        ``.eye_depth.npy`` eye-space depth; ``.exr`` OpenEXR (linear half RGBA, Z = eye depth
        when there is depth); ``.jpg`` / ``.webp`` RGB over the background.  ``output`` (default:
        the scene's, else srgb) is how ``png16`` encodes the float colour.  Raises
        :class:`~wgpu_shade.encode.FormatError` for an unknown format or name, or a format whose
        data the image lacks."""
        path = Path(path)
        if output is None:
            output = "srgb" if self.scene is None else self.scene.output
        data = encode(self, format_for(path, format, self.hdr is not None), output)
        path.write_bytes(data)
        return path

    def to_pil(self):
        """``color`` as a Pillow image (RGBA)."""
        from PIL import Image as PILImage

        return PILImage.fromarray(np.ascontiguousarray(self.color), "RGBA")

    def show(self) -> None:
        """Shows the image: inline in a notebook (IPython's display), else Pillow's viewer."""
        try:
            from IPython import get_ipython
            from IPython.display import display
        except ImportError:
            get_ipython = None
        if get_ipython is not None and get_ipython() is not None:
            display(self)  # _repr_png_
        else:
            self.to_pil().show()

    def _repr_png_(self) -> bytes:
        """Jupyter shows the image inline: the 8-bit colour as a PNG."""
        return png8_pillow(self.color)

    def __repr__(self) -> str:
        extra = [name for name in ("hdr", "depth") if getattr(self, name) is not None]
        variant = self.info.get("variant")
        return (f"Image({self.width}x{self.height}{''.join(', ' + e for e in extra)}"
                f"{', ' + repr(variant) if variant else ''})")
