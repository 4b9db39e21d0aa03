"""The tracing stage: orientation-aware hyperstreamlines of the major eigenvector.

:func:`trace_arrays` traces seed arrays with :class:`TraceSettings` on a
:class:`TraceField`; :class:`SeparatedTracer` serves placement strategies that
trace while they place (lines kept d_test apart, loops closed). The tracer knows
nothing of defects or seeding: cores arrive as ``(x, y, radius)`` disks.
"""

from .field import TraceField
from .result import Hyperstreamlines
from .separation import SampleHash, SeparatedTracer, Trace
from .settings import STOP_REASONS, StopReason, TraceSettings
from .tracer import assemble, frames, settings_from, trace_arrays

__all__ = [
    "STOP_REASONS",
    "Hyperstreamlines",
    "SampleHash",
    "SeparatedTracer",
    "StopReason",
    "Trace",
    "TraceField",
    "TraceSettings",
    "assemble",
    "frames",
    "settings_from",
    "trace_arrays",
]
