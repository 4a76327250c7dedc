"""Ctrl-C and SIGTERM unwind a command, once, so its cleanup runs before it exits.

Python's default for SIGTERM (``kill``, a job scheduler's time limit, CI's timeout) ends
the process at once: no ``finally`` clause runs, so temporary files stay behind and
child processes run on. And a second Ctrl-C, pressed while the first one's cleanup runs,
stops that cleanup half way. Within :func:`stops_unwind`, the first SIGTERM raises
:class:`Terminated`, a :class:`KeyboardInterrupt`, where the program is, as the first
Ctrl-C raises KeyboardInterrupt; later ones are ignored while it unwinds. One ``except
KeyboardInterrupt`` then handles both, and :func:`exit_status` gives the shell's
convention: 130 for Ctrl-C, 143 for SIGTERM. Within :func:`signals_deferred` (cleanup that
must finish: killing a kernel, removing its folder) both signals wait until its end. The
``matfix`` and ``grade`` commands use them.

Examples
--------
>>> import signal
>>> with stops_unwind():
...     try:
...         signal.raise_signal(signal.SIGTERM)
...     except KeyboardInterrupt as stop:
...         signal.raise_signal(signal.SIGINT)      # a second stop: ignored
...         print(type(stop).__name__, exit_status(stop))
Terminated 143
>>> exit_status(KeyboardInterrupt())
130
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["Terminated", "exit_status", "signals_deferred", "stops_unwind"]

_STOPS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so it unwinds as Ctrl-C does."""


def _in_main_thread() -> bool:
    # Python runs signal handlers in the main thread only, and sets them only there
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def stops_unwind() -> Iterator[None]:
    """Within: the first Ctrl-C raises KeyboardInterrupt and the first SIGTERM
    :class:`Terminated`; after it, both are ignored until the block ends. A signal ignored
    before (SIGINT in a shell's background job) stays ignored. Only in the main thread
    (elsewhere it changes nothing); the handlers before are put back."""
    if not _in_main_thread():
        yield
        return

    def first(signum: int, frame: object) -> None:
        for s in _STOPS:
            if signal.getsignal(s) is first:
                signal.signal(s, signal.SIG_IGN)     # the stop is unwinding: no second one
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    before = {s: signal.getsignal(s) for s in _STOPS}
    for s, handler in before.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, first)
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Within: Ctrl-C and SIGTERM wait, so the block finishes. Only in the main thread (no
    other is interrupted by them). One that came meanwhile is delivered at the end, to the
    handlers before, unless the block is ending by an exception (a stop is unwinding).

    Examples
    --------
    >>> import signal
    >>> try:
    ...     with signals_deferred():
    ...         signal.raise_signal(signal.SIGINT)
    ...         print("the block finishes")
    ... except KeyboardInterrupt:
    ...     print("then Ctrl-C")
    the block finishes
    then Ctrl-C
    """
    if not _in_main_thread():
        yield
        return
    came: list[int] = []
    before = {s: signal.signal(s, lambda signum, frame: came.append(signum)) for s in _STOPS}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
    if came and before[came[0]] not in (signal.SIG_IGN, None):
        signal.raise_signal(came[0])


def exit_status(stop: KeyboardInterrupt) -> int:
    """The exit status after ``stop``: 143 for SIGTERM (:class:`Terminated`), else 130."""
    return 143 if isinstance(stop, Terminated) else 130
