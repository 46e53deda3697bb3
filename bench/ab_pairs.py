"""Two cablesim binaries side by side on the main job: interleaved pairs, per-pair ratios.

WHAT IT MEASURES
    `cablesim run pressure-impact` (500 cells, 100,000 steps) with logging off, for four
    configurations (leapfrog without / with loop detection, the paper's scheme at Newton
    tolerance 1e-7 without loops, the paper's scheme as shipped).  For each configuration,
    PAIRS pairs: the two binaries one after the other in a seeded random order, so slow
    phases of a shared VM hit both alike; the run's own step-loop timer (summary
    `wall_seconds`).  Reports per binary the median (min, max) and the per-pair ratio
    NEW / OLD: median, quartiles, min, max.  Writes one JSON with both binaries' commits (as
    given: a binary does not know its commit) and this checkout's commit.

HOW TO RUN (from the repository root, on a quiet machine)
    python3 bench/ab_pairs.py OLD_BINARY OLD_COMMIT NEW_BINARY NEW_COMMIT [--pairs 11]
        [--out bench/results/ab_pairs.json] [--only SUBSTRING]
"""

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile

CONFIGS = {
    "leapfrog, no loops": ["--scheme", "leapfrog", "--no-loops"],
    "leapfrog, loops": ["--scheme", "leapfrog"],
    "paper, tol 1e-7, no loops": ["--scheme", "paper", "--tol", "1e-7", "--no-loops"],
    "paper, as shipped (tol 1e-12, loops)": ["--scheme", "paper"],
}


def git(*args):
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def spread(v):
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return {"median": statistics.median(v), "q1": q[0], "q3": q[2], "min": min(v), "max": max(v), "n": len(v)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old")
    ap.add_argument("old_commit")
    ap.add_argument("new")
    ap.add_argument("new_commit")
    ap.add_argument("--pairs", type=int, default=11)
    ap.add_argument("--out", default="bench/results/ab_pairs.json")
    ap.add_argument("--only", default=None, help="run only the configurations whose name contains this")
    a = ap.parse_args()
    if a.pairs < 1:
        sys.exit("error: --pairs must be >= 1")
    rng = random.Random(15)
    result = {"command": "bench/ab_pairs.py " + " ".join(sys.argv[1:]), "checkout": git("rev-parse", "HEAD"),
              "old": {"binary": a.old, "commit": a.old_commit}, "new": {"binary": a.new, "commit": a.new_commit},
              "pairs": a.pairs, "configurations": {}}
    with tempfile.TemporaryDirectory() as d:
        summary = os.path.join(d, "s.json")
        for name, args in CONFIGS.items():
            if a.only is not None and a.only not in name:
                continue
            t = {"old": [], "new": []}
            ratios = []
            for _ in range(a.pairs):
                order = ["old", "new"]
                rng.shuffle(order)
                this = {}
                for who in order:
                    exe = a.old if who == "old" else a.new
                    cmd = [exe, "run", "pressure-impact", *args, "--no-rrd", "--no-mcap", "--quiet", "--out", d,
                           "--summary", summary]
                    subprocess.run(cmd, check=True)
                    with open(summary) as fh:
                        this[who] = json.load(fh)["wall_seconds"]
                    t[who].append(this[who])
                ratios.append(this["new"] / this["old"])
            row = {"old_s": spread(t["old"]), "new_s": spread(t["new"]), "new_over_old": spread(ratios)}
            result["configurations"][name] = row
            r = row["new_over_old"]
            print(f"{name:40s} old {row['old_s']['median']:.3f} s, new {row['new_s']['median']:.3f} s, "
                  f"new/old {r['median']:.3f} (quartiles {r['q1']:.3f} .. {r['q3']:.3f}, "
                  f"{r['min']:.3f} .. {r['max']:.3f})", flush=True)
    with open(a.out, "w") as fh:
        json.dump(result, fh, indent=1)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
