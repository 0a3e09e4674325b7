"""Drive a sweep on a ``distributed.Client``: skip finished candidates, submit the rest,
store each result as it completes, assemble the Parquet file (docs/sweep.md)."""
from __future__ import annotations

from dataclasses import dataclass, field
import time
from pathlib import Path
from typing import Callable, Optional

from .plan import Plan
from .store import Store
from .task import error_rows, run_candidate


@dataclass
class SweepSummary:
    candidates: int = 0              # in the plan
    skipped: int = 0                 # finished before this run (their parts reused)
    ran: int = 0                     # tasks whose result this run stored
    duplicates: int = 0              # results dropped: their part was already there
    lost: int = 0                    # tasks Dask gave up on (rows 'error', not stored)
    rows: int = 0
    errors: int = 0                  # rows with status 'error'
    certified: int = 0               # rows with status 'certified'
    seconds: float = 0.0             # wall clock of this run
    task_seconds: list = field(default_factory=list)
    peak_rss_mb: dict = field(default_factory=dict)  # worker -> peak resident memory [MB]
    out: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class SweepInterrupted(Exception):
    """Ctrl-C during a sweep; ``summary`` says what was finished (and kept on disk)."""

    def __init__(self, summary: SweepSummary):
        super().__init__("interrupted")
        self.summary = summary


def run_sweep(plan: Plan, out: Path, client, force: bool = False,
              progress: Optional[Callable[[str, int, int], None]] = None) -> SweepSummary:
    """Run the candidates of ``plan`` not yet in ``OUT.parts/`` on ``client`` (one task per
    candidate), store each result as it completes, then write ``out``.

    Raises :class:`SweepInterrupted` on Ctrl-C (finished parts stay on disk), and the
    errors of :meth:`Store.prepare` before any work."""
    from distributed import as_completed

    t0 = time.perf_counter()
    store = Store(out)
    store.prepare(force)
    done = store.finished()
    todo = [c for c in plan.candidates if c["key"] not in done]
    s = SweepSummary(candidates=len(plan.candidates), skipped=len(plan.candidates) - len(todo),
                     out=str(out))
    label = f"sweep {plan.spec.name}"
    if progress:
        progress(label, s.skipped, s.candidates)
    lost: dict[str, list] = {}
    futures = client.map(run_candidate, todo, key=[f"synth-sweep-{c['key']}" for c in todo],
                         pure=False) if todo else []
    by_key = {f.key: c for f, c in zip(futures, todo)}
    try:
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except Exception as e:  # noqa: BLE001 - e.g. KilledWorker: a row, not a crash
                c = by_key[fut.key]
                lost[c["key"]] = error_rows(c, f"task lost: {type(e).__name__}: "
                                               f"{' '.join(str(e).split())[:300]}")
                s.lost += 1
            else:
                if store.write_part(res["key"], res["rows"]):
                    s.ran += 1
                else:
                    s.duplicates += 1
                s.task_seconds.append(res["seconds"])
                w = res["worker"]
                s.peak_rss_mb[w] = max(s.peak_rss_mb.get(w, 0.0), res["peak_rss_mb"])
            fut.release()
            if progress:
                progress(label, s.skipped + s.ran + s.duplicates + s.lost, s.candidates)
    except KeyboardInterrupt:
        client.cancel(futures)
        s.seconds = time.perf_counter() - t0
        raise SweepInterrupted(s) from None
    meta = {"spec": plan.spec.name, "spec_file": plan.source, "spec_sha256": plan.spec.source_hash,
            "kind": plan.spec.plant.kind}
    table = store.assemble(plan.candidates, extra=lost, metadata=meta, force=force)
    status = table.column("status").to_pylist()
    s.rows, s.errors, s.certified = len(status), status.count("error"), status.count("certified")
    s.seconds = time.perf_counter() - t0
    return s
