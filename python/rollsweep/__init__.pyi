"""Type stubs of the rollsweep package (the docstrings are in __init__.py)."""

import os
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, Optional, Union, overload

import pyarrow

__version__: str

PathLike = Union[str, os.PathLike[str]]
Case = Union[Mapping[str, Any], PathLike, None]

class RollsweepError(Exception):
    """rollsweep could not do its work (I/O, a damaged results file)."""

class InputError(RollsweepError):
    """Bad input: the message names the file or function, the key and the value."""

@overload
def simulate(case: Case = None, *, trace: Literal[False] = False, **overrides: Any) -> dict[str, Any]: ...
@overload
def simulate(
    case: Case = None, *, trace: Literal[True], **overrides: Any
) -> tuple[dict[str, Any], pyarrow.Table]: ...
def road(
    spec: Mapping[str, Any],
    speed_kmh: float = 54.0,
    duration_s: float = 10.0,
    seed: int = 0,
    *,
    sample_dt: Optional[float] = None,
    **overrides: Any,
) -> pyarrow.Table: ...
def modal(case: Case = None, *, with_gravity: bool = False, **overrides: Any) -> dict[str, Any]: ...
def freq_response(
    case: Case = None,
    *,
    road_phase_difference_deg: float = 180.0,
    f_min: float = 0.2,
    f_max: float = 20.0,
    points: int = 400,
    **overrides: Any,
) -> dict[str, Any]: ...
def plan(study: PathLike, *, replicates: Optional[int] = None, threads: Optional[int] = None) -> dict[str, Any]: ...

class Study:
    path: Path
    stats: Optional[dict[str, int]]
    def __init__(self, out: PathLike, stats: Optional[dict[str, int]] = None) -> None: ...
    def jobs(self) -> pyarrow.Table: ...
    def cells(self) -> pyarrow.Table: ...
    @property
    def manifest(self) -> dict[str, Any]: ...
    def report(self) -> str: ...

def run(
    study: PathLike,
    out: PathLike,
    threads: Optional[int] = None,
    replicates: Optional[int] = None,
    resume: bool = False,
    progress: Union[bool, Callable[[int, int], Any]] = True,
) -> Study: ...
def open(out: PathLike) -> Study: ...
