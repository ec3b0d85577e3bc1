"""rollsweep from Python: the vehicle-rollover batch-study engine (Li et al., VSD 51(8),
2013) as a native module.

Every function calls the same Rust library functions as the ``rollsweep`` binary, so
the figures are the ones ``rollsweep simulate --json`` prints and a study run from
Python writes the same bytes as ``rollsweep run``. Tables are ``pyarrow.Table``s
handed over through the Arrow C stream interface (no copy); ``.to_pandas()`` or
``polars.from_arrow()`` take them from there.

Bad input raises :class:`InputError` with the message the CLI prints before exiting
with code 2 (it names the file or function, the key and the value); other failures
(I/O, a damaged results file) raise :class:`RollsweepError`, its base class.

Scenario keys are those of the scenario TOML (``rollsweep simulate --set``): case keys at
the top level (``speed_kmh``, ``tyre``, ``dt_s``, ``duration_s``, ``contact`` ...), dotted
paths below (``manoeuvre.direction``, ``vehicle.cg_height_m``, ``road.class``), a whole
table as a dict (``road={"kind": "iso", "class": "D"}``) and ``seed``. Pass dotted keys as
``**{"vehicle.cg_height_m": 0.55}``.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Union

from . import _native
from ._native import InputError, RollsweepError

__all__ = [
    "InputError",
    "RollsweepError",
    "Study",
    "freq_response",
    "modal",
    "open",
    "plan",
    "road",
    "run",
    "simulate",
]
__version__ = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]


def _overrides(overrides: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Keyword overrides as (dotted key, JSON value) pairs, in the order given."""
    return [(key, json.dumps(value)) for key, value in overrides.items()]


def _case(case: Union[Mapping[str, Any], PathLike, None]) -> tuple[Optional[str], Optional[str]]:
    """A case as (file, JSON text): a path names a scenario TOML file, a dict is one."""
    if case is None:
        return None, None
    if isinstance(case, Mapping):
        return None, json.dumps(dict(case))
    return os.fspath(case), None


def simulate(
    case: Union[Mapping[str, Any], PathLike, None] = None,
    *,
    trace: bool = False,
    **overrides: Any,
) -> Any:
    """Simulate one scenario and return its rollover figures.

    ``case`` is a scenario: ``None`` for the paper's reference case, a dict with the keys
    of a scenario TOML file, or the path of such a file (``simulate --case FILE``).
    ``overrides`` set scenario keys on top of it, in order (``--set KEY=VALUE``).

    Returns the object ``rollsweep simulate --json`` prints, as a dict (peaks, lift-off
    times, status, and the resolved inputs). With ``trace=True`` returns
    ``(figures, table)``: the time history, one row per step, the columns of
    ``simulate --trace`` (``t_s``, ``phi_rad``, ``fz1_n`` ... ``rcf3``) as a
    ``pyarrow.Table``.
    """
    case_file, case_json = _case(case)
    text, table = _native.simulate(case_file, case_json, _overrides(overrides), trace)
    figures = json.loads(text)
    return (figures, table) if trace else figures


def road(
    spec: Mapping[str, Any],
    speed_kmh: float = 54.0,
    duration_s: float = 10.0,
    seed: int = 0,
    *,
    sample_dt: Optional[float] = None,
    **overrides: Any,
) -> Any:
    """A road profile as ``rollsweep road --out`` writes it: a ``pyarrow.Table`` of
    ``t_s`` and the four tracks' heights (``zg1_m`` .. ``zg4_m``).

    ``spec`` is a scenario's ``[road]`` table, e.g. ``{"kind": "iso", "class": "C",
    "coherence": "coh3"}`` or ``{"kind": "periodic", "amplitude_m": 0.02,
    "wavelength_m": 13.0}``. The profile is sampled every ``sample_dt`` seconds (default:
    the scenario's integration step on that road); ``overrides`` set other scenario keys
    (the wheelbase through ``vehicle.*``).
    """
    pairs = [
        ("road", json.dumps(dict(spec))),
        ("speed_kmh", json.dumps(speed_kmh)),
        ("duration_s", json.dumps(duration_s)),
        ("seed", json.dumps(seed)),
    ] + _overrides(overrides)
    return _native.road(pairs, sample_dt)


def modal(
    case: Union[Mapping[str, Any], PathLike, None] = None,
    *,
    with_gravity: bool = False,
    **overrides: Any,
) -> dict[str, Any]:
    """Undamped natural frequencies of the 7-DOF ride/roll model (16) and each mode's
    kinetic-energy share per DOF: the object of ``rollsweep modal --json``,
    ``{"modes": [{"frequency_hz": ..., "energy_pct": {"phi": ..., ...}}, ...]}``.

    ``case`` and ``overrides`` as for :func:`simulate` (only the vehicle counts);
    ``with_gravity`` counts ms g d as a negative roll stiffness.
    """
    case_file, case_json = _case(case)
    return json.loads(_native.modal(case_file, case_json, _overrides(overrides), with_gravity))


