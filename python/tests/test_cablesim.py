"""The Python package against the command line and against itself (issue 33).

Run from the checkout once the package is installed (``pip install ./python``):
``CABLESIM_BIN=path/to/cablesim pytest python/tests``.  ``CABLESIM_BIN`` is the command
line the results are compared with (default: ``cablesim`` on the PATH).
"""

import _thread
import json
import os
import shutil
import subprocess
import threading
import warnings

import numpy as np
import pytest

import cablesim

BIN = os.environ.get("CABLESIM_BIN") or shutil.which("cablesim")

# A run of the pressure impact short enough for a test (the load and the first reflection).
STEPS = 800


def short_scene(**more):
    return cablesim.load_scene("pressure-impact", set={"numerics.steps": STEPS, "outputs.log_every": 100, **more})


@pytest.mark.skipif(BIN is None, reason="CABLESIM_BIN not set and no cablesim on the PATH")
def test_run_equals_the_command_line_s_summary_and_archive(tmp_path):
    """The same scene through `cablesim run` and `cablesim.run`: the summaries are equal but
    for the wall time, the archives hold the same steps and shapes, bit for bit."""
    cli = tmp_path / "cli"
    subprocess.run(
        [BIN, "run", "pressure-impact", "--steps", str(STEPS), "--log-every", "100", "--out", str(cli), "--name", "r", "--quiet"],
        check=True,
    )
    r = cablesim.run(short_scene(), out=str(tmp_path / "py"), name="r")
    want = json.loads((cli / "r.summary.json").read_text())
    got = json.loads((tmp_path / "py" / "r.summary.json").read_text())
    assert got == r.summary
    for s in (want, got):
        s.pop("wall_seconds")
    assert got == want
    a, b = cablesim.read_archive(cli / "r.mcap"), cablesim.read_archive(tmp_path / "py" / "r.mcap")
    for k in ("step",) + cablesim.SERIES:
        assert np.array_equal(a.series[k], b.series[k]), k
    assert np.array_equal(a.shapes, b.shapes)
    # The in-memory result is the archive's: every step, every logged shape.
    for k in ("step",) + cablesim.SERIES:
        assert np.array_equal(r.series[k], a.series[k]), k
    assert np.array_equal(r.shape_steps, a.shape_steps) and np.array_equal(r.shapes, a.shapes)
    assert r.shapes.shape == (STEPS // 100 + 1, 501, 2)
    assert r.loop_events == a.loop_events
    # Without --name / name=, both name the files alike (the scene's name and its digest).
    subprocess.run([BIN, "run", "pressure-impact", "--steps", str(STEPS), "--log-every", "100", "--out", str(cli), "--quiet"], check=True)
    d = cablesim.run(short_scene(), out=str(tmp_path / "py"))
    stem = cablesim.default_name(short_scene())
    assert stem.startswith("pressure-impact-") and (cli / f"{stem}.mcap").exists()
    assert d.files["mcap"].endswith(f"{stem}.mcap")
    assert cablesim.default_name(cablesim.load_scene("pressure-impact")) == "pressure-impact"


def test_stepping_from_python_equals_the_run_bit_for_bit():
    """`Stepper` driven by `step`, `steps` and `step_to` lands on the run's shapes exactly."""
    scene = short_scene()
    r = cablesim.run(scene)
    st = cablesim.Stepper(scene)
    assert np.array_equal(st.positions, r.shapes[0])
    first = st.step()
    assert first["step"] == 1 and first["time"] == r.series["time"][0]
    assert first["lambda_min"] == r.series["lambda_min"][0] and first["E_T"] == r.series["E_T"][0]
    st.steps(99)
    assert st.step_count == 100 and np.array_equal(st.positions, r.shapes[1])
    st.step_to(r.shape_times[-1])
    assert st.step_count == STEPS
    assert np.array_equal(st.positions, r.shapes[-1])
    # The arrays are copies: stepping on leaves them as they were.
    x = st.positions
    st.step()
    assert np.array_equal(x, r.shapes[-1]) and not np.array_equal(st.positions, x)


def test_a_checkpoint_and_restore_continue_bit_for_bit():
    """Checkpoint at step 300 (loops alive or not, Newton matrix kept or not), step on,
    restore, step again: the same positions, velocities and figures, bit for bit."""
    st = cablesim.Stepper(short_scene())
    st.step_to(0.15)
    cp = st.checkpoint()
    assert (cp.step, cp.time) == (st.step_count, st.time)
    once = [st.step() for _ in range(250)]
    x, v = st.positions, st.velocities
    st.restore(cp)
    assert st.step_count == cp.step
    again = [st.step() for _ in range(250)]
    assert once == again
    assert np.array_equal(st.positions, x) and np.array_equal(st.velocities, v)
    other = cablesim.Stepper(cablesim.load_scene("pressure-impact", set={"cable.cells": 100}))
    with pytest.raises(ValueError, match="does not fit"):
        other.restore(cp)


def test_bad_scenes_raise_with_the_key_path():
    with pytest.raises(cablesim.SceneError) as e:
        cablesim.load_scene("pressure-impact", set={"cable.cels": 100})
    assert e.value.key == "cable.cels" and "cable.cels" in str(e.value)
    with pytest.raises(cablesim.SceneError) as e:
        cablesim.load_scene("pressure-impact", set={"cable.cells": 2})
    assert e.value.key == "cable.cells" and "cable.cells" in str(e.value)
    with pytest.raises(cablesim.SceneError) as e:
        cablesim.load_scene("pressure-impact", set={"cable.mu": float("nan")})
    assert e.value.key == "cable.mu"
    # numpy scalars, as a sweep over np.linspace hands them
    assert cablesim.load_scene("pressure-impact", set={"cable.mu": np.linspace(1e-4, 1e-3, 3)[1], "cable.cells": np.int64(100)})["cable.cells"] == 100
    with pytest.raises(cablesim.SceneError, match="no-such-scene"):
        cablesim.load_scene("no-such-scene")
    with pytest.raises(cablesim.SceneError):
        cablesim.load_scene("pressure-impact", set={"cable.mu": object()})
    s = cablesim.load_scene("pressure-impact", set={"cable.mu": 1e-3})
    assert s["cable.mu"] == 1e-3 and s["loads.pressure.0.magnitude"] == 3000.0
    assert s.with_set({"cable.cells": 100})["cable.mu"] == 1e-3
    with pytest.raises(KeyError, match="cable.nope"):
        s["cable.nope"]


def test_read_archive_of_a_cut_archive_returns_what_it_holds_with_a_warning(tmp_path):
    """The main job's archive (many chunks) cut at 60 %: read up to its last complete record,
    with a warning naming the file; the steps read are the run's own."""
    r = cablesim.run(cablesim.load_scene("pressure-impact"), out=str(tmp_path), name="whole")
    whole = tmp_path / "whole.mcap"
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.warns(UserWarning, match="cut.mcap"):
        c = cablesim.read_archive(cut)
    assert c.status == "interrupted"
    n = len(c.series["step"])
    assert 10_000 < n < 100_000
    for k in ("step",) + cablesim.SERIES:
        assert np.array_equal(c.series[k], r.series[k][:n]), k
    assert np.array_equal(c.shapes, r.shapes[: len(c.shapes)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cablesim.read_archive(whole).status == "completed"
    with pytest.raises(cablesim.RunError):
        cablesim.read_archive(tmp_path / "whole.summary.json")


def test_progress_is_reported_and_ctrl_c_stops_a_run_with_its_files_readable(tmp_path):
    seen = []
    cablesim.run(short_scene(), progress=lambda k, t, n: seen.append((k, n)), progress_every=200)
    assert seen == [(200, STEPS), (400, STEPS), (600, STEPS), (800, STEPS)]
    # The main job (100,000 steps, about a second): interrupted after 0.3 s.
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        cablesim.run(cablesim.load_scene("pressure-impact"), out=str(tmp_path), name="stopped")
    timer.join()
    summary = json.loads((tmp_path / "stopped.summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 100_000
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = cablesim.read_archive(tmp_path / "stopped.mcap")
    assert a.status == "interrupted" and a.series["step"][-1] == summary["steps"]


def test_the_transverse_impact_is_stepped_against_its_exact_solution():
    """The exact solution the Stepper hands out is the one `cablesim validate` measures
    against.  On the validation's ladder (mu = 0.125 / N, dt = 0.25 / N) the mean nodal
    distance at t = 0.8 on 500 cells is the profile L1 error docs/validation.md states for
    that rung, 7.09e-4 (within 1 %: a Riemann sum of the same integral, measured 0.2 %), and
    from 500 to 1000 cells it falls at the ladder's observed L1 order 0.5-0.7 (measured 0.67)."""
    errors = []
    for n in (500, 1000):
        st = cablesim.Stepper(
            cablesim.load_scene("transverse-impact", set={"cable.cells": n, "numerics.dt": 0.25 / n, "cable.mu": 0.125 / n})
        )
        st.step_to(0.8)
        exact = st.reference_positions()
        assert exact.shape == (n + 1, 2)
        errors.append(np.hypot(*(st.positions - exact).T).mean())
    assert abs(errors[0] / 7.09e-4 - 1) < 0.01, errors
    order = np.log2(errors[0] / errors[1])
    assert 0.5 <= order <= 0.75, (errors, order)
    assert cablesim.Stepper(short_scene()).reference_positions() is None


def test_a_driven_end_reproduces_the_scene_s_moving_end_and_restores_bit_for_bit():
    """The transverse impact's end moves at (0, -1) from t = 0.  Driving it from Python, one
    `set_end_position` per step at the step's end time, puts the same positions at every
    level the schemes read: the cable at t = 0.4 and the work the end did equal the scene's
    own run bit for bit (the end's position at a level is start + v t in both, the path's
    velocity a central difference of a straight segment).  A checkpoint of a driven stepper
    restores its end's path with it: a sinusoidal drive after the restore repeats bit for
    bit."""
    scene = cablesim.load_scene("transverse-impact")
    own = cablesim.Stepper(scene)
    own.step_to(0.4)
    st = cablesim.Stepper(scene, drive=["left"])
    x0, y0 = st.positions[0]
    while st.time < 0.4 - 1e-9:
        t = st.time + st.dt
        st.set_end_position("left", x0, y0 - t)
        st.step()
    assert st.step_count == own.step_count
    assert np.array_equal(st.positions, own.positions)
    assert st.energy()["W_b"] == own.energy()["W_b"] > 0.19
    assert st.positions[0, 1] == pytest.approx(y0 - 0.4, abs=1e-15)

    cp = st.checkpoint()

    def wiggle(n):
        for _ in range(n):
            t = st.time + st.dt
            st.set_end_position("left", x0 + 0.01 * np.sin(40 * t), y0 - 0.4)
            st.step()
        return st.positions, st.velocities

    once = wiggle(200)
    st.restore(cp)
    again = wiggle(200)
    assert np.array_equal(once[0], again[0]) and np.array_equal(once[1], again[1])
    assert st.positions[0, 0] == pytest.approx(x0 + 0.01 * np.sin(40 * st.time), abs=1e-15)

    with pytest.raises(ValueError, match="not driven"):
        st.set_end_position("right", 1.0, 0.0)
    with pytest.raises(ValueError, match="after"):
        st.set_end_position("left", 0.0, 0.0, t=st.time - st.dt)
    with pytest.raises(ValueError, match="free"):
        cablesim.Stepper(cablesim.load_scene("free-end"), drive=["right"])
    with pytest.raises(ValueError, match="not an end"):
        cablesim.Stepper(scene, drive=["middle"])
    assert cablesim.Stepper(scene, drive="left").drive == ("left",)
