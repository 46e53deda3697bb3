#!/bin/bash
# The main job's wall time with default logging against logging off, interleaved, for one
# or more binaries side by side (e.g. two builds to compare):
#
#   bench/logging_ratio.sh REPEATS BINARY...
#
# Per repeat and binary: `run pressure-impact` with default logging, then with
# `--no-rrd --no-mcap`.  Prints each run (binary, on/off, wall s, user s, sys s), then per
# binary and mode the median, min and max wall time and the median CPU time, and the ratio
# logged / unlogged of each interleaved pair (median, min, max).
set -euo pipefail
n=${1:?usage: $0 REPEATS BINARY...}
shift
[ $# -ge 1 ] || { echo "usage: $0 REPEATS BINARY..." >&2; exit 2; }
out=$(mktemp -d)
log=$out/runs.txt
trap 'rm -rf "$out"' EXIT
for _ in $(seq "$n"); do
  for b in "$@"; do
    for m in on off; do
      flags=()
      [ "$m" = off ] && flags=(--no-rrd --no-mcap)
      rm -rf "$out/files"
      /usr/bin/time -o "$out/t" -f "%e %U %S" "$b" run pressure-impact --quiet --out "$out/files" "${flags[@]}"
      echo "$b $m $(cat "$out/t")" | tee -a "$log"
    done
  done
done
python3 - "$log" <<'PY'
import statistics as st, sys
from collections import defaultdict
wall, cpu = defaultdict(list), defaultdict(list)
for line in open(sys.argv[1]):
    b, m, e, u, s = line.split()
    wall[b, m].append(float(e)); cpu[b, m].append(float(u) + float(s))
for b in dict.fromkeys(k[0] for k in wall):
    for m in ("on", "off"):
        w = wall[b, m]
        print(f"{b} {m}: wall median {st.median(w):.3f} s ({min(w):.3f} to {max(w):.3f}), cpu median {st.median(cpu[b, m]):.3f} s")
    r = [a / o for a, o in zip(wall[b, "on"], wall[b, "off"])]
    print(f"{b} logged / unlogged: median {st.median(r):.3f} ({min(r):.3f} to {max(r):.3f}) over {len(r)} pairs")
PY
