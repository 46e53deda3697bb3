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

    With --logged: the main job with its default outputs instead (the Rerun recording and
    the MCAP archive, leapfrog and the paper's scheme), timed as whole processes: wall time
    and CPU time (user + system, of the process and all its threads, from wait4), and the
    files' sizes.  The ratios are per pair, of the wall and of the CPU time.

HOW TO RUN (from the repository root, on a quiet machine)
    python3 bench/ab_pairs.py OLD_BINARY OLD_COMMIT NEW_BINARY NEW_COMMIT [--pairs 11]
        [--out bench/results/ab_pairs.json] [--only SUBSTRING] [--logged]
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

LOGGED = {
    "leapfrog, default logging": ["--scheme", "leapfrog"],
    "paper, default logging (as shipped)": ["--scheme", "paper"],
}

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
    ap.add_argument("--logged", action="store_true", help="the default outputs on, whole-process wall and CPU")
    a = ap.parse_args()
    if a.pairs < 1:
        sys.exit("error: --pairs must be >= 1")
    rng = random.Random(15)
    result = {"command": "bench/ab_pairs.py " + " ".join(sys.argv[1:]), "checkout": git("rev-parse", "HEAD"),
              "old": {"binary": a.old, "commit": a.old_commit}, "new": {"binary": a.new, "commit": a.new_commit},
              "pairs": a.pairs, "configurations": {}}
    if a.logged:
        return logged(a, rng, result)
    with tempfile.TemporaryDirectory() as d:
        summary = os.path.join(d, "s.json")
        for name, args in CONFIGS.items():
            if a.only is not None and a.only not in name:
                continue
            t = {"old": [], "new": []}
            ratios = []
            for order in shuffled_pairs(rng, a.pairs):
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


def shuffled_pairs(rng, n):
    """n pairs of the two binaries, each pair in a random order."""
    for _ in range(n):
        order = ["old", "new"]
        rng.shuffle(order)
        yield order


def timed(cmd):
    """Runs cmd; its wall time and CPU time (user + system of all its threads)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"error: {' '.join(cmd)} failed")
    return wall, ru.ru_utime + ru.ru_stime


def logged(a, rng, result):
    result["mode"] = "logged: default outputs, whole process (wall, CPU = user + system)"
    with tempfile.TemporaryDirectory() as d:
        for name, args in LOGGED.items():
            if a.only is not None and a.only not in name:
                continue
            t = {w: {"wall": [], "cpu": []} for w in ("old", "new")}
            ratios = {"wall": [], "cpu": []}
            sizes = {}
            for order in shuffled_pairs(rng, a.pairs):
                this = {}
                for who in order:
                    exe = a.old if who == "old" else a.new
                    out = os.path.join(d, who)
                    this[who] = timed([exe, "run", "pressure-impact", *args, "--quiet", "--out", out, "--name", "pressure-impact"])
                    t[who]["wall"].append(this[who][0])
                    t[who]["cpu"].append(this[who][1])
                    sizes[who] = {ext: os.path.getsize(os.path.join(out, f"pressure-impact.{ext}"))
                                  for ext in ("rrd", "mcap")}
                ratios["wall"].append(this["new"][0] / this["old"][0])
                ratios["cpu"].append(this["new"][1] / this["old"][1])
            row = {"old_wall_s": spread(t["old"]["wall"]), "new_wall_s": spread(t["new"]["wall"]),
                   "old_cpu_s": spread(t["old"]["cpu"]), "new_cpu_s": spread(t["new"]["cpu"]),
                   "new_over_old_wall": spread(ratios["wall"]), "new_over_old_cpu": spread(ratios["cpu"]),
                   "file_bytes": sizes}
            result["configurations"][name] = row
            w, c = row["new_over_old_wall"], row["new_over_old_cpu"]
            print(f"{name:38s} wall old {row['old_wall_s']['median']:.3f} s new {row['new_wall_s']['median']:.3f} s"
                  f" new/old {w['median']:.3f} ({w['q1']:.3f} .. {w['q3']:.3f}); CPU old "
                  f"{row['old_cpu_s']['median']:.3f} s new {row['new_cpu_s']['median']:.3f} s new/old "
                  f"{c['median']:.3f} ({c['q1']:.3f} .. {c['q3']:.3f})", flush=True)
    with open(a.out, "w") as fh:
        json.dump(result, fh, indent=1)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
