"""The layouts of the packed float arrays the tracing kernels take.

The compiled kernels take their settings and their grid geometry as small float64
arrays: one argument each, and an array of any length is one argument type, so a
kernel compiles once whatever the settings. Each array's layout is defined here once,
as an ordered tuple of slot names (:class:`Layout`). From it come

* an integer constant per slot, the slot's name in capitals (``STEP``, ``XMIN``,
  ``ORIGIN``, ...), that the kernels and their callers index with: numba reads
  module-level integers as compile-time constants, so ``cfg[STEP]`` compiles to the
  same load as ``cfg[0]``;
* :meth:`Layout.pack`, which fills an array by name and refuses a missing or an
  unknown name, and :meth:`Layout.unpack`, its inverse.

A slot several entries wide (the lattice's origin: x, y, z) is named by its first
entry; the kernels read entry ``a`` of it as ``geo[ORIGIN + a]``.

The layouts, and the arrays that have them:

:data:`SETTINGS2`
    ``cfg`` of the 2-D kernels (:meth:`~.settings.TraceSettings.kernel_config`).
:data:`SETTINGS3`
    ``cfg`` of the 3-D kernels: :data:`SETTINGS2`, then the separated placement's
    (the 3-D kernels take Heun steps and stop by the step count: they read neither
    ``max_length`` nor ``rk4``).
:data:`GRID2`
    ``geom`` of a 2-D :class:`~.field.TraceField`: the rectangle of the nodes and the
    inverse spacings. (Python code takes a bounding box as (xmin, xmax, ymin, ymax),
    as :attr:`~.field.TraceField.bounds` gives it; this array is the kernels' and is
    read by name only.)
:data:`LATTICE3`
    ``geo`` of a :class:`~.tracer3d.TraceField3D` (a lattice of nodes) and the grid of
    the 3-D voxel hash (:func:`~.hash3d.new_hash`, a lattice of cells).

The 2-D sample hash's configuration ``hc`` keeps its own named slots
(:mod:`.samples`): it is written slot by slot while lines are traced, not packed.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np


class Layout:
    """The layout of one packed float64 array: named slots in order, each one or
    several entries wide.

    Parameters
    ----------
    *slots : str or (str, int)
        The slot names in array order; ``(name, width)`` for a slot of ``width``
        entries (a vector, such as a lattice's origin).

    Attributes
    ----------
    names : tuple of str
        The slot names, in order.
    starts : mapping of str to int
        The index of each slot's first entry.
    widths : mapping of str to int
        The number of entries of each slot.
    size : int
        The length of a packed array.
    """

    def __init__(self, *slots: str | tuple[str, int]) -> None:
        starts: dict[str, int] = {}
        widths: dict[str, int] = {}
        at = 0
        for slot in slots:
            name, width = (slot, 1) if isinstance(slot, str) else slot
            if not name.isidentifier() or name in starts or int(width) < 1:
                raise ValueError(f"bad or repeated slot {slot!r} in a layout")
            starts[name], widths[name] = at, int(width)
            at += int(width)
        self._slots = tuple(slots)
        self.names = tuple(starts)
        self.starts = MappingProxyType(starts)
        self.widths = MappingProxyType(widths)
        self.size = at

    def __repr__(self) -> str:
        parts = [n if self.widths[n] == 1 else f"{n}[{self.widths[n]}]" for n in self.names]
        return f"Layout({', '.join(parts)})"

    def extended(self, *slots: str | tuple[str, int]) -> Layout:
        """This layout followed by ``slots``: its slots keep their indices, so kernels
        written for it read an extended array unchanged."""
        return Layout(*self._slots, *slots)

    def pack(self, **values) -> np.ndarray:
        """A new array of this layout, every slot filled from the keyword of its name.

        Parameters
        ----------
        **values : float or array_like
            One value per slot: a number for a one-entry slot (booleans pack as 1.0 and
            0.0), a sequence of the slot's width for a wider one.

        Returns
        -------
        ndarray (size,) of float64

        Raises
        ------
        TypeError
            A slot has no value, or a keyword names no slot (a value must never land in
            the wrong slot, nor a slot keep whatever memory held).
        ValueError
            A value does not have its slot's width.
        """
        missing = [n for n in self.names if n not in values]
        unknown = sorted(set(values) - set(self.names))
        if missing or unknown:
            raise TypeError(
                f"pack() of {self!r}: missing {missing}, unknown {unknown}; every slot "
                "takes exactly one value, by name."
            )
        out = np.empty(self.size)
        for name, value in values.items():
            a, w = self.starts[name], self.widths[name]
            v = np.asarray(value, dtype=float)
            if v.shape != (() if w == 1 else (w,)):
                raise ValueError(
                    f"slot {name!r} of {self!r} takes {'a number' if w == 1 else f'{w} values'}; "
                    f"got shape {v.shape}."
                )
            out[a : a + w] = v
        return out

    def unpack(self, array: np.ndarray) -> dict[str, float | np.ndarray]:
        """The slots of a packed array by name: floats, and copies of the wider slots.

        Parameters
        ----------
        array : ndarray (size,)

        Returns
        -------
        dict
            ``pack(**unpack(a))`` equals ``a``.
        """
        a = np.asarray(array, dtype=float)
        if a.shape != (self.size,):
            raise ValueError(f"{self!r} packs {self.size} values; got shape {a.shape}.")
        return {
            n: float(a[s]) if self.widths[n] == 1 else a[s : s + self.widths[n]].copy()
            for n, s in self.starts.items()
        }


SETTINGS2 = Layout(
    "step",  # step length, in units of x
    "max_steps",  # most steps per direction
    "max_length",  # longest line per direction
    "cl_stop",  # stop where c_l = lambda1 - lambda2 falls below this (absolute)
    "cos_max",  # cosine of the largest turn in one step
    "rk4",  # 1: RK4, 0: Heun's RK2
)
SETTINGS3 = SETTINGS2.extended(
    "r_core",  # stop this close to a disclination line
    "d_test",  # stop this close to a line placed before (and to a far part of its own)
    "d_sep",  # fill candidates lie this far from the line they come from
    "lag",  # the own samples at least this much arc back count as another line
    "d_close",  # back this close to its own seed, a line closes as a loop
    "min_length",  # shorter lines are dropped
    "fill",  # 1: fill the gaps after the seeds
    "stride",  # points of a line between two of its fill candidates
)
GRID2 = Layout("xmin", "ymin", "xmax", "ymax", "inv_dx", "inv_dy")
LATTICE3 = Layout(
    ("origin", 3),  # the first node (cell corner), x y z
    ("inv_spacing", 3),  # 1 / the node (cell) spacing per axis
    ("period", 3),  # the box's edge lengths (periodic: the period)
    ("count", 3),  # nodes (cells) per axis
    "periodic",  # 1: the box wraps, 0: bounded
)


def _constants(*layouts: Layout) -> dict[str, int]:
    """Every slot's index under its name in capitals; a name two layouts share must
    mean the same index (so one module can import the constants of several)."""
    out: dict[str, int] = {}
    for layout in layouts:
        for name, start in layout.starts.items():
            if out.setdefault(name.upper(), start) != start:
                raise ValueError(f"slot {name!r} has two indices across the layouts")
    return out


# (SETTINGS3 holds SETTINGS2's slots at their indices)
_CONSTANTS = _constants(SETTINGS2, SETTINGS3, GRID2, LATTICE3)
globals().update(_CONSTANTS)
LATTICE3_SIZE = LATTICE3.size  # (for the kernels: numba reads no attribute of a Layout)

__all__ = ["GRID2", "LATTICE3", "LATTICE3_SIZE", "SETTINGS2", "SETTINGS3", "Layout", *_CONSTANTS]
