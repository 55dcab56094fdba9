"""The time base: sample indices and model steps -> stamps in integer nanoseconds (no ROS).

Every message is stamped from the model's own counters, ``t0 + index / rate``, never from a
wake-up time; this module is the one place that conversion is written.
"""

from __future__ import annotations

import numpy as np


def stamps(t0_ns: int, index, rate: float) -> np.ndarray:
    """``t0 + index / rate`` [ns] as int64 (exact when ``rate`` [Hz] divides 1e9)."""
    return t0_ns + np.round(np.asarray(index, dtype=np.float64) * (1e9 / rate)).astype(np.int64)


def stamp_ns(t0_ns: int, index: int, rate: float) -> int:
    """The stamp [ns] of one sample or step ``index`` at ``rate`` [Hz]: :func:`stamps` of one,
    in Python scalars (the same double product, rounded half to even as ``np.round``; the pacer
    asks for a dozen per wake-up).
    """
    return int(t0_ns) + round(float(index) * (1e9 / rate))
