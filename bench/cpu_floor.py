"""What the main job's files cost in CPU, and the wall-time floor that sets on this machine.

WHAT IT MEASURES
    `cablesim run pressure-impact` with the paper's scheme and with `--scheme leapfrog`, each
    with the default outputs (.rrd + .mcap) and with `--no-rrd --no-mcap`, the four in a
    seeded shuffled order every round.  Per run: wall time and CPU time (user + system of
    the process and all its threads, from wait4).  Per scheme: the medians, the files' CPU
    (logged CPU - unlogged CPU, per round) and the floor a logged run cannot beat on this
    machine's cores: its CPU time / the cores available to it (os.sched_getaffinity), and
    the unlogged run's wall time, whichever is larger: per round (`logged_floor_s`, its
    median and range) and from the medians (`logged_floor_of_medians_s`).  Writes one JSON with the commit.

HOW TO RUN (from the repository root, on a quiet machine)
    CABLESIM_BIN=$CARGO_TARGET_DIR/release/cablesim python3 bench/cpu_floor.py [--rounds 5]
        [--out bench/results/cpu_floor.json]
"""

import argparse
import json
import os
import random
import statistics
import sys
import shutil
import tempfile

# The same wall/CPU timing (wait4) and commit lookup as the side-by-side pairs.
from ab_pairs import git, timed

SCHEMES = {"paper": ["--scheme", "paper"], "leapfrog": ["--scheme", "leapfrog"]}
OUTPUTS = {"default outputs": [], "no files": ["--no-rrd", "--no-mcap"]}


def spread(v):
    v = sorted(v)
    return {"median": statistics.median(v), "min": v[0], "max": v[-1], "n": len(v)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default="bench/results/cpu_floor.json")
    a = ap.parse_args()
    if a.rounds < 1:
        sys.exit("error: --rounds must be at least 1")
    exe = os.environ.get("CABLESIM_BIN", "cablesim")
    cores = len(os.sched_getaffinity(0))
    rng = random.Random(14)
    runs = {(s, o): {"wall": [], "cpu": []} for s in SCHEMES for o in OUTPUTS}
    with tempfile.TemporaryDirectory() as d:
        for r in range(a.rounds):
            order = list(runs)
            rng.shuffle(order)
            for s, o in order:
                out = tempfile.mkdtemp(dir=d)
                cmd = [exe, "run", "pressure-impact", *SCHEMES[s], *OUTPUTS[o], "--quiet", "--out", out]
                wall, cpu = timed(cmd)
                shutil.rmtree(out)
                runs[(s, o)]["wall"].append(wall)
                runs[(s, o)]["cpu"].append(cpu)
            print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    result = {
        "commit": git("rev-parse", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "command": "bench/cpu_floor.py " + " ".join(sys.argv[1:]),
        "binary": exe,
        "cores": cores,
        "schemes": {},
    }
    for s in SCHEMES:
        on, off = runs[(s, "default outputs")], runs[(s, "no files")]
        files = [c1 - c0 for c1, c0 in zip(on["cpu"], off["cpu"])]
        floor = [max(c1 / cores, w0) for c1, w0 in zip(on["cpu"], off["wall"])]
        result["schemes"][s] = {
            "logged_wall_s": spread(on["wall"]),
            "logged_cpu_s": spread(on["cpu"]),
            "unlogged_wall_s": spread(off["wall"]),
            "unlogged_cpu_s": spread(off["cpu"]),
            "files_cpu_s": spread(files),
            "logged_floor_s": spread(floor),
            "logged_floor_of_medians_s": max(statistics.median(on["cpu"]) / cores, statistics.median(off["wall"])),
        }
        m = {k: v["median"] if isinstance(v, dict) else v for k, v in result["schemes"][s].items()}
        print(
            f"{s:9s} logged {m['logged_wall_s']:.2f} s wall, {m['logged_cpu_s']:.2f} s CPU; unlogged "
            f"{m['unlogged_wall_s']:.2f} s; files {m['files_cpu_s']:.2f} s CPU; floor on {cores} cores "
            f"{m['logged_floor_s']:.2f} s per round, {m['logged_floor_of_medians_s']:.2f} s from the medians"
        )
    with open(a.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
