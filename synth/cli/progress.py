"""Progress on stderr for the long stages of a command.

On a terminal: one rich bar per stage.  Piped or logged (stderr not a terminal, where a
bar would only be drawn at the end): plain lines as the work goes, each starting with
:data:`PREFIX` -- a stage's start, its end with the time taken, and in between one line
at most every ``every_s`` seconds, and a line every ``heartbeat_s`` seconds while a stage
is silent (a single long step, e.g. one exact proof).  Library functions report their stages through a
``progress(stage, done, total)`` callback; the CLI passes the one this module yields.
"""
from __future__ import annotations

from contextlib import contextmanager
import threading
import time

from .app import err

#: The first word of every piped progress line (so that a reader, or a test, can tell
#: them from the one-line error of a failed command).
PREFIX = "synth: progress: "


class LineProgress:
    """``progress(stage, done, total, detail=None)`` writing plain lines to a console."""

    def __init__(self, console, every_s: float = 5.0, heartbeat_s: float = 30.0):
        self.console = console
        self.every_s = float(every_s)
        self.heartbeat_s = float(heartbeat_s)
        self._stages: dict[str, dict] = {}
        self._lock = threading.Lock()

    def heartbeat(self) -> None:
        """A line for each unfinished stage silent for ``heartbeat_s`` seconds."""
        now = time.monotonic()
        with self._lock:
            for stage, st in self._stages.items():
                if not st["finished"] and now - st["last"] >= self.heartbeat_s:
                    st["last"] = now
                    self._line(f"{stage} still running ({st['done']}/{st['total']}, "
                               f"{now - st['t0']:.0f} s)")

    def _line(self, text: str) -> None:
        self.console.print(PREFIX + text, markup=False, highlight=False, soft_wrap=True)
        self.console.file.flush()

    def __call__(self, stage: str, done: int, total: int, detail: str | None = None) -> None:
        with self._lock:
            self._report(stage, done, total, detail)

    def _report(self, stage, done, total, detail) -> None:
        now = time.monotonic()
        st = self._stages.get(stage)
        if st is not None:
            st["done"], st["total"] = done, total
        what = f"{stage}{': ' + detail if detail else ''}"
        if st is None:
            self._stages[stage] = {"t0": now, "last": now, "finished": done >= total > 0,
                                   "done": done, "total": total}
            self._line(f"{what} ({done}/{total})" if done < total or total == 0
                       else f"{what} done ({done}/{total}, 0.0 s)")
            return
        if st["finished"]:
            return
        if total and done >= total:
            st["finished"] = True
            self._line(f"{stage} done ({done}/{total}, {now - st['t0']:.1f} s)")
        elif detail is not None or now - st["last"] >= self.every_s:
            st["last"] = now
            self._line(f"{what} ({done}/{total}, {now - st['t0']:.0f} s)")


@contextmanager
def stage_progress(transient: bool = False, every_s: float = 5.0, console=None,
                   heartbeat_s: float = 30.0):
    """A ``progress(stage, done, total, detail=None)`` callback: rich bars on a terminal,
    plain lines (:class:`LineProgress`) when stderr is piped.

    Parameters
    ----------
    transient : bool
        Remove the bars when done (terminal only).
    every_s : float
        Piped: the shortest interval [s] between two lines of one stage (a ``detail``, e.g.
        the structure being solved, is always printed).
    console : rich.console.Console, optional
        Where to draw (default: the CLI's stderr console).
    heartbeat_s : float
        Piped: a line every this many seconds while a stage reports nothing.
    """
    con = err if console is None else console
    if not con.is_terminal:
        lines = LineProgress(con, every_s, heartbeat_s)
        stop = threading.Event()

        def beat():
            while not stop.wait(min(1.0, heartbeat_s)):
                lines.heartbeat()

        thread = threading.Thread(target=beat, name="synth-progress", daemon=True)
        thread.start()
        try:
            yield lines
        finally:
            stop.set()
            thread.join()
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=con, transient=transient) as prog:
        tasks = {}

        def progress(stage, done, total, detail=None):
            desc = f"{stage}: {detail}" if detail else stage
            if stage not in tasks:
                tasks[stage] = prog.add_task(desc, total=total)
            prog.update(tasks[stage], completed=done, total=total, description=desc)

        yield progress
