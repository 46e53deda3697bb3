#!/usr/bin/env python3
"""Process start time: each command spawned REPEATS times, the commands interleaved (so a
change of the machine's load hits all alike), after 10 unrecorded rounds of warm-up.

    python3 bench/start_time.py REPEATS COMMAND...      # e.g. '/bin/true' 'cablesim --version'

Prints per command the median, the quartiles and the minimum of the wall time from spawn
to exit, in ms.  The spawn and wait of this Python process are included alike for every
command: `/bin/true` measures them (the floor)."""
import os
import statistics as st
import sys
import time

if len(sys.argv) < 3:
    sys.exit(f"usage: {sys.argv[0]} REPEATS COMMAND...")
n = int(sys.argv[1])
cmds = [c.split() for c in sys.argv[2:]]
null = os.open(os.devnull, os.O_WRONLY)
quiet = [(os.POSIX_SPAWN_DUP2, null, 1), (os.POSIX_SPAWN_DUP2, null, 2)]
times = [[] for _ in cmds]
for i in range(n + 10):
    for k, c in enumerate(cmds):
        t = time.perf_counter_ns()
        pid = os.posix_spawnp(c[0], c, os.environ, file_actions=quiet)
        os.waitpid(pid, 0)
        if i >= 10:
            times[k].append((time.perf_counter_ns() - t) / 1e6)
for c, r in zip(cmds, times):
    q = st.quantiles(r, n=4)
    print(f"{' '.join(c)}: median {st.median(r):.3f} ms, quartiles {q[0]:.3f} to {q[2]:.3f}, min {min(r):.3f}, n = {len(r)}")
