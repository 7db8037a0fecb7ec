"""A wall-clock and memory budget for one command, so a pathological file cannot take the machine.

`mph check` and `mph flatten` run under `budget(seconds, megabytes)`: past the time a
`BudgetExceeded` is raised in the main thread (the message then names the place in the model being
processed, as an internal error does), and the address space may grow by at most `megabytes`
beyond what the process holds when the block starts (numpy, scipy and symengine already loaded),
so a huge allocation fails with `MemoryError` instead of swapping until the kernel kills the
process. If the time runs out
inside a long call that never returns to Python, a watchdog ends the process a few seconds later
with the same message. Unix only (`signal.setitimer`, `resource`); elsewhere the block runs
without a budget.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

GRACE = 5.0
"""Seconds the watchdog waits past the budget for the main thread to stop by itself."""


class BudgetExceeded(Exception):
    """The command used up its time budget."""


@contextmanager
def budget(seconds: float | None, megabytes: float | None, what: str = "mph"):
    """Run the block with at most `seconds` of wall-clock time and `megabytes` of address space
    (None or 0: no limit on that one)."""
    restore_memory = _cap_memory(megabytes)
    restore_timer, done = _arm_timer(seconds, what)
    try:
        yield
    finally:
        done.set()
        restore_timer()
        restore_memory()


def _cap_memory(megabytes: float | None):
    try:
        import resource
    except ImportError:
        return lambda: None
    if not megabytes:
        return lambda: None
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    wanted = _address_space() + int(megabytes * 2**20)
    if hard != resource.RLIM_INFINITY:
        wanted = min(wanted, hard)
    resource.setrlimit(resource.RLIMIT_AS, (wanted, hard))
    return lambda: resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _address_space() -> int:
    """Bytes of address space the process holds now (the libraries already mapped)."""
    try:
        with open("/proc/self/statm") as handle:
            return int(handle.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _arm_timer(seconds: float | None, what: str):
    done = threading.Event()
    if not seconds or not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        return (lambda: None), done

    def expired(signum, frame):
        raise BudgetExceeded(f"stopped after {seconds:g} s (the time limit; --time-limit raises it)")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    threading.Thread(target=_watchdog, args=(seconds + GRACE, done, what), daemon=True).start()

    def restore():
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return restore, done


def _watchdog(seconds: float, done: threading.Event, what: str) -> None:
    """End the process when the main thread is stuck in a call that the alarm cannot interrupt."""
    if done.wait(seconds):
        return
    sys.stderr.write(f"{what}: error: stopped after {seconds - GRACE:g} s (the time limit; --time-limit "
                     "raises it); the compiler was inside a long computation\n")
    sys.stderr.flush()
    os._exit(1)
