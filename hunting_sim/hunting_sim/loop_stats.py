"""Loop timing and latency statistics of the simulator's control loop (no ROS import).

Definitions (docs/graph.md, 'Timing figures'), all from ``time.perf_counter`` readings:

* deadline of cycle k: ``t_0 + k / rate`` (absolute, never accumulated);
* lateness: publish time of state k minus its deadline;
* on time: lateness <= ``on_time_tolerance_s`` (default 10 % of the period);
* overrun: cycle k ended (plant advanced) after the deadline of cycle k + 1;
* period jitter: (publish time k - publish time k-1) - period; reported as |jitter|;
* round trip: time the command answering state k was received by the simulator minus the time
  state k was published (it is applied in the same cycle when it arrives before the cycle's
  command budget ends).

``SampleRing`` keeps the newest ``capacity`` samples (diagnostics look at the newest window, the
end-of-run summary at everything kept; the default capacity holds 2 minutes at 1 kHz).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['SampleRing', 'LoopStats', 'percentiles']


def percentiles(values, qs=(50.0, 99.0)) -> dict:
    """{'p50': ..., 'p99': ..., 'max': ...} of values (NaN when empty)."""
    v = np.asarray(values, dtype=np.float64)
    out = {}
    for q in qs:
        out[f'p{q:g}'] = float(np.percentile(v, q)) if v.size else math.nan
    out['max'] = float(v.max()) if v.size else math.nan
    return out


class SampleRing:
    """Fixed-capacity ring of float samples; ``total`` counts every sample ever added."""

    def __init__(self, capacity: int = 131072):
        if int(capacity) < 1:
            raise ValueError(f'capacity: must be >= 1, got {capacity!r}')
        self._buf = np.empty(int(capacity))
        self._n = 0
        self.total = 0

    def add(self, x: float) -> None:
        self._buf[self.total % self._buf.size] = x
        self.total += 1
        if self._n < self._buf.size:
            self._n += 1

    def __len__(self) -> int:
        return self._n

    def values(self, newest: int | None = None) -> np.ndarray:
        """The kept samples, oldest first (only the ``newest`` n when given)."""
        n = self._n if newest is None else min(int(newest), self._n)
        if n <= 0:
            return np.empty(0)
        end = self.total % self._buf.size
        idx = (np.arange(end - n, end)) % self._buf.size
        return self._buf[idx].copy()

    def clear(self) -> None:
        self._n = 0
        self.total = 0


class LoopStats:
    """Per-cycle timing and round-trip latency of a fixed-rate loop (see module doc)."""

    def __init__(self, rate_hz: float, on_time_tolerance_s: float | None = None,
                 capacity: int = 131072):
        if not (rate_hz > 0.0) or not math.isfinite(rate_hz):
            raise ValueError(f'rate_hz: must be finite and > 0, got {rate_hz!r}')
        self.period = 1.0 / float(rate_hz)
        self.tolerance = 0.1 * self.period if on_time_tolerance_s is None \
            else float(on_time_tolerance_s)
        self.lateness = SampleRing(capacity)
        self.jitter = SampleRing(capacity)
        self.busy = SampleRing(capacity)
        self.rtt = SampleRing(capacity)
        self.cycles = 0
        self.on_time = 0
        self.overruns = 0
        self.missed_answers = 0
        self.worst_lateness = -math.inf
        self.worst_cycle = -1
        self._prev_pub: float | None = None

    def cycle(self, t_deadline: float, t_publish: float, t_end: float) -> None:
        """Record one cycle: its deadline, when state k went out, when the step was done."""
        late = t_publish - t_deadline
        if late > self.worst_lateness:
            self.worst_lateness, self.worst_cycle = late, self.cycles
        self.cycles += 1
        self.lateness.add(late)
        if late <= self.tolerance:
            self.on_time += 1
        if t_end > t_deadline + self.period:
            self.overruns += 1
        if self._prev_pub is not None:
            self.jitter.add(abs((t_publish - self._prev_pub) - self.period))
        self._prev_pub = t_publish
        self.busy.add(t_end - t_publish)

    def unpaced_cycle(self, t_publish: float, t_end: float) -> None:
        """Record a cycle of an unpaced loop (lockstep): no deadline, so it is on time by
        definition; the interval between publications goes into ``jitter`` as a step time."""
        self.cycles += 1
        self.on_time += 1
        self.lateness.add(0.0)
        if self._prev_pub is not None:
            self.jitter.add(t_publish - self._prev_pub)
        self._prev_pub = t_publish
        self.busy.add(t_end - t_publish)

    def break_chain(self) -> None:
        """The next cycle's period is not comparable (a pause, a restart): no jitter sample."""
        self._prev_pub = None

    def round_trip(self, seconds: float) -> None:
        self.rtt.add(seconds)

    def missed(self) -> None:
        """The answer for a cycle did not arrive within that cycle."""
        self.missed_answers += 1

    def summary(self, newest: int | None = None) -> dict:
        """Figures over everything kept (or over the ``newest`` n samples), times in s."""
        late = self.lateness.values(newest)
        n = late.size
        on = int(np.count_nonzero(late <= self.tolerance)) if newest is not None else self.on_time
        cycles = n if newest is not None else self.cycles
        return {
            'period_s': self.period,
            'cycles': cycles,
            'on_time_tolerance_s': self.tolerance,
            'on_time_share': on / cycles if cycles else math.nan,
            'overruns': self.overruns,
            'missed_answers': self.missed_answers,
            'lateness_s': percentiles(late),
            'period_jitter_s': percentiles(self.jitter.values(newest)),
            'busy_s': percentiles(self.busy.values(newest)),
            'round_trip_s': percentiles(self.rtt.values(newest)),
            'round_trips': self.rtt.total,
            'worst_cycle': self.worst_cycle,
        }
