"""A lossy, late link for fault injection (docs/reliability.md, 'Lost and late messages').
No ROS import; ``hunting_control.relay_node`` puts one in each direction between the simulator
and the controller.

``offer(item, now)`` decides, deterministically for a seed, whether the item is lost (random
drops with probability ``drop``, plus bursts: of every ``burst_every`` items the last
``burst_len`` are lost, counted by the item's ``seq`` when it has one, else by the offers: a
relay starved of CPU does not receive every state (its reader keeps the newest), and a burst
counted in offers then never came in a loaded run) and when it is due
(``now + delay_s + U(0, jitter_s)``, never before an item offered earlier: the link keeps
order, as a reliable DDS writer does). ``due(now)`` pops
what is due.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, field

__all__ = ['LinkFaults', 'LinkStats']


@dataclass
class LinkStats:
    offered: int = 0
    dropped_random: int = 0
    dropped_burst: int = 0
    delivered: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class LinkFaults:
    drop: float = 0.0
    burst_every: int = 0
    burst_len: int = 0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    seed: int = 0
    stats: LinkStats = field(default_factory=LinkStats)

    def __post_init__(self):
        for name, lo in (('drop', 0.0), ('delay_s', 0.0), ('jitter_s', 0.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= lo):
                raise ValueError(f'{name}: must be a finite number >= {lo:g}, got {v!r}')
        if self.drop > 1.0:
            raise ValueError(f'drop: must be a probability in [0, 1], got {self.drop!r}')
        for name in ('burst_every', 'burst_len'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f'{name}: must be an integer >= 0, got {v!r}')
        self._rng = random.Random(self.seed)
        self._queue: deque = deque()
        self._last_due = -math.inf

    def _in_burst(self, i: int) -> bool:
        return self.burst_every > 0 and self.burst_len > 0 and \
            (i % self.burst_every) >= self.burst_every - self.burst_len

    def offer(self, item, now: float, seq: int | None = None) -> bool:
        """True when the item will be delivered (then ``due`` returns it in time); ``seq``:
        the item's sequence number (bursts are placed by it), None: the offer count."""
        i = self.stats.offered if seq is None else int(seq)
        self.stats.offered += 1
        u = self._rng.random()  # drawn for every item: the pattern depends on the seed alone
        j = self._rng.random()
        if self._in_burst(i):
            self.stats.dropped_burst += 1
            return False
        if u < self.drop:
            self.stats.dropped_random += 1
            return False
        t_due = max(now + self.delay_s + j * self.jitter_s, self._last_due)
        self._last_due = t_due
        self._queue.append((t_due, item))
        return True

    def due(self, now: float) -> list:
        out = []
        q = self._queue
        while q and q[0][0] <= now:
            out.append(q.popleft()[1])
        self.stats.delivered += len(out)
        return out

    def next_due(self) -> float | None:
        return self._queue[0][0] if self._queue else None