def freq_response(
    case: Union[Mapping[str, Any], PathLike, None] = None,
    *,
    road_phase_difference_deg: float = 180.0,
    f_min: float = 0.2,
    f_max: float = 20.0,
    points: int = 400,
    **overrides: Any,
) -> dict[str, Any]:
    """Frequency responses of roll and wheel bounce to lateral acceleration and to the
    road (``points`` log-spaced frequencies in [f_min, f_max] Hz, resonances named): the
    object of ``rollsweep freq-response --json``, ``{"responses": [...]}``.
    """
    case_file, case_json = _case(case)
    text = _native.freq_response(
        case_file,
        case_json,
        _overrides(overrides),
        road_phase_difference_deg,
        f_min,
        f_max,
        points,
    )
    return json.loads(text)


def plan(
    study: PathLike,
    *,
    replicates: Optional[int] = None,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """Validate a study file and expand it: the object of ``rollsweep plan --json``
    (``plan``: name, id, cells, jobs, chunks, axes ...; ``seconds_per_job``, timed on a
    few jobs; ``threads``; ``estimated_seconds``)."""
    return json.loads(_native.plan(os.fspath(study), replicates, threads))


class Study:
    """A finished study folder (``jobs.parquet``, ``cells.parquet``, ``study.json``)."""

    def __init__(self, out: PathLike, stats: Optional[dict[str, int]] = None) -> None:
        _native.open(os.fspath(out))
        self.path = Path(out)
        #: What the run that returned it did (``chunks_run``, ``chunks_reused``,
        #: ``jobs_run``, ``jobs_failed``, ``jobs_diverged``); None from :func:`open`.
        self.stats = stats

    def jobs(self) -> Any:
        """``jobs.parquet``: one row per job (cell keys, seed, status, every figure), as a
        ``pyarrow.Table``."""
        return _native.table(os.fspath(self.path), "jobs")

    def cells(self) -> Any:
        """``cells.parquet``: per-cell statistics of every figure, as a ``pyarrow.Table``."""
        return _native.table(os.fspath(self.path), "cells")

    @property
    def manifest(self) -> dict[str, Any]:
        """``study.json``: counts (``jobs_failed``, ``jobs_diverged`` ...), the content
        hash and the study as run."""
        return json.loads(_native.manifest(os.fspath(self.path)))

    def report(self) -> str:
        """Write ``report.md`` and ``plots/*.svg`` into the folder (``rollsweep report``)
        and return the Markdown."""
        return _native.report(os.fspath(self.path))

    def __repr__(self) -> str:
        return f"Study({str(self.path)!r})"


def _print_progress(done: int, total: int) -> None:
    if total == 0:  # not started yet
        return
    pct = 100.0 * done / total if total else 100.0
    end = "\n" if done >= total else ""
    sys.stderr.write(f"\r{done}/{total} jobs ({pct:.1f} %)" + end)
    sys.stderr.flush()


def run(
    study: PathLike,
    out: PathLike,
    threads: Optional[int] = None,
    replicates: Optional[int] = None,
    resume: bool = False,
    progress: Union[bool, Callable[[int, int], Any]] = True,
) -> Study:
    """Run a study file into the folder ``out`` (``rollsweep run STUDY --out OUT``) and
    return the finished :class:`Study`.

    ``threads`` worker threads (default: all cores); ``replicates`` overrides the file's
    count; ``resume=True`` continues an interrupted run in ``out`` from its last complete
    chunk. ``progress``: True prints ``done/total jobs`` to stderr, False nothing, a
    callable is called as ``progress(done, total)`` from the calling thread whenever the
    count moved (first with ``total == 0``, before the run is planned).

    The GIL is released while the jobs run. Ctrl-C (a notebook's interrupt) stops the
    run within a job's time and raises ``KeyboardInterrupt``; the chunks written are
    kept, and ``run(..., resume=True)`` continues. Failed jobs do not raise: they are
    rows with ``status == "failed"``, counted in ``Study.manifest["jobs_failed"]``.
    """
    callback: Optional[Callable[[int, int], Any]]
    if progress is True:
        callback = _print_progress
    elif progress is False or progress is None:
        callback = None
    else:
        callback = progress
    stats, _ = _native.run(os.fspath(study), os.fspath(out), threads, replicates, resume, callback)
    return Study(out, json.loads(stats))


def open(out: PathLike) -> Study:  # noqa: A001 - the API's name
    """Open a finished study folder (raises :class:`InputError` if ``out`` is not one)."""
    return Study(out)
