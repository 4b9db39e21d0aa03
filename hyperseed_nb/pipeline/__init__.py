"""The one orchestrator: a field's stages, chosen once from its context.

:func:`stages_of` is the one way to get the stages of a Dataset. It validates the
field, resolves its :class:`~hyperseed_nb.field.FieldContext` and returns the
implementation for its dimension (:class:`PlanarStages` for 2-D,
:class:`VolumeStages` for 3-D), both offering the interface of :class:`Stages`. The
stages of the last few fields are kept by content (the field's fingerprint): the
accessor's calls, the figures, the report and the explorer on one unchanged field
share its defects, templates, tracer arrays and placed lines.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import xarray as xr

from ..errors import FieldTypeError
from ..field.context import FieldContext
from ..field.fingerprint import fingerprint
from ..field.validation import validate_field
from .base import FRAMES_KEPT, FRAMES_KEPT_BYTES, Frame, Stages
from .planar import PlanarStages
from .volume import VolumeStages

FIELDS_KEPT = 2
"""Fields whose stages are kept prepared (a notebook's current field, and one more)."""
_KEPT: OrderedDict[tuple, Stages] = OrderedDict()


def stages_of(
    ds: xr.Dataset, *, detect: dict | None = None, what: str = "This step", also: tuple = ()
) -> Stages:
    """The stages of a field, kept by content while it stays unchanged.

    Parameters
    ----------
    ds : xarray.Dataset
        A Q-tensor field, 2-D or 3-D, with or without ``t``.
    detect : dict, optional
        The detector's options by name (of :class:`~hyperseed_nb.topology.DefectSettings`
        for 2-D point defects, :class:`~hyperseed_nb.topology.LineSettings` for 3-D lines).
    what : str
        Names the caller in errors about the field.
    also : tuple of str
        The caller's other keywords, listed with the detector's in the message about an
        unknown one.

    Returns
    -------
    PlanarStages or VolumeStages
        The stages of a 2-D or of a 3-D field.
    """
    if not isinstance(ds, xr.Dataset):
        raise FieldTypeError(
            f"{what} takes an xarray.Dataset with a Q variable; got {type(ds).__name__}. "
            "Build one with hs.from_arrays(Q, x=..., y=...) or read a file with hs.open(path)."
        )
    key = fingerprint(ds)
    if key is not None:
        key = (key, tuple(sorted((detect or {}).items())))
        if key in _KEPT:
            _KEPT.move_to_end(key)
            return _KEPT[key]
    field = validate_field(ds)
    ctx = FieldContext.from_dataset(field, what, allow_3d=True)
    impl = VolumeStages if ctx.ndim == 3 else PlanarStages  # the one dimension dispatch
    stages = impl(field, ctx, impl.detector(detect or {}, what, also))
    if key is not None:
        _KEPT[key] = stages
        while len(_KEPT) > FIELDS_KEPT:
            _KEPT.popitem(last=False)
    return stages


def forget() -> None:
    """Drop every kept field's stages and the tracer's kept work and result blocks (frees
    their memory for the rest of the session; results a user holds stay valid). Also
    ``hs.forget()``."""
    from .._numba import release_pool, release_scratch

    _KEPT.clear()
    release_pool()
    release_scratch()


def Pipeline(ds: xr.Dataset, **_: Any) -> Stages:  # noqa: N802 - the old class name
    """The stages of a field; the old name of :func:`stages_of` (use that)."""
    return stages_of(ds)


__all__ = [
    "FRAMES_KEPT",
    "FRAMES_KEPT_BYTES",
    "Frame",
    "Pipeline",
    "PlanarStages",
    "Stages",
    "VolumeStages",
    "forget",
    "stages_of",
]


from .measures import compare_methods, placement_metrics  # noqa: E402  (they use stages_of)

__all__ += ["compare_methods", "placement_metrics"]
