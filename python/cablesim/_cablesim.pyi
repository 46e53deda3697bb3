"""Type stubs of the extension module `cablesim._cablesim` (wrapped by `cablesim`)."""

from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str
SERIES: List[str]

class SceneError(ValueError):
    """A scene that does not load or build; `.key` is the key path when one key is to blame,
    else None."""

    key: Optional[str]

class RunError(RuntimeError):
    """A step or a run that failed."""

class _Scene:
    @property
    def name(self) -> str: ...
    @property
    def toml(self) -> str: ...
    @property
    def json(self) -> str: ...

class Checkpoint:
    """A copy of a stepper's whole state."""

    @property
    def step(self) -> int: ...
    @property
    def time(self) -> float: ...

class _Stepper:
    def __new__(cls, scene: _Scene, drive: List[str] = ...) -> "_Stepper": ...
    def set_end_position(self, side: str, x: float, y: float, t: Optional[float] = None) -> None:
        """Where a driven end is at time t (default: the end of the next step)."""
    def step(self) -> Dict[str, Any]:
        """One step; its figures (step, time, dt, lambda_min, lambda_max, E_T, kinetic,
        elastic, D, W_p, W_b, budget_error, inner_iterations, final_residual, loops,
        error_estimate)."""
    def steps(self, n: int) -> Optional[Dict[str, Any]]:
        """n steps; the last one's figures (None for n = 0)."""
    def step_to(self, t: float) -> int:
        """Steps until the time reaches t; the steps taken."""
    @property
    def step_count(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def cells(self) -> int: ...
    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """(N + 1, 2), a copy."""
    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """(N + 1, 2), a copy."""
    @property
    def stretch(self) -> npt.NDArray[np.float64]:
        """(N,), a copy."""
    @property
    def loops(self) -> int: ...
    def reference_positions(self) -> Optional[npt.NDArray[np.float64]]:
        """The scene's exact solution at the nodes now, (N + 1, 2); None without one."""
    def energy(self) -> Dict[str, float]: ...
    def checkpoint(self) -> Checkpoint: ...
    def restore(self, cp: Checkpoint) -> None: ...

def load_scene(which: str, sets: List[str] = ...) -> _Scene: ...
def run(
    scene: _Scene,
    out: Optional[str] = None,
    name: Optional[str] = None,
    mcap: bool = True,
    log_every: Optional[int] = None,
    progress: Optional[Callable[[int, float, int], Any]] = None,
    progress_every: int = 1000,
) -> Dict[str, Any]: ...
def read_archive(path: Union[str, Path]) -> Dict[str, Any]: ...
