"""Progress of a long command on stderr: a bar with an ETA on a terminal, plain lines elsewhere.

On a terminal one line is redrawn in place (carriage returns); in a pipe or a CI log each stage
prints a line when it starts, one every `every_s` seconds while it runs and one when it ends, with
no carriage return, so the log reads top to bottom.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any


class Stage:
    """One stage of `total` units (ticks, spills, cells) under a Reporter."""

    def __init__(self, reporter: Reporter, what: str, total: int, unit: str) -> None:
        self.r, self.what, self.total, self.unit = reporter, what, max(int(total), 0), unit
        self.done, self.t0 = 0, time.perf_counter()
        self._last = self.t0
        if not self.r.tty:
            self.r.line(f"  {what}: {self.total} {unit}" if self.total else f"  {what} ...")

    def update(self, n: int = 1) -> None:
        self.done += n
        now = time.perf_counter()
        if self.r.tty:
            if now - self._last >= 0.1 or self.done >= self.total:
                self._last = now
                self.r.redraw(self._bar(now))
        elif now - self._last >= self.r.every_s and self.done < self.total:
            self._last = now
            self.r.line(f"  {self.what}: {self.done}/{self.total} {self.unit}, {self._times(now)}")

    def _times(self, now: float) -> str:
        spent = now - self.t0
        if not self.done or not self.total:
            return f"{spent:.0f} s"
        eta = spent * (self.total - self.done) / self.done
        return f"{spent:.0f} s, ETA {eta:.0f} s"

    def _bar(self, now: float) -> str:
        width = 24
        full = int(width * self.done / self.total) if self.total else 0
        return (
            f"  {self.what} [{'#' * full}{'.' * (width - full)}] {self.done}/{self.total} {self.unit}  "
            f"{self._times(now)}"
        )

    def close(self) -> None:
        spent = time.perf_counter() - self.t0
        if self.r.tty:
            self.r.redraw("")
        self.r.line(f"  {self.what}: done in {spent:.1f} s")

    def __enter__(self) -> Stage:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None:
            self.close()
        elif self.r.tty:
            self.r.redraw("")  # the error is the last line, alone


class Reporter:
    """Where a command's progress goes (stderr by default); `quiet` prints nothing."""

    def __init__(self, stream: IO[str] | None = None, every_s: float = 5.0, quiet: bool = False) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.every_s, self.quiet = every_s, quiet
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty()) and not quiet
        self._width = 0
        self._held: list[str] | None = None

    def hold(self) -> None:
        """Keep lines back until `release` (a refusal before it is then the only line printed)."""
        self._held = []

    def release(self) -> None:
        held, self._held = self._held or [], None
        for text in held:
            self.line(text)

    def line(self, text: str) -> None:
        if self.quiet:
            return
        if self._held is not None:
            self._held.append(text)
            return
        self.stream.write(text + "\n")
        self.stream.flush()

    def redraw(self, text: str) -> None:
        if self._held is not None:
            return
        pad = max(self._width - len(text), 0)
        self.stream.write("\r" + text + " " * pad + ("\r" if not text else ""))
        self.stream.flush()
        self._width = len(text)

    def stage(self, what: str, total: int = 0, unit: str = "") -> Stage:
        return Stage(self, what, total, unit)


class CountingController:
    """A controller that reports each tick of the loop to a Stage (the loop steps every spill at once)."""

    def __init__(self, inner: Any, stage: Stage) -> None:
        self.inner, self.stage = inner, stage

    def reset(self, spills: Any) -> None:
        self.inner.reset(spills)

    def step(self, s: Any) -> Any:
        out = self.inner.step(s)
        self.stage.update()
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)
