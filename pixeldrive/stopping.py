"""Stopping a long job cleanly on Ctrl-C or SIGTERM: the first signal asks, the job finishes
the step it is in and saves; a second Ctrl-C aborts at once."""

from __future__ import annotations

import signal
import threading
from typing import Any


class StopFlag:
    """Turns the first SIGINT/SIGTERM into a request to stop cleanly; a second SIGINT aborts."""

    def __init__(self, signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> None:
        self.requested: str | None = None
        self._signals = signals
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopFlag:
        if threading.current_thread() is threading.main_thread():
            for sig in self._signals:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = signal.Signals(signum).name

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
