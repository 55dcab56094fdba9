"""The supply line: the frequencies the model accepts and the synchronous speed they give.

The one place both are written: the compressor file, the node's parameter and its
``line/frequency`` topic, scenario files and the command line all check against
:data:`LINE_RANGE` (an inverter-driven compressor runs from a few hertz to a few hundred;
mains are 50 or 60 Hz), and every synchronous speed is :func:`synchronous_speed`.
"""
import math

from ._jit import inline_kernel

LINE_RANGE = (1.0, 400.0)  # [Hz] accepted supply (drive) frequencies


@inline_kernel
def synchronous_speed(line_hz, poles):
    """Synchronous shaft speed ``w_s = 4 pi f / poles`` [rad/s] of a ``poles``-pole motor on a
    line of ``line_hz`` [Hz] (a 2-pole motor turns once per line cycle)."""
    return 4.0 * math.pi * line_hz / poles


def line_problem(hz) -> str | None:
    """Why ``hz`` is not an accepted line frequency (None when it is): NaN, infinite, not a
    float, or outside :data:`LINE_RANGE`."""
    lo, hi = LINE_RANGE
    if isinstance(hz, float) and math.isfinite(hz) and lo <= hz <= hi:
        return None
    return f'{hz!r} Hz is not a finite frequency in [{lo:g}, {hi:g}] Hz'
