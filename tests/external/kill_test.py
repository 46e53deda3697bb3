"""Kill test: what a SIGKILL at a random moment of the main job loses.

usage: python kill_test.py --bin PATH/TO/cablesim [--kills 10] [--seed 12] [--flush-every 1]
       [--window SECONDS] [--work DIR] [-- EXTRA RUN FLAGS]

Runs `cablesim run pressure-impact` once to the end (its wall time sets the kill window;
`--window` sets it instead, for a run too long to wait for), then KILLS times with SIGKILL at a uniformly random moment of that window (seeded).  Each run
has a pseudo-terminal as standard error, so its progress bar is drawn (position = steps done,
set every 256 steps, redrawn at most every 50 ms); every draw is timestamped on arrival.
For each kill:

* `cablesim recover` finishes the archive; its last recovered step L and message count;
* the step the run had reached at the kill, N: the last drawn position before the kill,
  extrapolated to the kill moment at the rate of the last draws (a lower bound on it is the
  last drawn position itself, also printed);
* lost: N - L steps, (N - L) * dt of simulated time, and in wall time the kill moment minus
  the moment step L was drawn (interpolated between draws);
* the recovered file through the PyPI MCAP reader (tests/external/check_recovered.py);
* the killed run's .rrd: `rerun rrd verify` (expected to fail: no footer), `rerun rrd stats`
  (reads it), and `rerun rrd merge` into a new file that `rerun rrd verify` accepts.

Prints one row per kill and the worst loss; exits non-zero if a check fails.
"""
import argparse
import os
import pty
import random
import re
import select
import shutil
import signal
import subprocess
import sys
import time

DT = 5e-4  # pressure-impact's time step
STEPS = 100_000
HERE = os.path.dirname(os.path.abspath(__file__))


def run_with_pty(cmd, kill_at=None):
    """Runs cmd with a pty as stdin/stdout/stderr; returns ([(t, steps)], t_kill, exit code)."""
    master, slave = pty.openpty()
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    draws, buf, t_kill = [], b"", None
    pat = re.compile(rb"(\d+)/%d steps" % STEPS)
    while True:
        now = time.monotonic() - t0
        if kill_at is not None and t_kill is None and now >= kill_at:
            p.send_signal(signal.SIGKILL)
            t_kill = time.monotonic() - t0
        timeout = 0.005 if kill_at is not None and t_kill is None else 0.2
        r, _, _ = select.select([master], [], [], timeout)
        if r:
            try:
                data = os.read(master, 65536)
            except OSError:
                data = b""
            if not data:
                break
            t = time.monotonic() - t0
            buf += data
            for m in pat.finditer(buf):
                if t_kill is None or t <= t_kill:
                    draws.append((t, int(m.group(1))))
            buf = buf[-64:]
        elif p.poll() is not None:
            break
    code = p.wait()
    os.close(master)
    return draws, t_kill, code


def step_at(draws, t):
    """The step reached at time t, extrapolated from the last two draws before t."""
    # The bar is redrawn with an unchanged position too: keep each position's first draw.
    before = []
    for d in draws:
        if d[0] <= t and (not before or d[1] > before[-1][1]):
            before.append(d)
    if len(before) < 2:
        return before[-1][1] if before else 0
    (t1, n1), (t2, n2) = before[-2], before[-1]
    rate = (n2 - n1) / (t2 - t1) if t2 > t1 else 0.0
    return min(STEPS, int(n2 + rate * (t - t2)))


