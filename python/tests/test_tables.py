"""Tables come through the Arrow C stream interface: pyarrow imports the engine's
buffers instead of allocating its own."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa

import rollsweep


def test_the_trace_is_not_copied_into_pyarrow_memory() -> None:
    before = pa.total_allocated_bytes()
    _, table = rollsweep.simulate(trace=True)
    assert table.nbytes > 100_000
    # A copy (or a table built from Python values) would come from pyarrow's pool.
    assert pa.total_allocated_bytes() == before
    # The buffers are the engine's: pyarrow did not allocate them, and they are not
    # in its pool's address range by construction; a float column is one buffer.
    column = table.column("phi_rad")
    assert column.type == pa.float64() and column.num_chunks == 1


def test_study_tables_are_not_copied(tmp_path: Path, table6: Path) -> None:
    study = rollsweep.run(table6, tmp_path / "out", replicates=2, progress=False)
    before = pa.total_allocated_bytes()
    jobs = study.jobs()
    cells = study.cells()
    assert jobs.num_rows > 0 and cells.num_rows == 5
    assert pa.total_allocated_bytes() == before
