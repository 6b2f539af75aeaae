"""A circuit breaker for a shared store (no Dash): after a failure, skip the store for a while.

One :class:`Breaker` guards one store of one process (the cache's Redis or folder, the class
rooms' Redis or SQLite file).  :meth:`Breaker.usable` says whether to try the store;
:meth:`Breaker.failed` opens the breaker for ``retry_after_s`` and logs one warning line (then
at most one every ``warn_every_s``); :meth:`Breaker.recovered` closes it and says so once.  A
stalled store therefore costs one socket timeout per ``retry_after_s``, and every call in
between fails at once.  The state lives on the instance (one per app), never at module level.
"""
from __future__ import annotations

import logging
import math
import threading
import time

#: After a failure, skip the store this long, s, before trying it again.
RETRY_AFTER_S = 10.0
#: At most one outage warning per this many seconds (per process and store).
WARN_EVERY_S = 60.0


class Breaker:
    """The breaker of the store named ``name`` (in its log lines)."""

    def __init__(self, name: str, retry_after_s: float = RETRY_AFTER_S,
                 warn_every_s: float = WARN_EVERY_S, logger: logging.Logger | None = None,
                 action: str = "working without it"):
        self.name = name
        self.retry_after_s = retry_after_s
        self.warn_every_s = warn_every_s
        self.log = logger or logging.getLogger("qcar_web.breaker")
        self.action = action
        self.failures = 0
        self._lock = threading.Lock()
        self._down_until = 0.0
        self._warned_at = -math.inf
        self._down = False

    def usable(self) -> bool:
        """Whether to try the store now (closed, or open for longer than ``retry_after_s``)."""
        return time.monotonic() >= self._down_until

    @property
    def down(self) -> bool:
        """Whether the last call to the store failed."""
        return self._down

    def failed(self, exc: BaseException) -> None:
        now = time.monotonic()
        with self._lock:
            self.failures += 1
            self._down_until = now + self.retry_after_s
            first = not self._down
            self._down = True
            warn = first or now - self._warned_at >= self.warn_every_s
            if warn:
                self._warned_at = now
        if warn:
            detail = (str(exc).splitlines() or [""])[0][:200]
            self.log.warning("qcar-web %s unavailable (%s: %s); %s, retrying every %g s",
                             self.name, type(exc).__name__, detail, self.action,
                             self.retry_after_s)

    def recovered(self) -> None:
        if self._down:
            with self._lock:
                was, self._down = self._down, False
            if was:
                self.log.warning("qcar-web %s reachable again", self.name)
