"""Resident memory of long and large runs, and the files' sizes against the run's estimate.

WHAT IT MEASURES
    For each configuration, one run of `cablesim run` (default logging unless said: .rrd and
    .mcap, shapes every 50 steps, checkpoints every 10,000) into a fresh folder:
      * resident memory: the process's peak (`ru_maxrss` of `os.wait4`), and its resident set
        sampled every 0.5 s (the median of the first and of the last tenth of the samples:
        a leak shows as a last tenth above the first);
      * the files' sizes against the estimate the run prints before it starts ("writes about
        66 MB of archive (...) and 49 MB of recording (...)").
    Configurations: the soak (the leapfrog, 10^7 steps of the main job's cable: 100 times
    its horizon), the paper's scheme for 10^6 steps, a run of 10^6 cells (the cells' cap; 12
    steps of the paper's scheme), and the small runs the estimate's coefficients come from.
    The folders are removed after each run (the soak writes about 10 GB).  Writes one JSON
    naming the commit and the command.

HOW TO RUN (from the repository root; needs about 12 GB free under --tmp)
    CABLESIM_BIN=$CARGO_TARGET_DIR/release/cablesim python3 bench/memory_and_sizes.py \\
        [--only small] [--tmp DIR] [--out bench/results/memory_and_sizes.json]
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

from main_job import git

BIG = {
    "soak: leapfrog, 10^7 steps, 500 cells": ["--scheme", "leapfrog", "--steps", "10000000"],
    "paper's scheme, 10^6 steps, 500 cells": ["--steps", "1000000"],
    "10^6 cells, paper's scheme, 12 steps": ["--cells", "1000000", "--dt", "5e-7", "--steps", "12"],
}
SMALL = {
    "main job (paper, 100,000 steps)": [],
    "main job, leapfrog": ["--scheme", "leapfrog"],
    "10,000 steps": ["--steps", "10000"],
    "10,000 steps, shapes at the ends only": ["--steps", "10000", "--log-every", "1000000000"],
    "10,000 steps, 2,000 cells": ["--steps", "10000", "--cells", "2000", "--dt", "1.25e-4"],
    "10,000 steps, shapes every 10": ["--steps", "10000", "--log-every", "10"],
    "10,000 steps, leapfrog, shapes at the ends only": ["--steps", "10000", "--scheme", "leapfrog",
                                                        "--log-every", "1000000000"],
}

UNITS = {"kB": 1e3, "MB": 1e6, "GB": 1e9}


def estimate(stderr):
    """The archive and recording sizes the run said it would write, in bytes."""
    out = {}
    for amount, unit, what in re.findall(r"about ([0-9.]+) (kB|MB|GB) of (archive|recording)", stderr):
        out[what] = float(amount) * UNITS[unit]
    return out


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def run(binary, args, tmp):
    out = tempfile.mkdtemp(prefix="cablesim-mem-", dir=tmp)
    err_path = os.path.join(out, "stderr.txt")
    cmd = [binary, "run", "pressure-impact", *args, "--name", "m", "--out", out]
    start = time.perf_counter()
    with open(err_path, "w") as err:
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        samples = []
        while True:
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            r = rss_kb(p.pid)
            # A process being set up or torn down reads as (nearly) nothing: not a sample.
            if r and r > 1024:
                samples.append(r)
            time.sleep(0.5)
    wall = time.perf_counter() - start
    stderr = open(err_path).read()
    sizes = {k: os.path.getsize(os.path.join(out, f"m.{ext}")) if os.path.exists(os.path.join(out, f"m.{ext}")) else None
             for k, ext in [("archive", "mcap"), ("recording", "rrd")]}
    shutil.rmtree(out, ignore_errors=True)
    tenth = max(1, len(samples) // 10)
    med = lambda xs: sorted(xs)[len(xs) // 2] if xs else None
    said = estimate(stderr)
    return {
        "command": " ".join(["cablesim", *cmd[1:-2], "--out", "DIR"]),
        "exit": os.waitstatus_to_exitcode(status),
        "wall_s": round(wall, 1),
        "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
        "rss_first_tenth_mb": med(samples[:tenth]) and round(med(samples[:tenth]) / 1024, 1),
        "rss_last_tenth_mb": med(samples[-tenth:]) and round(med(samples[-tenth:]) / 1024, 1),
        "rss_samples": len(samples),
        "bytes": sizes,
        "estimate_bytes": said,
        "actual_over_estimate": {k: round(sizes[k] / said[k], 3) for k in said if sizes.get(k)},
        "printed": [l for l in stderr.splitlines() if l.startswith("writes ")],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=["small", "big"])
    ap.add_argument("--tmp", default=tempfile.gettempdir())
    ap.add_argument("--out", default="bench/results/memory_and_sizes.json")
    a = ap.parse_args()
    binary = os.environ.get("CABLESIM_BIN", "target/release/cablesim")
    configs = {**({} if a.only == "small" else BIG), **({} if a.only == "big" else SMALL)}
    # The tree's state when the runs start (the binary's source), not after them.
    commit, dirty = git("rev-parse", "HEAD"), bool(git("status", "--porcelain", "--untracked-files=no"))
    results = {}
    for name, args in configs.items():
        print(f"{name} ...", file=sys.stderr, flush=True)
        results[name] = run(binary, args, a.tmp)
        r = results[name]
        print(f"  exit {r['exit']}, {r['wall_s']} s, peak RSS {r['peak_rss_mb']} MB "
              f"(first tenth {r['rss_first_tenth_mb']}, last tenth {r['rss_last_tenth_mb']}), "
              f"actual/estimate {r['actual_over_estimate']}", file=sys.stderr, flush=True)
    doc = {
        "commit": commit,
        "dirty": dirty,
        "command": "CABLESIM_BIN=... python3 bench/memory_and_sizes.py" + (f" --only {a.only}" if a.only else ""),
        "machine": os.uname().nodename + f", {os.cpu_count()} CPUs",
        "results": results,
    }
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
