"""Ending a run from outside: Ctrl-C (SIGINT), SIGTERM and a wall-clock limit.

Inside :func:`interruptible`, SIGTERM and the wall-clock alarm raise :class:`RunStopped`
(SIGINT raises Python's KeyboardInterrupt) in the main thread, at the next Python callback of
the simulation (at the latest the next controller sample): the simulation stops there and keeps
what it computed, with the verdict ``interrupted`` and the reason.  Outside the main thread
(a worker of a sweep) signals cannot be caught, and the context does nothing.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


class RunStopped(Exception):
    """The run was stopped from outside; ``reason`` says how."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


def _raise_stop(reason: str):
    def handler(signum, frame):
        raise RunStopped(reason)

    return handler


@contextmanager
def interruptible(wall_time_limit: float | None = None):
    """Turn SIGTERM and (with ``wall_time_limit`` seconds) the wall clock into RunStopped."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous_term = signal.signal(signal.SIGTERM, _raise_stop("terminated by a signal (SIGTERM)"))
    previous_alarm = None
    if wall_time_limit is not None:
        previous_alarm = signal.signal(
            signal.SIGALRM, _raise_stop(f"the wall-clock limit of {wall_time_limit:g} s elapsed"))
        signal.setitimer(signal.ITIMER_REAL, wall_time_limit)
    try:
        yield
    finally:
        if wall_time_limit is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous_alarm)
        signal.signal(signal.SIGTERM, previous_term)
