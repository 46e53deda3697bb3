"""The main job's wall time per scheme and logging, interleaved, and the kernels' timings.

WHAT IT MEASURES
    The paper's full pressure-impact run (`cablesim run pressure-impact`: 500 cells, 100,000
    steps, loop detection on) with the paper's scheme and with `--scheme leapfrog`, each with
    the default logging (.rrd + .mcap, shapes every 50 steps) and with logging off
    (`--no-rrd --no-mcap`); and, logging off, the paper's scheme at Newton tolerance 1e-7 and
    both schemes without loop detection (the step alone).  The four configurations run in a seeded shuffled order in
    every round (interleaved), so slow phases of this shared VM hit all of them alike.  For
    each: the whole process's wall time (perf_counter around the subprocess), the run's own
    step-loop timer (summary `wall_seconds`), median, min, max and quartiles; and the
    ratios logged / unlogged per round (medians of the per-round ratios).  Then
    `cablesim bench kernels` --kernel-runs times (median of each field).  Writes one JSON with
    the commit hash (and whether the tree was dirty).

HOW TO RUN (from the repository root, on a quiet machine)
    CABLESIM_BIN=$CARGO_TARGET_DIR/release/cablesim \\
        $HOME/.cache/cablesim-venv/bin/python bench/main_job.py [--rounds 5] [--kernel-runs 5]
        [--out bench/results/main_job.json]
"""

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time


def quartiles(v):
    v = sorted(v)
    if len(v) < 2:
        return {"median": v[0], "min": v[0], "max": v[0], "q1": v[0], "q3": v[0], "n": len(v)}
    q = statistics.quantiles(v, n=4, method="inclusive")
    return {"median": statistics.median(v), "min": v[0], "max": v[-1], "q1": q[0], "q3": q[2], "n": len(v)}


def git(*args):
    # The repository of this script, wherever it is run from.
    root = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    try:
        return subprocess.run(["git", "-C", root, *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--kernel-runs", type=int, default=5)
    ap.add_argument("--out", default="bench/results/main_job.json")
    a = ap.parse_args()
    if a.rounds < 1 or a.kernel_runs < 0:
        sys.exit("error: --rounds must be >= 1 and --kernel-runs >= 0")
    binary = os.environ.get("CABLESIM_BIN", "cablesim")
    configs = {
        "paper default logging": ["--scheme", "paper"],
        "paper logging off": ["--scheme", "paper", "--no-rrd", "--no-mcap"],
        "leapfrog default logging": ["--scheme", "leapfrog"],
        "leapfrog logging off": ["--scheme", "leapfrog", "--no-rrd", "--no-mcap"],
        # The Newton step at tolerance 1e-7 (issue 14's figure), with and without loop detection.
        "paper tol 1e-7 logging off": ["--scheme", "paper", "--tol", "1e-7", "--no-rrd", "--no-mcap"],
        "paper tol 1e-7 logging off, no loops": ["--scheme", "paper", "--tol", "1e-7", "--no-rrd", "--no-mcap",
                                                 "--no-loops"],
        "leapfrog logging off, no loops": ["--scheme", "leapfrog", "--no-rrd", "--no-mcap", "--no-loops"],
        # Newton's method proper (the exact Jacobian every update, the default before the
        # lagged matrix), side by side with the default lagged one.
        "paper exact Jacobian, default logging": ["--scheme", "paper", "--jacobian-age", "0"],
        "paper exact Jacobian, logging off": ["--scheme", "paper", "--jacobian-age", "0", "--no-rrd", "--no-mcap"],
        "paper exact Jacobian, tol 1e-7 logging off, no loops": ["--scheme", "paper", "--jacobian-age", "0", "--tol",
                                                                "1e-7", "--no-rrd", "--no-mcap", "--no-loops"],
    }
    rng = random.Random(14)
    walls = {k: [] for k in configs}
    internal = {k: [] for k in configs}
    ratios = {"paper": [], "leapfrog": []}
    summaries = {}
    with tempfile.TemporaryDirectory() as d:
        for r in range(a.rounds):
            order = list(configs)
            rng.shuffle(order)
            this = {}
            for k in order:
                summary = os.path.join(d, "s.json")
                cmd = [binary, "run", "pressure-impact", *configs[k], "--quiet", "--out", d, "--summary", summary]
                t0 = time.perf_counter()
                p = subprocess.run(cmd, capture_output=True, text=True)
                t = time.perf_counter() - t0
                if p.returncode != 0:
                    sys.exit(f"error: {' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()}")
                s = json.load(open(summary))
                walls[k].append(t)
                internal[k].append(s["wall_seconds"])
                summaries[k] = {key: s.get(key) for key in ("steps", "status", "final_energy",
                                                            "energy_budget_error_relative")}
                summaries[k]["loops"] = len(s.get("loops", []))
                this[k] = t
            for scheme in ratios:
                ratios[scheme].append(this[f"{scheme} default logging"] / this[f"{scheme} logging off"])
            print(f"round {r + 1}/{a.rounds}: " + ", ".join(f"{k} {this[k]:.3f} s" for k in configs), flush=True)
    kernels = []
    for _ in range(a.kernel_runs):
        p = subprocess.run([binary, "bench", "kernels"], capture_output=True, text=True, check=True)
        kernels.append(json.loads(p.stdout))
    kernel_medians = {}
    if kernels:
        for key in kernels[0]:
            vals = [k[key] for k in kernels]
            if isinstance(vals[0], (int, float)):
                kernel_medians[key] = statistics.median(vals)
            elif isinstance(vals[0], list):  # quartiles within a run: the median of each over runs
                kernel_medians[key] = [statistics.median(v[i] for v in vals) for i in range(len(vals[0]))]
            else:
                kernel_medians[key] = vals[0]
        cells = kernel_medians["cells"]
        kernel_medians["ns_per_node"] = {
            key: kernel_medians[key] / cells for key in kernel_medians if key.endswith("_ns")}
    out = {
        "commit": git("rev-parse", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "command": "bench/main_job.py " + " ".join(sys.argv[1:]),
        "rounds": a.rounds,
        "whole_process_seconds": {k: quartiles(v) for k, v in walls.items()},
        "step_loop_seconds": {k: quartiles(v) for k, v in internal.items()},
        "logged_over_unlogged_per_round": {k: quartiles(v) for k, v in ratios.items()},
        "summaries": summaries,
        "kernels_runs": kernels,
        "kernels_median": kernel_medians,
    }
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(out, f, indent=1)
    for k in configs:
        w = out["whole_process_seconds"][k]
        loop = out["step_loop_seconds"][k]["median"]
        print(f"{k:38s} whole process {w['median']:.3f} s ({w['min']:.3f} .. {w['max']:.3f}), "
              f"step loop {loop:.3f} s = {loop * 1e9 / 5e7:.1f} ns per node-step")
    for k, v in out["logged_over_unlogged_per_round"].items():
        print(f"{k}: logged / unlogged {v['median']:.3f} ({v['min']:.3f} .. {v['max']:.3f})")
    if kernel_medians:
        print("kernels, ns per node (median of runs): " +
              ", ".join(f"{k} {v:.2f}" for k, v in kernel_medians["ns_per_node"].items()))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
