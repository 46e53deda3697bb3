"""cablesim from Python: load a scene, run it, step a cable from your own loop, read a run's
archive back.

    import cablesim
    scene = cablesim.load_scene("pressure-impact", set={"cable.mu": 1e-3, "numerics.steps": 4000})
    result = cablesim.run(scene, out="recordings")       # summary, series, shapes, loops, files
    stepper = cablesim.Stepper(scene)                     # or step it yourself
    stepper.step_to(0.5); x = stepper.positions           # (N + 1, 2) numpy array, a copy
    cp = stepper.checkpoint(); ...; stepper.restore(cp)   # continues bit for bit
    again = cablesim.read_archive("recordings/pressure-impact-....mcap")

Arrays are copies: the solver's buffers change at every step.  Errors: a scene that does not
load raises `SceneError` (a `ValueError`) whose message, as the command line's, names the key
path (also in `.key`); a failed step raises `RunError`.  The book's Python chapter
(docs/python.md) has the whole API and an example.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _cablesim
from ._cablesim import Checkpoint, RunError, SceneError

__all__ = [
    "Checkpoint",
    "default_name",
    "RunError",
    "RunResult",
    "Scene",
    "SceneError",
    "Stepper",
    "load_scene",
    "read_archive",
    "run",
]
__version__ = _cablesim.__version__

#: The per-step series of a result, besides `step`.
SERIES = tuple(_cablesim.SERIES)


def _error(message: str, key: Optional[str] = None) -> SceneError:
    e = SceneError(message)
    e.key = key
    return e


def _toml_value(v: Any, key: str) -> str:
    """A Python value (numpy scalars and arrays included) as the TOML value of a
    `--set KEY=VALUE` override."""
    if isinstance(v, (np.generic, np.ndarray)):
        v = v.tolist()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise _error(f"{key} = {v!r}: not a finite number", key)
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    raise _error(f"{key} = {v!r}: only numbers, strings, booleans and lists of them can be set", key)


class Scene:
    """A resolved scene: every default filled in, every override applied, checked.

    Keys read as the scene file writes them: ``scene["cable.mu"]``,
    ``scene["loads.pressure.0.magnitude"]``.  ``scene.toml`` is a scene file that reproduces
    it; ``scene.with_set({...})`` is a new scene with more overrides.
    """

    def __init__(self, inner: "_cablesim._Scene", which: str, sets: List[str]):
        self._inner = inner
        self._which = which
        self._sets = list(sets)
        self._dict = json.loads(inner.json)

    @property
    def name(self) -> str:
        return self._inner.name

    @property
    def toml(self) -> str:
        return self._inner.toml

    def to_dict(self) -> Dict[str, Any]:
        """The resolved scene as nested dicts and lists (a copy)."""
        return json.loads(self._inner.json)

    def __getitem__(self, key: str) -> Any:
        node: Any = self._dict
        for part in key.split("."):
            if isinstance(node, list) and part.isdigit() and int(part) < len(node):
                node = node[int(part)]
            elif isinstance(node, dict) and part in node:
                node = node[part]
            else:
                raise KeyError(f"{key}: the scene has no key {part!r} there")
        return node

    def with_set(self, set: Mapping[str, Any]) -> "Scene":
        """The same scene file with more overrides (applied after the earlier ones)."""
        return load_scene(self._which, set=dict(_pairs(self._sets), **set))

    def __repr__(self) -> str:
        return f"<cablesim.Scene {self.name!r}: {self['cable.cells']} cells, dt = {self['numerics.dt']}>"


def _pairs(sets: List[str]):
    for s in sets:
        k, _, v = s.partition("=")
        yield k, _RawToml(v)


class _RawToml(str):
    """An override already in TOML form (carried over by `Scene.with_set`)."""


def load_scene(path_or_name: str, set: Optional[Mapping[str, Any]] = None) -> Scene:
    """A built-in scene by name (``cablesim scenes`` lists them) or a scene file, with
    overrides as ``{"key.path": value}`` (the command line's ``--set``).

    Raises `SceneError` naming the key path for a bad key or value, as the command line does.
    """
    sets = []
    for k, v in (set or {}).items():
        sets.append(f"{k}={v if isinstance(v, _RawToml) else _toml_value(v, k)}")
    return Scene(_cablesim.load_scene(str(path_or_name), sets), str(path_or_name), sets)


@dataclass
class RunResult:
    """A run's figures (from `run` or `read_archive`).

    * ``summary``: the run's summary (for `run`, the command line's ``summary.json``; for
      `read_archive`, the archive's name, status, message, steps, time and config);
    * ``series``: one numpy array per quantity (``step`` and `SERIES`), one row per step
      taken (the initial level is ``shapes[0]``);
    * ``shape_steps``, ``shape_times``, ``shapes``: the logged shapes, ``shapes`` of shape
      (shapes, N + 1, 2);
    * ``loop_events``: every loop forming or closing, as dicts;
    * ``files``: the paths written (or read);
    * ``recovery``: for a cut archive, where it ends and what was read (else None).
    """

    summary: Dict[str, Any]
    series: Dict[str, np.ndarray]
    shape_steps: np.ndarray
    shape_times: np.ndarray
    shapes: np.ndarray
    loop_events: List[Dict[str, Any]]
    files: Dict[str, str]
    recovery: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        return self.summary["status"]

    def loops_frame(self):
        """The loop events as a pandas DataFrame, else a polars one; the list when neither is
        installed."""
        try:
            import pandas as pd

            return pd.DataFrame(self.loop_events)
        except ImportError:
            pass
        try:
            import polars as pl

            return pl.DataFrame(self.loop_events)
        except ImportError:
            return self.loop_events


def _result(d: Dict[str, Any]) -> RunResult:
    return RunResult(
        summary=json.loads(d["summary"]),
        series=dict(d["series"]),
        shape_steps=d["shape_steps"],
        shape_times=d["shape_times"],
        shapes=d["shapes"],
        loop_events=json.loads(d["loop_events"]),
        files=dict(d["files"]),
        recovery=d.get("recovery"),
    )


def _progress_callback(progress: Union[bool, Callable[[int, float, int], Any], None]):
    if progress is None or progress is False:
        return None, None
    if callable(progress):
        return progress, None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        last = [-1]

        def report(step: int, t: float, steps: int) -> None:
            pct = int(100 * step / max(steps, 1))
            if pct // 10 != last[0]:
                last[0] = pct // 10
                print(f"step {step} of {steps} (t = {t:.4f})", flush=True)

        return report, None
    bar = tqdm(unit="step")

    def update(step: int, t: float, steps: int) -> None:
        bar.total = steps
        bar.n = step
        bar.set_postfix(t=f"{t:.4f}")
        bar.refresh()

    return update, bar


def default_name(scene: Scene) -> str:
    """The file stem `cablesim run` gives this scene: its name for a built-in scene as
    shipped, else the name and the first 8 hex digits of the SHA-256 of its resolved JSON (so
    runs that differ in anything never share files)."""
    try:
        shipped = _cablesim.load_scene(scene.name, [])
        if shipped.json == scene._inner.json:
            return scene.name
    except SceneError:
        pass
    return f"{scene.name}-{hashlib.sha256(scene._inner.json.encode()).hexdigest()[:8]}"


def run(
    scene: Scene,
    out: Optional[str] = None,
    *,
    name: Optional[str] = None,
    mcap: bool = True,
    log_every: Optional[int] = None,
    progress: Union[bool, Callable[[int, float, int], Any], None] = None,
    progress_every: int = 1000,
) -> RunResult:
    """Runs a scene to its end, as ``cablesim run`` does.

    With ``out`` (a folder) it writes ``NAME.mcap`` (unless ``mcap=False``) and
    ``NAME.summary.json`` there, as the command line does; ``name`` defaults to the command
    line's name for the scene (`default_name`).  The Rerun recording is ``cablesim replay NAME.mcap`` (the archive holds all of
    it: the package builds no Rerun).  ``log_every``
    overrides the shape cadence.  ``progress``: a callable ``(step, time, steps)`` called every
    ``progress_every`` steps, or True (a tqdm bar when tqdm is installed, else a line every
    10 %).  Ctrl-C stops the run at the next step; its files are finished (readable, the
    archive resumable with ``cablesim resume``) and KeyboardInterrupt is raised.  A run that
    diverges returns with ``status == "diverged"`` and a RuntimeWarning.
    """
    cb, bar = _progress_callback(progress)
    try:
        d = _cablesim.run(
            scene._inner,
            None if out is None else str(out),
            name if name is not None else default_name(scene),
            mcap,
            log_every,
            cb,
            progress_every,
        )
    finally:
        if bar is not None:
            bar.close()
    r = _result(d)
    if r.status != "completed":
        warnings.warn(f"{r.summary.get('name')}: {r.status}: {r.summary.get('error')}", RuntimeWarning, stacklevel=2)
    return r


def read_archive(path: str) -> RunResult:
    """An archived run (``NAME.mcap``) read back: the same fields as `run`'s result.  A cut or
    damaged archive is read up to its last complete record, with a warning saying where."""
    r = _result(_cablesim.read_archive(str(path)))
    if r.recovery:
        warnings.warn(f"{path}: {r.recovery}", UserWarning, stacklevel=2)
    return r


class Stepper(_cablesim._Stepper):
    """A scene's cable stepped from Python.

    ``step()`` takes one step and returns its figures as a dict; ``steps(n)`` and
    ``step_to(t)`` take many in Rust (Ctrl-C stops between two).  ``positions``,
    ``velocities`` (N + 1, 2) and ``stretch`` (N,) are numpy copies.  ``checkpoint()`` and
    ``restore(cp)`` save and restore the whole state: what follows a restore is bit for bit
    what followed the checkpoint.

    ``drive=["left"]`` (or ``"right"``, or both) hands an end's motion to the caller: before
    each step, ``set_end_position("left", x, y)`` says where the end is at the end of that
    step (or at a later time ``t=``); it moves there linearly.  An end not set again stays
    where it was last set (at first, where the scene starts it).  The coupling loop:

        st = cablesim.Stepper(scene, drive=["right"])
        while st.time < t_end:
            st.set_end_position("right", *vessel(st.time + st.dt))
            st.step()
    """

    def __new__(cls, scene: Scene, drive=()):
        return super().__new__(cls, scene._inner, [drive] if isinstance(drive, str) else list(drive))

    def __init__(self, scene: Scene, drive=()):
        self.scene = scene
        self.drive = (drive,) if isinstance(drive, str) else tuple(drive)
