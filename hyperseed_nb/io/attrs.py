"""Field attributes in files: what netCDF and zarr can store, and back."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ..errors import FieldError

_JSON = "json:"  # prefix of attributes that netCDF cannot store natively


def encode_attrs(attrs: dict) -> dict:
    """Attributes netCDF and zarr can store: bools as ints, None dropped,
    dicts/lists of mixed types as JSON strings (``"json:..."``)."""
    out: dict[str, Any] = {}
    for k, v in attrs.items():
        if v is None:
            continue
        if isinstance(v, (bool, np.bool_)):
            out[k] = int(v)
        elif isinstance(v, (str, int, float, np.integer, np.floating)):
            out[k] = v
        elif isinstance(v, np.ndarray) and v.dtype.kind in "iuf" and v.ndim == 1:
            out[k] = v
        else:
            try:
                out[k] = _JSON + json.dumps(
                    np.asarray(v).tolist() if isinstance(v, np.ndarray) else v
                )
            except TypeError as e:
                raise FieldError(
                    f"attrs[{k!r}] of type {type(v).__name__} cannot be written to a file; "
                    "store a number, string, 1-D numeric array or JSON-able value."
                ) from e
    return out


def decode_attrs(attrs: dict) -> dict:
    """The inverse of :func:`encode_attrs`."""
    out = {}
    for k, v in attrs.items():
        if isinstance(v, str) and v.startswith(_JSON):
            out[k] = json.loads(v[len(_JSON) :])
        elif isinstance(v, np.ndarray) and v.ndim == 0:
            out[k] = v.item()
        else:
            out[k] = v
    return out
