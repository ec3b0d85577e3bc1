"""Bad input raises InputError carrying the CLI's exit-2 message."""

from __future__ import annotations

from pathlib import Path

import pytest

import rollsweep
from conftest import run_cli


def cli_error(cli: Path, *args: str) -> str:
    out = run_cli(cli, *args)
    assert out.returncode == 2, out
    # The whole of stderr: `error: ` and the message (several lines for some), one newline.
    assert out.stderr.startswith("error: ") and out.stderr.endswith("\n"), out.stderr
    return out.stderr[len("error: ") : -1]


def test_a_bad_study_file_has_the_cli_message(cli: Path, tmp_path: Path) -> None:
    study = tmp_path / "bad.toml"
    study.write_text('name = "bad"\nreplicates = 3\n[base]\nspeed_kmh = -5.0\n')
    with pytest.raises(rollsweep.InputError) as e:
        rollsweep.run(study, tmp_path / "out", progress=False)
    assert str(e.value) == cli_error(cli, "run", str(study), "--out", str(tmp_path / "cli"))
    assert "speed_kmh" in str(e.value) and "-5" in str(e.value)
    with pytest.raises(rollsweep.InputError) as e:
        rollsweep.plan(study)
    assert str(e.value) == cli_error(cli, "plan", str(study))


def test_an_unknown_key_in_a_study_names_file_and_key(cli: Path, tmp_path: Path) -> None:
    study = tmp_path / "typo.toml"
    study.write_text('name = "typo"\nreplicats = 3\n')
    with pytest.raises(rollsweep.InputError) as e:
        rollsweep.plan(study)
    assert str(e.value) == cli_error(cli, "plan", str(study))
    assert str(study) in str(e.value) and "replicats" in str(e.value)


def test_a_bad_override_names_the_function_key_and_value() -> None:
    with pytest.raises(rollsweep.InputError, match=r'^simulate\(\): tyre = "Z": unknown; known: A, A-table2, B, B-table2$'):
        rollsweep.simulate(tyre="Z")
    with pytest.raises(rollsweep.InputError, match="no_such_key"):
        rollsweep.simulate(no_such_key=1)
    with pytest.raises(rollsweep.InputError, match=r"run\(\): threads = 0: must be >= 1"):
        rollsweep.run("x.toml", "out", threads=0)


def test_a_missing_case_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(rollsweep.RollsweepError, match="missing.toml"):
        rollsweep.simulate(tmp_path / "missing.toml")


def test_a_folder_that_is_not_a_study_is_refused(tmp_path: Path) -> None:
    with pytest.raises(rollsweep.InputError, match="not a rollsweep output folder"):
        rollsweep.open(tmp_path)


def test_an_existing_folder_needs_resume(tmp_path: Path, table6: Path) -> None:
    rollsweep.run(table6, tmp_path / "out", replicates=2, progress=False)
    with pytest.raises(rollsweep.InputError, match="add --resume"):
        rollsweep.run(table6, tmp_path / "out", replicates=2, progress=False)
    assert rollsweep.run(table6, tmp_path / "out", replicates=2, resume=True, progress=False).stats == {
        "chunks_run": 0, "chunks_reused": 0, "chunks_damaged": [], "jobs_run": 0, "jobs_failed": 0, "jobs_diverged": 0,
    }
