"""A study run from Python writes the folder `rollsweep run` writes, byte for byte
(every file: jobs.parquet, cells.parquet, study.json, the lock and the kept traces)."""

from __future__ import annotations

from pathlib import Path

import rollsweep
from conftest import files, run_cli


def test_python_and_cli_write_identical_folders(cli: Path, tmp_path: Path, table6: Path) -> None:
    rollsweep.run(table6, tmp_path / "py", replicates=3, threads=2, progress=False)
    out = run_cli(cli, "run", str(table6), "--out", str(tmp_path / "cli"), "--replicates", "3", "--threads", "1", "--quiet")
    assert out.returncode == 0, out.stderr
    py, cli_files = files(tmp_path / "py"), files(tmp_path / "cli")
    assert sorted(py) == sorted(cli_files)
    assert {"jobs.parquet", "cells.parquet", "study.json"} <= set(py)
    assert any(name.startswith("traces") for name in py)
    for name in py:
        assert py[name] == cli_files[name], name
