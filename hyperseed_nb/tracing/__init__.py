"""The tracing stage: orientation-aware hyperstreamlines of the major eigenvector.

:func:`trace_arrays` traces seed arrays with :class:`TraceSettings` on a
:class:`TraceField`; :class:`LineTracer` and :class:`Occupancy` serve placement
strategies that trace while they place. The tracer knows nothing of defects or
seeding: cores arrive as ``(x, y, radius)`` disks.
"""

from .field import TraceField
from .result import Hyperstreamlines
from .settings import STOP_REASONS, StopReason, TraceSettings
from .tracer import LineTracer, Occupancy, assemble, frames, settings_from, trace_arrays

__all__ = [
    "STOP_REASONS",
    "Hyperstreamlines",
    "LineTracer",
    "Occupancy",
    "StopReason",
    "TraceField",
    "TraceSettings",
    "assemble",
    "frames",
    "settings_from",
    "trace_arrays",
]