def time_of(draws, step):
    """When step was reached: interpolated between the draws around it."""
    for (t1, n1), (t2, n2) in zip(draws, draws[1:]):
        if n1 <= step <= n2 and n2 > n1:
            return t1 + (t2 - t1) * (step - n1) / (n2 - n1)
    # Past the last draw before the kill: extrapolated at the rate of the last two draws.
    if len(draws) >= 2 and step > draws[-1][1]:
        (t1, n1), (t2, n2) = draws[-2], draws[-1]
        if n2 > n1:
            return t2 + (t2 - t1) * (step - n2) / (n2 - n1)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--flush-every", default="1")
    ap.add_argument("--window", type=float, default=None)
    ap.add_argument("--work", default="/tmp/cablesim-kill-test")
    ap.add_argument("extra", nargs="*")
    a = ap.parse_args()
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    base = [a.bin, "run", "pressure-impact", "--flush-every", a.flush_every, "--out", a.work] + a.extra

    if a.window is None:
        t0 = time.monotonic()
        draws, _, code = run_with_pty(base + ["--name", "full"])
        full_wall = time.monotonic() - t0
        if code != 0:
            sys.exit(f"the uninterrupted run failed: exit {code}")
        print(f"uninterrupted run: {full_wall:.2f} s wall, {len(draws)} progress draws")
    else:
        full_wall = a.window / 0.95
    rng = random.Random(a.seed)
    # The bar appears after 0.7 s; kill between 1 s and 95 % of the run.
    rows, failures = [], 0
    for k in range(a.kills):
        at = rng.uniform(1.0, 0.95 * full_wall)
        name = f"kill{k}"
        draws, t_kill, code = run_with_pty(base + ["--name", name], kill_at=at)
        mcap = os.path.join(a.work, name + ".mcap")
        rrd = os.path.join(a.work, name + ".rrd")
        if code != -signal.SIGKILL:
            print(f"kill {k}: the run ended before the kill (exit {code}); skipped")
            continue
        out = subprocess.run([a.bin, "recover", mcap], capture_output=True, text=True)
        m = re.search(r"recovered (\d+) messages, (\d+) steps, last step (\d+) at t = ([\d.]+) s", out.stdout)
        if out.returncode != 0 or not m:
            print(f"FAIL kill {k}: recover: {out.returncode} {out.stdout} {out.stderr}")
            failures += 1
            continue
        msgs, last = int(m.group(1)), int(m.group(3))
        distinct = len({n for t, n in draws if t <= t_kill})
        n_kill = step_at(draws, t_kill)
        drawn = max([n for t, n in draws if t <= t_kill], default=0)
        t_last = time_of(draws, last)
        wall_loss = (t_kill - t_last) if t_last is not None else float("nan")
        rec = os.path.join(a.work, name + ".recovered.mcap")
        py = subprocess.run([sys.executable, os.path.join(HERE, "check_recovered.py"), rec], capture_output=True, text=True)
        verify = subprocess.run([rerun, "rrd", "verify", rrd], capture_output=True, text=True)
        stats = subprocess.run([rerun, "rrd", "stats", rrd], capture_output=True, text=True)
        merged = os.path.join(a.work, name + ".merged.rrd")
        subprocess.run([rerun, "rrd", "merge", "-o", merged, rrd], capture_output=True, text=True)
        verify2 = subprocess.run([rerun, "rrd", "verify", merged], capture_output=True, text=True)
        ok = py.returncode == 0 and stats.returncode == 0 and verify2.returncode == 0
        failures += 0 if ok else 1
        if distinct < 2:
            # Killed before the bar drew two positions: the step at the kill is not measured.
            print(f"kill {k} at {t_kill:.3f} s: recovered {msgs} messages up to step {last}; loss not measured "
                  f"(fewer than two progress draws before the kill); checks "
                  f"{'ok' if ok else 'FAILED'}")
            continue
        rows.append((k, t_kill, drawn, n_kill, last, msgs, n_kill - last, (n_kill - last) * DT, wall_loss,
                     py.returncode == 0, verify.returncode == 0, stats.returncode == 0, verify2.returncode == 0))
    print(f"{'kill':>4} {'t_kill s':>8} {'drawn':>7} {'N(kill)':>7} {'L rec':>7} {'messages':>9} "
          f"{'lost st':>7} {'lost sim s':>10} {'lost wall s':>11}  pypi  rrd-verify  rrd-stats  merged-verify")
    for r in rows:
        print(f"{r[0]:>4} {r[1]:>8.3f} {r[2]:>7} {r[3]:>7} {r[4]:>7} {r[5]:>9} {r[6]:>7} {r[7]:>10.3f} {r[8]:>11.3f}"
              f"  {'ok' if r[9] else 'FAIL':>4}  {'ok' if r[10] else 'fails':>10}  {'ok' if r[11] else 'FAIL':>9}"
              f"  {'ok' if r[12] else 'FAIL':>13}")
    if rows:
        worst = max(rows, key=lambda r: r[6])
        worst_wall = max(r[8] for r in rows)
        print(f"worst loss: {worst[6]} steps = {worst[7]:.3f} s simulated (kill {worst[0]}); "
              f"worst wall-time loss {worst_wall:.3f} s; flush interval {a.flush_every} s")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
