#!/usr/bin/env python3
"""Reads a finished rollsweep study folder with pyarrow and DuckDB and checks the
schema and row counts of jobs.parquet and cells.parquet against study.json.
Usage: check_parquet.py DIR   (exit 0 when every check passes)"""
import json
import sys
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

out = Path(sys.argv[1])
manifest = json.loads((out / "study.json").read_text())
rows = {o["file"]: o["rows"] for o in manifest["outputs"]}

jobs = pq.read_table(out / "jobs.parquet")
cells = pq.read_table(out / "cells.parquet")
assert jobs.num_rows == rows["jobs.parquet"] == manifest["jobs"], (jobs.num_rows, rows)
assert cells.num_rows == rows["cells.parquet"] == manifest["cells"], (cells.num_rows, rows)

expect_jobs = {
    "job": pa.uint64(), "cell": pa.uint64(), "cell_key": pa.string(), "replicate": pa.uint64(),
    "seed": pa.uint64(), "status": pa.string(), "reason": pa.string(), "two_wheel_lift": pa.bool_(),
    "peak_rcf1n": pa.float64(), "t_peak_rcf1n_s": pa.float64(), "peak_rcf3": pa.float64(),
    "min_fz4_n": pa.float64(), "max_fy4_n": pa.float64(), "t_two_wheel_lift_s": pa.float64(),
}
for name, typ in expect_jobs.items():
    assert jobs.schema.field(name).type == typ, (name, jobs.schema.field(name).type)
expect_cells = {
    "cell": pa.uint64(), "n_ok": pa.uint64(), "p_two_wheel_lift": pa.float64(),
    "peak_rcf1n_mean": pa.float64(), "peak_rcf1n_p05": pa.float64(), "peak_rcf1n_ci95_hi": pa.float64(),
    "peak_rcf1n_rel_change_pct": pa.float64(), "min_fz4_n_p50": pa.float64(),
}
for name, typ in expect_cells.items():
    assert cells.schema.field(name).type == typ, (name, cells.schema.field(name).type)

# Jobs are in job order, cell-major; every cell's ok count matches its jobs.
j = jobs.to_pydict()
assert j["job"] == list(range(jobs.num_rows))
assert j["cell"] == sorted(j["cell"])
c = cells.to_pydict()
for cell, n_ok in zip(c["cell"], c["n_ok"]):
    ok = sum(1 for k, s in zip(j["cell"], j["status"]) if k == cell and s in ("ok", "stopped_at_lift_off"))
    assert ok == n_ok, (cell, ok, n_ok)

# DuckDB reads the same files and agrees on a mean.
con = duckdb.connect()
n, = con.execute(f"select count(*) from read_parquet('{out / 'jobs.parquet'}')").fetchone()
assert n == jobs.num_rows
mean, = con.execute(
    f"select avg(peak_rcf1n) from read_parquet('{out / 'jobs.parquet'}') where cell = 1 and status = 'ok'"
).fetchone()
assert abs(mean - c["peak_rcf1n_mean"][1]) < 1e-12 * max(1.0, abs(mean)), (mean, c["peak_rcf1n_mean"][1])
print(f"pyarrow {pa.__version__} and duckdb {duckdb.__version__}: {jobs.num_rows} jobs x {jobs.num_columns} columns, "
      f"{cells.num_rows} cells x {cells.num_columns} columns: schema, counts and aggregates OK")
