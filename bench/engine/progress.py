"""A live progress line: stages done / failed / running, and an ETA."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _fmt_duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


class Progress:
    """Counts stage outcomes and redraws one status line (``stream=None``: silent).

    On a terminal the line is redrawn in place; otherwise a line is printed per change,
    at most every ``every_s`` seconds, so logs stay short.
    """

    def __init__(self, total: int, cached: int = 0, stream: TextIO | None = sys.stderr,
                 every_s: float = 5.0) -> None:
        self.total, self.cached = total, cached
        self.done = self.failed = self.running = 0
        self.stream = stream
        self.every_s = every_s
        self.t0 = time.monotonic()
        self._last = 0.0
        self._printed = ""
        self._tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())

    def eta_s(self) -> float | None:
        finished = self.done + self.failed
        if not finished:
            return None
        elapsed = time.monotonic() - self.t0
        return elapsed / finished * (self.total - finished)

    def line(self) -> str:
        eta = self.eta_s()
        parts = [f"{self.done + self.failed}/{self.total} stages", f"done {self.done}",
                 f"failed {self.failed}", f"running {self.running}"]
        if self.cached:
            parts.append(f"in store {self.cached}")
        parts.append(f"elapsed {_fmt_duration(time.monotonic() - self.t0)}")
        parts.append(f"ETA {_fmt_duration(eta)}" if eta is not None else "ETA -")
        return " | ".join(parts)

    def update(self, done: int = 0, failed: int = 0, running: int | None = None) -> None:
        self.done += done
        self.failed += failed
        if running is not None:
            self.running = running
        if self.stream is None:
            return
        now = time.monotonic()
        changed = bool(done or failed)
        if self._tty:
            self.stream.write("\r\033[K" + self.line())
            self.stream.flush()
        elif changed and (now - self._last >= self.every_s
                          or self.done + self.failed == self.total):
            self._printed = self.line()
            self.stream.write(self._printed + "\n")
            self.stream.flush()
            self._last = now

    def close(self) -> None:
        if self.stream is None:
            return
        if self._tty:
            self.stream.write("\r\033[K" + self.line() + "\n")
        elif self.line().split(" | elapsed")[0] != self._printed.split(" | elapsed")[0]:
            self.stream.write(self.line() + "\n")
        self.stream.flush()
