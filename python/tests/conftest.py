"""Shared fixtures: the repository, the CLI binary the outputs are compared with, and
small study files."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `rollsweep` binary: $ROLLSWEEP_BIN, else target/release, else a debug build
    made now with cargo (the same library crates the module was built from)."""
    given = os.environ.get("ROLLSWEEP_BIN")
    if given:
        return Path(given)
    release = _target_dir() / "release" / "rollsweep"
    if release.is_file():
        return release
    subprocess.run(["cargo", "build", "-p", "rollsweep"], cwd=ROOT, check=True)
    return _target_dir() / "debug" / "rollsweep"


def run_cli(cli: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(cli), *args], capture_output=True, text=True, cwd=ROOT)


@pytest.fixture()
def table6(tmp_path: Path) -> Path:
    """The paper's Table 6 study (5 rows, traces of replicate 0 kept), in a temporary
    folder; callers pass a small `replicates`."""
    p = tmp_path / "table6.toml"
    p.write_text((ROOT / "studies" / "paper" / "table6.toml").read_text())
    return p


@pytest.fixture()
def slow_study(tmp_path: Path) -> Path:
    """Many small chunks of long runs (40 jobs of 60 s simulated, 2 per chunk): a run
    lasts well over the 50 ms the module waits before it first looks at signals."""
    p = tmp_path / "slow.toml"
    p.write_text(
        'name = "slow"\nseed = 7\nreplicates = 40\nchunk_size = 2\n'
        '[base]\nduration_s = 60.0\n[base.road]\nkind = "iso"\nclass = "C"\n'
    )
    return p


def files(dir: Path) -> dict[str, bytes]:
    """Every file under `dir` by relative path, with its bytes."""
    return {
        str(p.relative_to(dir)): p.read_bytes() for p in sorted(dir.rglob("*")) if p.is_file()
    }
