"""The main job resolved in time: fixed steps against adaptive steps, side by side.

WHAT IT MEASURES
    The paper's pressure impact (500 cells, t = 50, |p| = 3000 for 0 < t <= 5e-3) with the
    default logging (.rrd + .mcap, shapes every 50 steps), run by:
      * the paper's scheme at the paper's dt = 5e-4 (`cablesim run pressure-impact`, the main
        job), and at dt/4 with the same physical load (40 steps of 1.25e-4);
      * the paper's scheme with adaptive steps (`cablesim run pressure-impact-resolved`:
        the load given in time, numerics.adaptive.tol = 1e-8; and at 1e-7);
      * the leapfrog at the main job's dt and with adaptive steps, for comparison.
    Every configuration runs once per round, in a seeded shuffled order (interleaved: slow
    phases of this shared VM hit all alike).  Per configuration: the budget error (largest
    |E_T + D - W_p - W_b - E_T(0)| over the run, and at the end) against W_p, W_p, the final
    E_T, the time of the first loop of the first wave interaction (the first loop formed
    at t >= 0.75: the waves meet again at t = 1), the loops formed, the steps, and the whole
    process's wall time (median, min, max over the rounds; the figures of the run are the same
    in every round, the runs being deterministic).  Writes one JSON naming the commit.

HOW TO RUN (from the repository root)
    CABLESIM_BIN=$CARGO_TARGET_DIR/release/cablesim python3 bench/resolved_main_job.py \\
        [--rounds 5] [--out bench/results/resolved_main_job.json]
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

from main_job import git

CONFIGS = {
    "paper, fixed dt = 5e-4 (the main job)": ["pressure-impact"],
    "paper, fixed dt/4 = 1.25e-4": ["pressure-impact", "--set", "numerics.dt=1.25e-4", "--set",
                                    "numerics.steps=400000", "--set", "loads.pressure.0.last_step=40"],
    "paper, adaptive tol 1e-8 (resolved main job)": ["pressure-impact-resolved"],
    "paper, adaptive tol 1e-7": ["pressure-impact-resolved", "--set", "numerics.adaptive.tol=1e-7"],
    "leapfrog, fixed dt = 5e-4": ["pressure-impact", "--scheme", "leapfrog"],
    "leapfrog, adaptive tol 1e-8": ["pressure-impact-resolved", "--scheme", "leapfrog"],
}


def figures(summary):
    wp = summary["pressure_work"]
    first = next((l["formed_time"] for l in summary["loops"] if l["formed_time"] >= 0.75), None)
    sizes = summary.get("step_sizes")
    return {
        "budget_error_max_over_W_p": summary["energy_budget_error_max"] / wp,
        "budget_error_end_over_W_p": summary["energy_budget_error"] / wp,
        "W_p": wp,
        "E_T_final": summary["final_energy"],
        "first_interaction_loop_time": first,
        "loops_formed": len(summary["loops"]),
        "steps": summary["steps"],
        "rejected": sizes["rejected"] if sizes else None,
        "dt_min": sizes["min"] if sizes else None,
        "dt_max": sizes["max"] if sizes else None,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default="bench/results/resolved_main_job.json")
    a = ap.parse_args()
    if a.rounds < 1:
        sys.exit("error: --rounds must be >= 1")
    binary = os.environ.get("CABLESIM_BIN", "cablesim")
    rng = random.Random(29)
    walls = {k: [] for k in CONFIGS}
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            order = list(CONFIGS)
            rng.shuffle(order)
            for k in order:
                out = os.path.join(tmp, f"r{r}-{list(CONFIGS).index(k)}")
                cmd = [binary, "run", *CONFIGS[k], "--out", out, "--quiet"]
                t0 = time.perf_counter()
                p = subprocess.run(cmd, capture_output=True, text=True)
                walls[k].append(time.perf_counter() - t0)
                if p.returncode != 0:
                    sys.exit(f"error: {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
                (summary,) = [f for f in os.listdir(out) if f.endswith(".summary.json")]
                with open(os.path.join(out, summary)) as f:
                    fig = figures(json.load(f))
                if k in runs and runs[k] != fig:
                    sys.exit(f"error: {k} gave different figures in two rounds")
                runs[k] = fig
    result = {
        "commit": git("rev-parse", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "command": "bench/resolved_main_job.py " + " ".join(sys.argv[1:]),
        "rounds": a.rounds,
        "configs": {k: " ".join(["cablesim", "run", *v]) for k, v in CONFIGS.items()},
        "runs": {k: {**runs[k], "wall_seconds": {"median": statistics.median(walls[k]), "min": min(walls[k]),
                                                 "max": max(walls[k])}} for k in CONFIGS},
    }
    base = result["runs"]["paper, fixed dt = 5e-4 (the main job)"]["wall_seconds"]["median"]
    for k in CONFIGS:
        result["runs"][k]["wall_over_main_job"] = result["runs"][k]["wall_seconds"]["median"] / base
    with open(a.out, "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    for k, v in result["runs"].items():
        print(f"{k:42s} budget {v['budget_error_max_over_W_p']:9.2e} W_p {v['W_p']:.4f} loops {v['loops_formed']:4d} "
              f"wall {v['wall_seconds']['median']:.3f} s ({v['wall_over_main_job']:.2f}x)")


if __name__ == "__main__":
    main()
