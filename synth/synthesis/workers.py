"""Independent tasks in worker processes (``synth synthesize --jobs``, robust synthesis):
the same results as in one process, in order."""
from __future__ import annotations

from typing import Callable


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the parent's to handle (it terminates the pool)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def in_workers(fn: Callable, tasks: list, jobs: int):
    """``fn(task)`` of every task, in order: in this process, or with ``jobs`` > 1 in a pool
    of spawned worker processes (``fn`` a module-level function, tasks and results
    picklable; for independent tasks the results are the same; the pool is terminated on
    any exception, Ctrl-C included).  A generator: consume it to the end."""
    if jobs <= 1 or len(tasks) <= 1:
        yield from map(fn, tasks)
        return
    import multiprocessing

    pool = multiprocessing.get_context("spawn").Pool(min(jobs, len(tasks)), _ignore_sigint)
    try:
        yield from pool.imap(fn, tasks)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
