"""SIGTERM unwinds a command as Ctrl-C does, so its cleanup runs before it exits.

Python's default for SIGTERM (``kill``, a job scheduler's time limit, CI's timeout) ends
the process at once: no ``finally`` clause runs, so temporary files stay behind and
child processes run on. Within :func:`sigterm_unwinds`, SIGTERM raises
:class:`Terminated`, a :class:`KeyboardInterrupt`, where the program is; one ``except
KeyboardInterrupt`` then handles both, and :func:`exit_status` gives the shell's
convention: 130 for Ctrl-C, 143 for SIGTERM. The ``matfix`` and ``grade`` commands use it.

Examples
--------
>>> import signal
>>> with sigterm_unwinds():
...     try:
...         signal.raise_signal(signal.SIGTERM)
...     except KeyboardInterrupt as stop:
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

__all__ = ["Terminated", "exit_status", "sigterm_unwinds"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so it unwinds as Ctrl-C does."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


@contextlib.contextmanager
def sigterm_unwinds() -> Iterator[None]:
    """Within: SIGTERM raises :class:`Terminated`. Only in the main thread, where Python
    runs signal handlers (elsewhere it changes nothing); the handler before is put back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


def exit_status(stop: KeyboardInterrupt) -> int:
    """The exit status after ``stop``: 143 for SIGTERM (:class:`Terminated`), else 130."""
    return 143 if isinstance(stop, Terminated) else 130
