"""Ctrl-C during a run: KeyboardInterrupt, a folder that resumes, and after the resume
the bytes of an uninterrupted run."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

import rollsweep
from conftest import files


def test_sigint_stops_the_run_and_resume_finishes_it(tmp_path: Path, slow_study: Path) -> None:
    out = tmp_path / "interrupted"
    calls: list[tuple[int, int]] = []
    sent: list[bool] = []

    def ctrl_c(done: int, total: int) -> None:
        # What a terminal's Ctrl-C does: SIGINT to the process, handled by Python; sent
        # once the first chunk (2 jobs) is written, with 38 jobs of 60 s still to run.
        calls.append((done, total))
        if done >= 2 and not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        rollsweep.run(slow_study, out, threads=1, progress=ctrl_c)
    # Stopped early: no final outputs, the lock and the complete chunks kept.
    assert not (out / "jobs.parquet").exists()
    assert (out / "study.lock.json").is_file()
    chunks = sorted((out / "chunks").glob("*.parquet"))  # each has a record chunk-K.json
    n_chunks = 20  # 40 jobs, 2 per chunk
    assert 1 <= len(chunks) < n_chunks
    with pytest.raises(rollsweep.InputError, match="not finished"):
        rollsweep.open(out)

    resumed = rollsweep.run(slow_study, out, threads=2, resume=True, progress=False)
    assert resumed.stats is not None
    assert resumed.stats["chunks_reused"] == len(chunks)
    assert resumed.stats["chunks_run"] == n_chunks - len(chunks)

    whole = tmp_path / "whole"
    rollsweep.run(slow_study, whole, threads=2, progress=False)
    assert files(out) == files(whole)
