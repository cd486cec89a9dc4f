"""Reads and writes linear float32 RGB EXR images (the renderer's format)."""

import os

import numpy as np
import OpenEXR


def read_rgb(path):
    """An EXR's RGB as a (height, width, 3) float64 array."""
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return ch["RGB"].pixels.astype(np.float64)
        try:
            return np.stack([ch[c].pixels for c in "RGB"], axis=-1).astype(np.float64)
        except KeyError:
            raise OSError(f"{path}: no R, G, B channels (found {sorted(ch)})") from None


def write_rgb(path, image):
    """Writes a (height, width, 3) image as float32 RGB, through a temporary
    file renamed into place."""
    image = np.ascontiguousarray(image, dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    tmp = path + ".tmp.exr"
    with OpenEXR.File(header, {"RGB": image}) as f:
        f.write(tmp)
    os.replace(tmp, path)
