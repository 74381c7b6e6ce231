"""Modules imported on a thread while the workers compute.

``tuner tune`` needs the report's modules (python-control, matplotlib: about 1 s of
imports) only at its end. Importing them at start-up kept the command waiting; importing
them at the end does too. :func:`imports_meanwhile` imports them on a thread of the
parent process while the design runs on the workers, so the second core, idle while one
worker runs the breakpoint chain, does it.

A process forked while another thread is inside an import can inherit that import's
lock held: the thread is started only once the executor's processes exist
(:meth:`tuner.runtime.executor.Executor.start`) and joined before the block ends, so
no fork of the run happens while it imports. An import that fails is left for the code
that needs the module to raise; the others are imported.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

__all__ = ["imports_meanwhile"]


@contextmanager
def imports_meanwhile(modules: Sequence[str]) -> Iterator[None]:
    """Import ``modules`` on a thread during the block; the block ends once they are in."""
    if not modules:
        yield
        return

    def load() -> None:
        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # the module's user raises it, where it is needed
                continue

    thread = threading.Thread(target=load, name="tuner-imports", daemon=True)
    thread.start()
    try:
        yield
    finally:
        thread.join()
