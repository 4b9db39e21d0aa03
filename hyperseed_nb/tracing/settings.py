"""Tracing settings (validated once) and the stop reasons of line ends."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum

import numpy as np

from .._validation import check_choice, check_nonnegative, check_positive
from ..errors import ParameterError
from .layout import SETTINGS2


class StopReason(IntEnum):
    """Why one end of a hyperstreamline stopped (the codes in ``stop_start``/``stop_end``)."""

    LENGTH = 0  # reached max_length
    STEPS = 1  # reached the maximum number of steps
    BOUNDARY = 2  # left the domain or the mask
    DEGENERATE = 3  # c_l below the threshold (or n out of the plane)
    DEFECT = 4  # entered a defect core
    ANGLE = 5  # turned more than max_angle in one step
    CLOSED = 6  # came back to its own seed: a closed loop
    PROXIMITY = 7  # came within d_test of another line, or of itself (separated placement)
    SEED = 8  # a one-way seed: this end is the seed itself


STOP_REASONS = tuple(r.name.lower() for r in StopReason)
INTEGRATORS = ("rk2", "rk4")
MIN_STEP, MAX_STEP = 0.01, 2.0  # grid cells
MAX_DIAGONALS = 100.0  # a line longer than this many domain diagonals is a mistake
MAX_LINE_STEPS = 2**22  # per direction: 128 MiB of buffer for one line


@dataclass(frozen=True)
class TraceSettings:
    """How lines are integrated and when they stop.

    Attributes
    ----------
    step : float
        Integration step in grid cells (of the smaller spacing).
    max_length : float or None
        Largest length per direction, in units of x; None: the domain diagonal.
    max_steps : int or None
        Largest number of steps per direction; None: ``ceil(max_length / step) + 1``.
    integrator : {"rk2", "rk4"}
        Heun's RK2 or the classic RK4.
    cl_stop : float
        Stop where ``c_l`` (lambda1 - lambda2) drops below ``cl_stop`` times its bulk
        (median) value; in [0, 1).
    max_angle : float
        Stop when the direction turns by more than this (degrees) in one step.
    """

    step: float = 0.5
    max_length: float | None = None
    max_steps: int | None = None
    integrator: str = "rk2"
    cl_stop: float = 0.3
    max_angle: float = 45.0

    def __post_init__(self) -> None:
        step = check_positive(self.step, name="step")
        if not MIN_STEP <= step <= MAX_STEP:
            raise ParameterError(
                f"step must be between {MIN_STEP} and {MAX_STEP} grid cells; got {self.step!r} "
                "(smaller steps only multiply the work: RK2 at 0.5 cells is accurate to "
                "round-off of the bilinear field; larger ones skip cells)."
            )
        check_positive(self.max_length, name="max_length", allow_none=True)
        if self.max_steps is not None and not (
            isinstance(self.max_steps, (int, np.integer)) and self.max_steps >= 1
        ):
            raise ParameterError(f"max_steps must be an integer >= 1; got {self.max_steps!r}.")
        check_choice(self.integrator, INTEGRATORS, name="integrator")
        cl_stop = check_nonnegative(self.cl_stop, name="cl_stop")
        if cl_stop >= 1.0:
            raise ParameterError(
                f"cl_stop must be below 1 (a fraction of the bulk c_l: at 1 every line stops "
                f"at once); got {self.cl_stop!r}. The default is 0.3."
            )
        angle = check_positive(self.max_angle, name="max_angle")
        if angle > 180.0:
            raise ParameterError(f"max_angle must be in (0, 180] degrees; got {self.max_angle!r}.")

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        """The option names (for keyword validation)."""
        return tuple(asdict(cls()))

    def kernel_config(self, h: float, diagonal: float, cl_bulk: float) -> np.ndarray:
        """The kernels' packed settings (layout :data:`~.layout.SETTINGS2`).

        Parameters
        ----------
        h : float
            The grid spacing that ``step`` counts in.
        diagonal : float
            The default ``max_length`` (the domain's diagonal).
        cl_bulk : float
            The bulk c_l that ``cl_stop`` is a fraction of.

        Returns
        -------
        ndarray
            Step length, max steps, max length, absolute c_l stop, cosine of the
            largest turn and the RK4 flag, each in its named slot.

        Raises
        ------
        ParameterError
            A max_length of more than :data:`MAX_DIAGONALS` diagonals, or one that takes
            more than :data:`MAX_LINE_STEPS` steps.
        """
        hlen = self.step * h
        max_length = self.max_length or diagonal
        if max_length > MAX_DIAGONALS * diagonal:
            raise ParameterError(
                f"max_length = {max_length:.3g} is {max_length / diagonal:.3g} domain diagonals; "
                f"lines end at the boundary, a defect or another line long before. Use "
                f"max_length <= {MAX_DIAGONALS * diagonal:.3g} ({MAX_DIAGONALS:g} diagonals), "
                "or leave it None."
            )
        max_steps = self.max_steps or int(math.ceil(max_length / hlen)) + 1
        if max_steps > MAX_LINE_STEPS:
            raise ParameterError(
                f"a line of max_length {max_length:.3g} at step {self.step:g} cells needs "
                f"{max_steps:.3g} steps per direction ({32 * max_steps / 2**30:.2g} GiB of "
                f"buffer per line); at most {MAX_LINE_STEPS:.3g} are allowed. Use a larger "
                "step (0.5 cells is the default) or a shorter max_length."
            )
        return SETTINGS2.pack(
            step=hlen,
            max_steps=max_steps,
            max_length=max_length,
            cl_stop=self.cl_stop * cl_bulk,
            cos_max=math.cos(math.radians(self.max_angle)),
            rk4=self.integrator == "rk4",
        )
