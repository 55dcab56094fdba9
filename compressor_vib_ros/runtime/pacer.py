"""Pacing a plant against a clock, without ROS: the model's clock, the lead, catch-up and skip,
and the release of messages at their stamps.

Time line. "Now" is read by the caller (the steady clock through :class:`ModelClock`, or a
simulation clock) as model time since ``t0`` [ns]. Messages are stamped from the plant's step
counter; the stamp that is *due* now is ``t0 + now - behind``, where ``behind`` is the model
time given up by overruns, so stamps stay gap-free and fall behind the clock instead of
bunching. On every wake-up (:meth:`Pacer.release`, then :meth:`Pacer.plan`) everything stamped
at or before the due stamp goes out (:class:`~.release.ReleaseQueue`), and when the computed
model leads the due stamp by less than two ``loop_period`` of model time, one more block is
computed: enough to lead by that plus one ``block_period``. The lead therefore stays between
two wake-ups (the next wake-up finds its messages computed even if this one's block took a
while) and that plus one block. A model more than ``max_catch_up`` behind skips the backlog
(an overrun): stamps fall behind by the skipped, whole steps.

The pacer is the Drake-style "clock + policy" half of the node; the node turns its decisions
into plant steps and publishes (:mod:`..ros.node`). It is tested on a simulated clock.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

from ..model.schema import param
from .release import Batch, ReleaseQueue


@dataclass(frozen=True, kw_only=True)
class PacerSettings:
    """The real-time loop's periods and catch-up limit."""

    loop_period: float = param(0.002, unit='s', lo=0.0002, hi=0.1,
                               desc='wake-up period of the real-time loop: a message goes out within it of its stamp')
    block_period: float = param(0.01, unit='s', lo=0.001, hi=0.5,
                                desc='model time computed per block; the model runs up to one block (plus two '
                                     'loop periods) ahead of the clock, and a command takes effect there')
    max_catch_up: float = param(0.5, unit='s', lo=0.01, hi=10.0,
                                desc='how far the model may fall behind the clock; a larger backlog is skipped')


class ModelClock:
    """Model time [ns since t0] from a steady clock at a real-time factor; changing the factor
    continues from the current time (no jump). ``now`` is the steady clock [ns]."""

    def __init__(self, rtf: float = 1.0, now: Callable[[], int] = time.monotonic_ns):
        self._now, self.rtf = now, rtf
        self.start()

    def start(self) -> None:
        """Model time 0 is now."""
        self._wall_base, self._base = self._now(), 0

    def read(self) -> int:
        """Model time [ns] the clock says it is now."""
        return self._base + int((self._now() - self._wall_base) * self.rtf)

    def set_rate(self, rtf: float) -> None:
        """Simulated seconds per steady second from now on."""
        if rtf != self.rtf:
            self._base, self._wall_base = self.read(), self._now()
            self.rtf = rtf


@dataclass(frozen=True)
class Plan:
    """What a wake-up must compute: ``steps`` more integrator steps; ``skipped`` steps of model
    time given up as an overrun, when the model was ``late_ns`` behind the due stamp."""

    steps: int
    skipped: int = 0
    late_ns: int = 0


class Pacer:
    """Lead, catch-up and release policy for a plant stepped at ``rate`` [Hz]."""

    def __init__(self, settings: PacerSettings, rate: float):
        self.settings, self.h = settings, 1.0 / rate
        self.queue = ReleaseQueue()   # computed, not yet due
        self.behind_ns = 0            # model time skipped by overruns: stamps lag the clock by this
        self.overruns = self.skipped_steps = 0
        self.rtf = 1.0                # model seconds per loop-period second (the lead scales with it)
        self._release_lag_ns = 0      # worst publish delay since the last take_release_lag()

    def due_ns(self, clock_ns: int) -> int:
        """The stamp due at clock time ``clock_ns`` (``t0 +`` model time) [ns]."""
        return clock_ns - self.behind_ns

    def push(self, batches: list[Batch]) -> None:
        """Queue computed messages for their release."""
        self.queue.push(batches)

    def release(self, due_ns: int) -> list[tuple[str, list[bytes]]]:
        """(topic, payloads) of everything stamped at or before ``due_ns``, in stamp order per topic."""
        out, oldest = self.queue.pop_due(due_ns)
        if oldest is not None:
            self._release_lag_ns = max(self._release_lag_ns, due_ns - oldest)
        return out

    def take_release_lag(self) -> int:
        """The worst delay [ns] of a released message behind its stamp since the last call."""
        lag, self._release_lag_ns = self._release_lag_ns, 0
        return lag

    def plan(self, due_ns: int, computed_ns: int) -> Plan:
        """How many steps to compute now, the model being computed up to the stamp
        ``computed_ns`` and ``due_ns`` being due (see the module docstring)."""
        s, h = self.settings, self.h
        low = round(2 * s.loop_period * self.rtf * 1e9)  # two wake-ups of model time
        lead = computed_ns - due_ns
        if lead >= low:
            return Plan(0)
        skip = 0
        if -lead > s.max_catch_up * 1e9:  # fell behind: skip, do not spiral
            skip = math.floor(-lead * 1e-9 / h)
            self.overruns += 1
            self.skipped_steps += skip
            skipped_ns = round(skip * h * 1e9)
            self.behind_ns += skipped_ns
            lead += skipped_ns
        target = low + s.block_period * 1e9
        return Plan(math.floor((target - lead) * 1e-9 / h + 1e-9), skip, computed_ns - due_ns)
