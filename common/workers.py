"""Worker processes that die with their parent.

A ``concurrent.futures.ProcessPoolExecutor``'s workers outlive a parent killed outright (``kill -9``, the
kernel's out-of-memory killer): blocked on their pipe, they hold their memory for as long as their work takes
(issue #43: two of ``vsynth corpus make``'s, 190 MB each, for 11 minutes). :func:`process_pool` makes a pool
whose workers ask the kernel to kill them when the parent goes (Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``),
and that exit at once if the parent is already gone when they start. Elsewhere (macOS, Windows) the request
does not exist: there the workers end when their pipe to the parent breaks, as the executor's own do.

The pool must be made, and its work submitted, from the thread that lives as long as it (the main thread, in
every command here): Linux sends the signal when the thread that started the worker ends.
"""

from __future__ import annotations

import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """In a worker: be killed when the process ``parent`` ends, or end now if it has ended already."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:                     # the parent died before the request was made
        os._exit(1)


def _start(parent: int, initializer, initargs) -> None:
    die_with_parent(parent)
    if initializer is not None:
        initializer(*initargs)


def process_pool(jobs: int, initializer=None, initargs=()) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``jobs`` workers that die with this process (see the module docstring),
    each running ``initializer(*initargs)`` first."""
    return ProcessPoolExecutor(jobs, initializer=_start, initargs=(os.getpid(), initializer, tuple(initargs)))
