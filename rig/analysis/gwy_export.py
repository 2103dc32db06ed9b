"""Export of a height image to Gwyddion's native .gwy format with the gwyfile package.

Layout (docs/references.md §8): a GwyContainer holding channel 0 at '/0/data' (a GwyDataField:
xres, yres, xreal, yreal, xoff, yoff, heights in a row-major yres x xres array, units 'm'),
its title at '/0/data/title', metadata strings in a GwyContainer at '/0/meta' (each marked
as a string: gwyfile would store a one-character string such as "0" as a char, which reads
back as the number 48; numbers are written as the shortest text that reads back exactly,
`repr(float)`), and, when
non-finite pixels had to be replaced (.gwy doubles must be finite), a mask channel at
'/0/mask' (1 where a pixel was NaN/inf and now holds the mean of the finite pixels).
An existing file is never overwritten.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from gwyfile.objects import GwyContainer, GwyDataField


class GwyFileExistsError(FileExistsError, ValueError):
    """The target .gwy file exists; caught as FileExistsError or as ValueError (bad input)."""


def export_gwy(
    path: str | os.PathLike[str],
    image_m: np.ndarray,
    x_size_m: float,
    y_size_m: float,
    title: str,
    metadata: dict[str, str | int | float],
    mask: np.ndarray | None = None,
    *,
    x_offset_m: float = 0.0,
    y_offset_m: float = 0.0,
) -> Path:
    """Write `image_m` (heights in m; rows = lines along Y, columns = X) to a new .gwy file.

    x_size_m and y_size_m are the physical width and height of the whole image. `mask`
    (True = marked) is written as '/0/mask', together with any non-finite pixels. Returns
    the path written. Raises GwyFileExistsError (a FileExistsError and a ValueError) for an
    existing file, ValueError for other unusable input.
    """
    target = Path(path)
    image = np.asarray(image_m, dtype=float)
    if image.ndim != 2 or min(image.shape) < 1:
        raise ValueError(f"a .gwy image must be a 2-D array, not one of shape {image.shape}")
    for name, size in (("x_size_m", x_size_m), ("y_size_m", y_size_m)):
        if not (math.isfinite(size) and size > 0):
            raise ValueError(f"{name} must be a positive length in metres, not {size!r}")
    if not (math.isfinite(x_offset_m) and math.isfinite(y_offset_m)):
        raise ValueError("the image offsets must be finite")
    bad = ~np.isfinite(image)
    if bad.all():
        raise ValueError("the image holds no finite pixels (all NaN or inf); nothing to export")
    marked = bad.copy()
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != image.shape:
            raise ValueError(
                f"the mask's shape {mask.shape} differs from the image's {image.shape}"
            )
        marked |= mask
    data = np.where(bad, float(np.mean(image[~bad])), image)
    meta_text: dict[str, str] = {}
    for key, value in metadata.items():
        if not isinstance(key, str) or isinstance(value, bool):
            raise ValueError(f"metadata must map names to text or numbers; {key!r}: {value!r}")
        if isinstance(value, int | float | np.floating | np.integer):
            meta_text[key] = repr(float(value)) if isinstance(value, float) else str(value)
        elif isinstance(value, str):
            meta_text[key] = value
        else:
            raise ValueError(f"metadata must map names to text or numbers; {key!r}: {value!r}")
    if target.exists():
        raise GwyFileExistsError(f"{target} already exists; .gwy export never overwrites a file")

    container = GwyContainer()
    container["/0/data"] = GwyDataField(
        np.ascontiguousarray(data),
        xreal=float(x_size_m),
        yreal=float(y_size_m),
        xoff=float(x_offset_m),
        yoff=float(y_offset_m),
        si_unit_xy="m",
        si_unit_z="m",
    )
    container["/0/data/title"] = str(title)
    meta = GwyContainer()
    for key, value in meta_text.items():
        meta[key] = value
        meta.typecodes[key] = "s"  # Gwyddion's metadata are strings; never a char
    container["/0/meta"] = meta
    if marked.any():
        container["/0/mask"] = GwyDataField(
            marked.astype(float),
            xreal=float(x_size_m),
            yreal=float(y_size_m),
            xoff=float(x_offset_m),
            yoff=float(y_offset_m),
            si_unit_xy="m",
            si_unit_z="",
        )
    payload = b"GWYP" + container.serialize()
    try:
        handle = open(target, "xb")  # exclusive: also refuses a file created meanwhile
    except FileExistsError as error:
        raise GwyFileExistsError(
            f"{target} already exists; .gwy export never overwrites a file"
        ) from error
    with handle:
        handle.write(payload)
    return target
