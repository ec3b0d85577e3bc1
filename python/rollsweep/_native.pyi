"""The native module (crates/py): rollsweep/__init__.py wraps it; use that."""

from typing import Any, Callable, Optional

import pyarrow

__version__: str

class RollsweepError(Exception): ...
class InputError(RollsweepError): ...

def simulate(
    case_file: Optional[str] = None,
    case_json: Optional[str] = None,
    overrides: list[tuple[str, str]] = ...,
    trace: bool = False,
) -> tuple[str, Optional[pyarrow.Table]]: ...
def road(overrides: list[tuple[str, str]], sample_dt: Optional[float] = None) -> pyarrow.Table: ...
def modal(
    case_file: Optional[str] = None,
    case_json: Optional[str] = None,
    overrides: list[tuple[str, str]] = ...,
    with_gravity: bool = False,
) -> str: ...
def freq_response(
    case_file: Optional[str] = None,
    case_json: Optional[str] = None,
    overrides: list[tuple[str, str]] = ...,
    road_phase_difference_deg: float = 180.0,
    f_min: float = 0.2,
    f_max: float = 20.0,
    points: int = 400,
) -> str: ...
def plan(study: str, replicates: Optional[int] = None, threads: Optional[int] = None) -> str: ...
def run(
    study: str,
    out: str,
    threads: Optional[int] = None,
    replicates: Optional[int] = None,
    resume: bool = False,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> tuple[str, bool]: ...
def open(dir: str) -> None: ...
def table(dir: str, which: str) -> pyarrow.Table: ...
def manifest(dir: str) -> str: ...
def report(dir: str) -> str: ...
