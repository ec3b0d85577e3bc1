#!/usr/bin/env python3
"""SALib's Sobol' analysis of the engine's own design and outputs (issue 24).

Usage: check_salib.py RUN_DIR DESIGN_CSV

RUN_DIR is a finished study with [sensitivity] method = "sobol" (one cell); DESIGN_CSV
is `rollsweep design export` of the same study. Checks that the exported design is the
one the jobs ran (same values, same order), then runs SALib's
`sobol.analyze(problem, Y, calc_second_order=False)` on jobs.parquet's outputs in job
order and compares its S1 and ST with sensitivity.parquet to 1e-9 (the same Saltelli
2010 / Jansen 1999 estimators). Exits 1 on any difference.
"""
import csv
import sys

import numpy as np
import pyarrow.parquet as pq
from SALib.analyze import sobol

run, design_csv = sys.argv[1], sys.argv[2]
jobs = pq.read_table(f"{run}/jobs.parquet").to_pydict()
sens = pq.read_table(f"{run}/sensitivity.parquet").to_pydict()
order = np.argsort(jobs["job"])

with open(design_csv, newline="") as f:
    rows = list(csv.reader(f))
header, values = rows[0], rows[1:]
assert len(values) == len(order), (len(values), len(order))
for c, name in enumerate(header):
    col = "seed" if name == "seed" else name.replace(".", "_")
    ran = np.asarray(jobs[col])[order]
    written = np.array([float(r[c]) if name != "seed" else int(r[c]) for r in values])
    assert np.array_equal(ran, written), f"design column {name} differs from the jobs"

groups = []
for p in sens["parameter"]:
    if p not in groups:
        groups.append(p)
problem = {"num_vars": len(groups), "names": groups, "bounds": [[0.0, 1.0]] * len(groups)}
worst, checked = 0.0, 0
for metric in sorted(set(sens["metric"])):
    y = np.asarray(jobs[metric], dtype=float)[order] if metric != "two_wheel_lift" else \
        np.asarray(jobs["two_wheel_lift"], dtype=float)[order]
    mine = {(p, i): v for p, m, i, v in zip(sens["parameter"], sens["metric"], sens["index"], sens["value"]) if m == metric}
    if any(v is None for v in mine.values()):
        print(f"{metric}: undefined in the engine (constant output), skipped")
        continue
    si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)
    for k, g in enumerate(groups):
        for index in ("S1", "ST"):
            d = abs(si[index][k] - mine[(g, index)])
            worst = max(worst, d)
            checked += 1
            if d > 1e-9:
                print(f"MISMATCH {metric} {g} {index}: SALib {si[index][k]!r} engine {mine[(g, index)]!r}")
                sys.exit(1)
print(f"SALib agrees on {checked} indices, largest difference {worst:.2e}")
if checked == 0:
    sys.exit(1)
