"""Progress bars on stderr for the long stages of a command (rich)."""
from __future__ import annotations

from contextlib import contextmanager

from .app import err


@contextmanager
def stage_progress(transient: bool = False):
    """A ``progress(stage, done, total)`` callback drawing one rich bar per stage on
    stderr, for the library functions that report their stages that way."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=err, transient=transient) as prog:
        tasks = {}

        def progress(stage, done, total):
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done, total=total)

        yield progress
