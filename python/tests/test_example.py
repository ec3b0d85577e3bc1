"""The notebook-style example runs a small Table 6 study and writes its PNG."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "table6.py"


def test_table6_example_writes_a_png(tmp_path: Path) -> None:
    png = tmp_path / "table6.png"
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), "--replicates", "3", "--out", str(tmp_path / "study"), "--png", str(png)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 10_000
    assert (tmp_path / "study" / "jobs.parquet").is_file()
