"""What a long job shows while it runs: one facility for every study and command.

:class:`Progress` follows tqdm's conventions. On a terminal it is a tqdm bar (done / total,
rate, ETA), redrawn in place. On anything else (a pipe, a log file, a notebook widget's
stream) it writes plain lines, never a carriage return: one for every unit of work the
caller marks as one (an atlas chunk, a continuation point: ``every=True``), otherwise at
most one every :data:`INTERVAL` seconds, and the last one. Quiet, it writes nothing. Each
line says the same as the bar::

    simulate: 1200/4000 cycles, 812 cycles/s, ETA 0:00:03

A :class:`Progress` is also the ``progress(n)`` callback the library's long functions take
(``simulate(..., progress=...)``): calling it adds ``n`` done. The rate leaves out the start-up
paid by the first unit of work (a compilation) once more units are done.
"""

from __future__ import annotations

import math
import sys
import time

#: The least time between two plain lines of a job that does not mark each unit of work.
INTERVAL = 2.0


def format_eta(seconds: float) -> str:
    """``H:MM:SS`` of a duration in seconds, or ``?`` when it is not known."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Progress:
    """The progress of one job: a tqdm bar on a terminal, plain lines otherwise, nothing
    when quiet (see the module's docstring).

    **Arguments:**

    - ``desc``: what runs, the start of every line (``"atlas"``, ``"simulate"``);
    - ``total``: the units of work in all (``None``: not known; no ETA then);
    - ``unit``: the name of one unit (``"rotor"``, ``"cycle"``, ``"point"``), plural with
      an ``s``;
    - ``quiet``: show nothing;
    - ``stream``: where it goes (default: ``sys.stderr``);
    - ``initial``: the units already done before this run (a resumed job);
    - ``every``: a plain line for every :meth:`update` (each one is a unit of work worth a
      line), else at most one every ``interval`` seconds and the last one;
    - ``interval``: the least seconds between two plain lines when not ``every``.
    """

    def __init__(
        self,
        desc: str,
        total: int | None,
        unit: str,
        *,
        quiet: bool = False,
        stream=None,
        initial: int = 0,
        every: bool = False,
        interval: float = INTERVAL,
    ):
        self.desc, self.total, self.unit = desc, total, unit
        self.stream = sys.stderr if stream is None else stream
        self.done = self.initial = initial
        self.quiet, self.every, self.interval = quiet, every, interval
        self.t0 = self.last = time.perf_counter()
        self.first = None  # (time, units done) at the first update: the start-up behind
        self.lines = 0  # plain lines written
        self.pending = False  # an update not yet said in a plain line
        self.bar = None
        if not quiet and _is_tty(self.stream):
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, initial=initial, unit=unit, desc=desc, file=self.stream,
                dynamic_ncols=True,
            )  # fmt: skip

    def __call__(self, n: int = 1) -> None:
        self.update(n)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def rate(self) -> float:
        """Units per second: since the first update once there are more (the first unit of
        work also paid the start-up, e.g. the compilation), else since the run started; NaN
        before the first unit."""
        now = time.perf_counter()
        t0, done = self.t0, self.done - self.initial
        if self.first is not None and self.done > self.first[1]:
            t0, done = self.first[0], self.done - self.first[1]
        elapsed = now - t0
        return done / elapsed if elapsed > 0 and done > 0 else math.nan

    def line(self, text: str = "") -> str:
        """The plain line of the progress so far, ``text`` (what was just done) first."""
        units = f"{self.unit}s"
        count = f"{self.done}/{self.total}" if self.total is not None else f"{self.done}"
        rate = self.rate()
        parts = [p for p in (text, f"{count} {units}") if p]
        parts.append(f"{rate:.3g} {units}/s" if math.isfinite(rate) else f"? {units}/s")
        if self.total is not None:
            left = (self.total - self.done) / rate if rate > 0 else math.nan
            parts.append(f"ETA {format_eta(left)}")
        return f"{self.desc}: " + ", ".join(parts)

    def set_total(self, total: int | None) -> None:
        """The units in all, once the job knows them."""
        self.total = total
        if self.bar is not None and self.bar.total != total:
            self.bar.total = total
            self.bar.refresh()

    def update(self, n: int = 1, text: str = "") -> None:
        """Add ``n`` units done; ``text`` says what was just done (in the plain line, and
        beside the bar)."""
        self.done += n
        if self.first is None:
            self.first = (time.perf_counter(), self.done)
        if self.quiet:
            return
        if self.bar is not None:
            if text:
                self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(n)
            return
        now = time.perf_counter()
        finished = self.total is not None and self.done >= self.total
        if self.every or finished or now - self.last >= self.interval:
            self._write(self.line(text))
            self.last = now
        else:
            self.pending = True

    def _write(self, text: str) -> None:
        print(text, file=self.stream, flush=True)
        self.lines += 1
        self.pending = False

    def close(self) -> None:
        """End the bar; in plain lines, say the last progress if no line has yet."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.pending and not self.quiet:
            self._write(self.line())
