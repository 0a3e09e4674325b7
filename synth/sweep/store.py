"""Finished candidates on disk, and the Parquet file assembled from them.

``OUT.parquet.parts/`` holds one small Parquet file per finished candidate, named by its
key (:func:`synth.sweep.plan.candidate_key`), each written atomically (temporary file and
rename, :func:`synth.deploy.writer.write_atomic`) and never replaced: a second result for
the same key (a task Dask ran again after a worker died) is dropped, so no row is ever
duplicated.  ``OUT.parquet`` is assembled from the parts of the plan's candidates, in plan
order, with a ``candidate`` index column, and written atomically too.
"""
from __future__ import annotations

import io
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..errors import OutputError, OutputExistsError, SynthError
from ..deploy.writer import check_output, write_atomic
from .task import ROW_KEYS

_STR = {"motor", "architecture", "feedforward", "structure", "status", "solver_status",
        "sampled_verdict", "message"}
#: the columns of a part (the rows of :func:`synth.sweep.task.run_candidate`)
PART_SCHEMA = pa.schema([(k, pa.string() if k in _STR else pa.bool_() if k == "passive"
                          else pa.float64()) for k in ROW_KEYS])
#: the columns of OUT.parquet: the candidate's index in the plan and its key, then a part's
SCHEMA = pa.schema([("candidate", pa.int64()), ("candidate_key", pa.string())]
                   + list(PART_SCHEMA))


def parts_dir(out: Path) -> Path:
    """``OUT.parquet.parts``: the finished candidates of the sweep writing ``out``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


class Store:
    def __init__(self, out: Path):
        self.out = Path(out)
        self.parts = parts_dir(self.out)

    def prepare(self, force: bool) -> None:
        """Refuse ``OUT`` before any work (exists without ``force``, a link, a directory, no
        writable parent) and create the parts directory."""
        if not self.out.parent.exists() and not self.out.parent.is_symlink():
            self.out.parent.mkdir(parents=True)
        check_output(self.out, force)
        if self.parts.is_symlink() or (self.parts.exists() and not self.parts.is_dir()):
            raise OutputError(f"{self.parts}: exists and is not a directory")
        self.parts.mkdir(exist_ok=True)

    def part(self, key: str) -> Path:
        return self.parts / f"{key}.parquet"

    def finished(self) -> set[str]:
        """Keys of the candidates whose part is on disk."""
        if not self.parts.is_dir():
            return set()
        return {p.name[:-len(".parquet")] for p in self.parts.iterdir()
                if p.name.endswith(".parquet") and not p.name.startswith(".") and p.is_file()}

    def write_part(self, key: str, rows: list[dict]) -> bool:
        """Store a finished candidate; False (nothing written) if its part exists already."""
        table = pa.Table.from_pylist(rows, schema=PART_SCHEMA)
        buf = io.BytesIO()
        pq.write_table(table, buf)
        try:
            write_atomic(self.part(key), buf.getvalue(), force=False)
        except OutputExistsError:
            return False
        return True

    def read_part(self, key: str) -> pa.Table:
        p = self.part(key)
        try:
            return pq.read_table(p, schema=PART_SCHEMA)
        except (OSError, pa.ArrowException) as e:
            raise SynthError(f"{p}: unreadable part ({' '.join(str(e).split())[:200]}); delete "
                             "it and rerun to compute that candidate again") from None

    def assemble(self, candidates, extra: dict | None = None, metadata: dict | None = None,
                 force: bool = False) -> pa.Table:
        """OUT from the parts of ``candidates`` (plan order) plus ``extra`` rows (key ->
        rows not stored as parts), written atomically; returns the table."""
        extra = extra or {}
        tables = []
        for i, c in enumerate(candidates):
            t = (pa.Table.from_pylist(extra[c["key"]], schema=PART_SCHEMA) if c["key"] in extra
                 else self.read_part(c["key"]))
            t = t.add_column(0, "candidate_key", pa.array([c["key"]] * t.num_rows, pa.string()))
            t = t.add_column(0, "candidate", pa.array([i] * t.num_rows, pa.int64()))
            tables.append(t)
        table = pa.concat_tables(tables) if tables else SCHEMA.empty_table()
        meta = {"synth": __version__, **(metadata or {})}
        table = table.replace_schema_metadata({k: str(v) for k, v in meta.items()})
        buf = io.BytesIO()
        pq.write_table(table, buf)
        write_atomic(self.out, buf.getvalue(), force=True if force else False)
        return table
