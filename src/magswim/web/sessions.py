"""Browser sessions: a bounded table of them, each with its rate limits and what it holds (its
robot link, its websockets).

A session is made by the page itself (GET /) when it has no valid session cookie (every API call
without one is refused, 401), and named by 32 random
bytes (``secrets``). The table holds at most ``max_sessions``; a new one replaces the session
idle longest when that one has been idle for ``idle_s``, and is refused otherwise (HTTP 503, a
JSON error), so a flood of new clients cannot grow the server's memory.
"""

from __future__ import annotations

import secrets
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from . import limits as L

COOKIE = "magswim_session"


class Bucket:
    """A token bucket: ``burst`` tokens, ``rate`` more each second."""

    def __init__(self, burst: float, rate: float):
        self.burst, self.rate = float(burst), float(rate)
        self.tokens, self.t = float(burst), time.monotonic()
        self._lock = threading.Lock()

    def take(self) -> bool:
        with self._lock:
            now = time.monotonic()
            self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
            self.t = now
            if self.tokens >= 1.0:
                self.tokens -= 1.0
                return True
            return False


@dataclass
class Session:
    id: str
    created: float = field(default_factory=time.monotonic)
    last_seen: float = field(default_factory=time.monotonic)
    buckets: dict[str, Bucket] = field(default_factory=lambda: {
        "eval": Bucket(L.EVAL_BURST, L.EVAL_RATE), "command": Bucket(L.COMMAND_BURST, L.COMMAND_RATE),
        "other": Bucket(L.OTHER_BURST, L.OTHER_RATE)})
    sockets: int = 0
    #: the operator console of this session (magswim.web.console.Console), made on first use
    console: Any = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def touch(self) -> None:
        self.last_seen = time.monotonic()

    def allow(self, kind: str) -> bool:
        return self.buckets[kind].take()

    def close(self) -> None:
        console, self.console = self.console, None
        if console is not None:
            console.close()


class SessionTable:
    def __init__(self, max_sessions: int = L.MAX_SESSIONS, idle_s: float = L.SESSION_IDLE_S):
        self.max_sessions, self.idle_s = max_sessions, idle_s
        self._sessions: dict[str, Session] = {}
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._sessions)

    def get(self, sid: str | None) -> Session | None:
        if not sid or len(sid) > 100:
            return None
        s = self._sessions.get(sid)
        if s is not None:
            s.touch()
        return s

    def new(self) -> Session | None:
        """A new session, or None when the table is full and no session has been idle long enough."""
        dropped = None
        with self._lock:
            if len(self._sessions) >= self.max_sessions:
                now = time.monotonic()
                idle = min(self._sessions.values(), key=lambda s: s.last_seen)
                if now - idle.last_seen < self.idle_s or idle.sockets > 0:
                    return None
                dropped = self._sessions.pop(idle.id)
            s = Session(secrets.token_urlsafe(32))
            self._sessions[s.id] = s
        if dropped is not None:
            dropped.close()
        return s

    def all(self) -> list[Session]:
        return list(self._sessions.values())

    def close_all(self) -> None:
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for s in sessions:
            s.close()
