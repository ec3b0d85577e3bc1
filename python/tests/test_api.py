"""The API against the CLI: the same figures, tables and messages."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import rollsweep
from conftest import run_cli


def test_simulate_gives_the_figures_of_simulate_json(cli: Path) -> None:
    figures = rollsweep.simulate(tyre="B", **{"manoeuvre.direction": "right"})
    out = run_cli(cli, "simulate", "--json", "--tyre", "B", "--direction", "right")
    assert out.returncode == 0, out.stderr
    assert figures == json.loads(out.stdout)
    assert figures["tyre"] == "B" and figures["status"] == "ok"


def test_a_case_dict_is_a_scenario_file(cli: Path, tmp_path: Path) -> None:
    case = {"speed_kmh": 72.0, "seed": 7, "road": {"kind": "iso", "class": "D"}}
    f = tmp_path / "case.toml"
    f.write_text('speed_kmh = 72.0\nseed = 7\n[road]\nkind = "iso"\nclass = "D"\n')
    from_dict = rollsweep.simulate(case, duration_s=4.0)
    assert from_dict == rollsweep.simulate(f, duration_s=4.0)
    out = run_cli(cli, "simulate", "--json", "--case", str(f), "--duration", "4")
    assert from_dict == json.loads(out.stdout)


def test_trace_is_the_table_simulate_trace_writes(cli: Path, tmp_path: Path) -> None:
    figures, table = rollsweep.simulate(trace=True, duration_s=3.0)
    assert isinstance(table, pa.Table)
    assert table.num_rows > 100 and "rcf1n" in table.column_names
    written = tmp_path / "run.parquet"
    out = run_cli(cli, "simulate", "--duration", "3", "--trace", str(written))
    assert out.returncode == 0, out.stderr
    assert table.equals(pq.read_table(written))
    assert max(table.column("rcf1n").to_pylist()) == pytest.approx(figures["peak_rcf1n"], abs=0.05)


def test_road_is_the_profile_road_out_writes(cli: Path, tmp_path: Path) -> None:
    table = rollsweep.road({"kind": "iso", "class": "C"}, speed_kmh=72.0, duration_s=5.0, seed=7)
    written = tmp_path / "road.parquet"
    out = run_cli(
        cli, "road", "--road", "iso", "--class", "C", "--speed-kmh", "72", "--duration", "5",
        "--seed", "7", "--out", str(written),
    )
    assert out.returncode == 0, out.stderr
    assert table.equals(pq.read_table(written))
    assert table.column_names[0] == "t_s"


def test_modal_and_freq_response_are_their_json(cli: Path) -> None:
    assert rollsweep.modal() == json.loads(run_cli(cli, "modal", "--json").stdout)
    assert rollsweep.modal(with_gravity=True) == json.loads(
        run_cli(cli, "modal", "--json", "--with-gravity").stdout
    )
    got = rollsweep.freq_response(points=40, **{"vehicle.cg_height_m": 0.6})
    want = run_cli(cli, "freq-response", "--json", "--points", "40", "--set", "vehicle.cg_height_m=0.6")
    assert got == json.loads(want.stdout)
    assert len(got["responses"]) == 4


def test_plan_gives_the_plan_of_plan_json(cli: Path, table6: Path) -> None:
    got = rollsweep.plan(table6, replicates=3)
    want = json.loads(run_cli(cli, "plan", str(table6), "--replicates", "3", "--json").stdout)
    assert got["plan"] == want["plan"]
    assert got["plan"]["cells"] == 5 and got["estimated_seconds"] > 0


def test_study_tables_and_report(tmp_path: Path, table6: Path) -> None:
    study = rollsweep.run(table6, tmp_path / "out", replicates=3, progress=False)
    assert study.stats is not None and study.stats["jobs_run"] == study.manifest["jobs"]
    jobs, cells = study.jobs(), study.cells()
    assert isinstance(jobs, pa.Table) and isinstance(cells, pa.Table)
    assert jobs.equals(pq.read_table(tmp_path / "out" / "jobs.parquet"))
    assert cells.equals(pq.read_table(tmp_path / "out" / "cells.parquet"))
    assert jobs.num_rows == study.manifest["jobs"]
    md = study.report()
    assert md.startswith("#") and (tmp_path / "out" / "report.md").read_text().strip() == md.strip()
    again = rollsweep.open(tmp_path / "out")
    assert again.jobs().equals(jobs) and again.stats is None


def test_progress_callback_sees_every_job(tmp_path: Path, table6: Path) -> None:
    seen: list[tuple[int, int]] = []
    study = rollsweep.run(table6, tmp_path / "out", replicates=2, progress=lambda d, t: seen.append((d, t)))
    total = study.manifest["jobs"]
    assert seen[-1] == (total, total)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
