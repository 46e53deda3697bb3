#!/usr/bin/env python3
"""Stepping from Python against the command line's run loop (issue 33), side by side.

    CABLESIM_BIN=path/to/cablesim python bench/python_stepping.py [--rounds 5] [--out FILE]

Per round, interleaved:
* `cli`: `cablesim run pressure-impact --no-rrd --no-mcap --quiet`, the step loop's wall time
  from its summary (`wall_seconds`: solver, loop detection, summary; no files);
* `step_to`: `Stepper(scene).step_to(50)` in this process (solver and loop detection);
* `run`: `cablesim.run(scene)` without files (the command line's sinks, plus every step's
  figures and the logged shapes kept in memory for the result);
* `step()`: 20,000 calls of `Stepper.step()` against `Stepper.steps(20000)` from the same
  checkpoint: the difference per call is the cost of one call from Python (the call, the
  figures' dict).
Medians with the range; the ratios are per round.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cablesim


def median_range(v):
    v = sorted(v)
    return {"median": statistics.median(v), "min": v[0], "max": v[-1], "n": len(v)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    binary = os.environ.get("CABLESIM_BIN", "cablesim")
    scene = cablesim.load_scene("pressure-impact")
    rows = {"cli": [], "step_to": [], "run": [], "per_call_us": []}
    with tempfile.TemporaryDirectory() as d:
        for k in range(a.rounds):
            subprocess.run([binary, "run", "pressure-impact", "--no-rrd", "--no-mcap", "--quiet", "--out", d, "--name", "b"], check=True)
            rows["cli"].append(json.loads((Path(d) / "b.summary.json").read_text())["wall_seconds"])
            st = cablesim.Stepper(scene)
            t0 = time.perf_counter()
            st.step_to(50.0)
            rows["step_to"].append(time.perf_counter() - t0)
            assert st.step_count == 100_000
            t0 = time.perf_counter()
            cablesim.run(scene)
            rows["run"].append(time.perf_counter() - t0)
            st = cablesim.Stepper(scene)
            st.step_to(5.0)
            cp = st.checkpoint()
            n = 20_000
            t0 = time.perf_counter()
            for _ in range(n):
                st.step()
            calls = time.perf_counter() - t0
            st.restore(cp)
            t0 = time.perf_counter()
            st.steps(n)
            batch = time.perf_counter() - t0
            rows["per_call_us"].append(1e6 * (calls - batch) / n)
            print(f"round {k + 1}: cli {rows['cli'][-1]:.3f} s, step_to {rows['step_to'][-1]:.3f} s, run {rows['run'][-1]:.3f} s, "
                  f"step() overhead {rows['per_call_us'][-1]:.2f} us/call", flush=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip())
    out = {
        "commit": commit,
        "dirty": dirty,
        "command": "CABLESIM_BIN=... python bench/python_stepping.py " + " ".join(sys.argv[1:]),
        "scene": "pressure-impact (500 cells, 100,000 steps, the paper's scheme, Newton, loops on)",
        "seconds": {k: median_range(v) for k, v in rows.items() if k != "per_call_us"},
        "step_to_over_cli": median_range([s / c for s, c in zip(rows["step_to"], rows["cli"])]),
        "run_over_cli": median_range([s / c for s, c in zip(rows["run"], rows["cli"])]),
        "step_call_overhead_us": median_range(rows["per_call_us"]),
        "rounds": rows,
    }
    text = json.dumps(out, indent=1)
    if a.out:
        Path(a.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
