"""Real-time scheduling for the control-loop processes (no ROS import): SCHED_FIFO for every
thread of the process (the DDS receive threads deliver the commands and states too) and locked
memory, or the reason it was refused (the node then runs with normal scheduling and says so)."""

from __future__ import annotations

import os

__all__ = ['set_realtime_priority', 'set_timer_slack', 'validate_realtime_priority']


def validate_realtime_priority(value) -> str:
    """'' when ``value`` is a valid realtime_priority (0 = off, 1-99 SCHED_FIFO), else the
    reason (a whole float such as 80.0 is accepted, as the simulator accepts it)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            (isinstance(value, float) and not value.is_integer()) or not 0 <= value <= 99:
        return (f'realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-99, got '
                f'{value!r}')
    return ''


def set_timer_slack(ns: int = 1) -> bool:
    """Timer slack of the calling thread (and of the threads it creates after this) to ``ns``
    nanoseconds; True on success. Linux lets every sleep of a normally scheduled thread end up
    to 50 us late by default so that wake-ups coalesce; the 1 kHz loop sleeps until 200 us
    before its deadlines, and that slack was most of a wait's 80 us median overshoot (36 us
    with 1 ns, docs/reliability.md). SCHED_FIFO threads have no slack anyway."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(29, int(ns), 0, 0, 0) == 0  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        return False


def set_realtime_priority(priority: int, lock_memory: bool = True) -> str:
    """SCHED_FIFO at ``priority`` (1-99) for this process; '' on success, else why not.
    0 leaves the scheduling alone."""
    if priority <= 0:
        return ''
    try:
        for tid in [0] + [int(t) for t in os.listdir('/proc/self/task')]:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError, AttributeError) as exc:
        return f'SCHED_FIFO {priority} refused ({exc})'
    if not lock_memory:
        return ''
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(3) != 0:  # MCL_CURRENT | MCL_FUTURE
            return f'SCHED_FIFO {priority} set; mlockall failed (errno {ctypes.get_errno()})'
    except OSError as exc:
        return f'SCHED_FIFO {priority} set; mlockall unavailable ({exc})'
    return ''
