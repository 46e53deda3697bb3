"""Peer comparison: cablesim vs MoorDyn vs a scipy method of lines (MOL).

WHAT IT MEASURES
    The Hooke transverse impact, nondimensional: a string of unit reference
    length, EA = 1, mass per unit length 1 (wave speed 1), T = lam - 1,
    initially straight from (0,0) to (1,0) at rest; for t > 0 the end S = 0
    moves with constant velocity (0, -V), the end S = 1 is fixed; no gravity,
    no fluid.  Until t = 1 the exact solution is the self-similar semi-infinite
    one (kink at S = U t, longitudinal front at S = t).  For every tool and
    every resolution N (cells / segments) it records
      * the L1 profile error at t_end: trapezoid rule over the N+1 nodes
        (node i at S = i/N) of |r_num(S) - r_exact(S)|,
      * the wall time of the time loop only: the minimum of 5 repeats, for
        every tool (this VM's timings vary by up to +-50 % within a minute as
        neighbours load the host; the minimum is the least disturbed estimate
        of the cost, as in Python's timeit; medians are kept in the JSON),
      * the number of time steps,
    then prints one table per tool and the "time to reach the same L1 error":
    for each L1 error MoorDyn achieves, the wall time every other tool needs
    for that error (log-log linear interpolation between neighbouring N, only
    inside its measured range) and the ratio MoorDyn_time / other_time.

HOW TO RUN (from the repository root)
    CABLESIM_BIN=target/release/cablesim \
        $HOME/.cache/cablesim-venv/bin/python bench/peers/compare.py
    flags: --quick (N = 25..200, < 1 min; full: N = 25..1600), --out PATH (default
    bench/peers/results.json relative to the current directory), --speed V
    (default 0.5), --t-end T (default 0.4, must be < 1).
    cablesim rows come from `$CABLESIM_BIN bench peer --cells ... --speed V
    --t-end T --json FILE` (default binary: `cablesim` on PATH); if that fails
    the script says so and reports the other two tools.

FAIRNESS NOTES
    * MoorDyn 2.7.2 (MoorDyn-C, PyPI wheel, Python API) is a lumped-mass model:
      node masses MassDen*dS, straight segments, tension-only Hooke force
      EA*strain, internal axial damping BA*strain_rate along the segment.  With
      g = 0, rho = 0 and Cd = Ca = CdAx = CaAx = 0 (no buoyancy, drag or added
      mass; WtrDpth 100 and kBot = cBot = 0 so there is no seabed) and BA = 0
      this is EXACTLY the semi-discretisation of the scipy MOL below (and of
      cablesim's spatial scheme), so differences between MoorDyn and the MOL are
      pure time-integration effects.
    * MoorDyn's default integrator is used: tScheme RK2 ("2nd order
      Runge-Kutta", explicit, 2 force evaluations per step).  RK2's stability
      region does not contain the imaginary axis, so with BA = 0 it is weakly
      unstable for the undamped high-frequency chain modes; the instability
      grows with N and with dtM.  Two MoorDyn configurations are therefore run:
        "moordyn RK2 BA=0"   BA = 0, dtM = C*dS with C the LARGEST value of
                             (0.5, 0.25, 0.125, 0.0625, 0.03125) that is stable;
        "moordyn RK2 damped" dtM = C*dS with C = 0.5 (the CFL-style step), else
                             0.25, and the SMALLEST BA of (0, 1e-5, 2e-5, 5e-5,
                             1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3) that is stable
                             at that C (BA in units of EA*L/c, i.e. the same
                             number as cablesim's mu, but acting on the axial
                             strain rate only).  Too much BA is unstable too:
                             the damping term's own explicit limit is
                             dtM ~ dS^2/BA.
      "Stable" = the run completes without a MoorDyn NaN error and the largest
      node speed at t_end is at most 5 % above that of the time-exact solution
      of the same semi-discretisation (the scipy DOP853 run below; without it,
      1.5 x the largest exact material speed max(V, lam1 - 1)).  The 5 % bound
      catches weak instabilities that have not blown up yet: at N = 1600,
      dtM = 0.5 dS the largest speed is 0.678 with BA = 1e-4 and 0.625 with
      BA = 2e-4 against 0.584 time-exact (L1 errors 2.5e-4 and 1.7e-4, worse
      than at N = 800), while the accepted runs lie within -2 % .. +3.3 % of it
      (MoorDyn's time error and damping).  A test on the growth of the largest
      speed over time was tried and dropped: the time-exact solution's own
      largest speed grows by 3.6 % from t = 0.2 to 0.4 at N = 25 (the kink's
      overshoot forming).  The stability search runs are not timed; the chosen
      configuration is then re-run 5 times and timed.  dtM is rounded so that t_end/dtM is an integer; the
      coupled end is stepped once per dtM with x = (0, -V t_k, 0) and
      xd = (0, -V, 0) at the start of each step (MoorDyn extrapolates coupled
      points linearly inside a step, which is exact for this motion).  The time
      loop is timed (Python calls to moordyn.Step included, ~us each); Create,
      Init and file writing are not.  Init runs with TmaxIC = 0 (no IC solve:
      the straight unstretched line already is the equilibrium, checked).
    * scipy MOL: nodes i = 0..N, a_j = (r_{j+1} - r_j) N, lam_j = |a_j|,
      F_j = (1 - 1/lam_j) a_j (signed Hooke, as cablesim; the case never
      compresses), r_i'' = (F_i - F_{i-1}) N, mu = 0, ends prescribed; first
      order system y = (r_interior, v_interior), vectorised numpy RHS,
      solve_ivp RK45 and DOP853 (adaptive, rtol = 1e-8, atol = 1e-10: the time
      error, estimated by the RK45-vs-DOP853 profile distance, is printed and
      is orders of magnitude below the spatial error).  Wall = minimum of 5
      solve_ivp calls (Python RHS overhead included: this is the cost of the
      "straightforward scipy" approach, not of an optimised MOL).  Steps are
      the accepted steps (counted in a separate, untimed run).
    * cablesim: its own rows (implicit schemes, fixed dt = Cn*dS, Rust, release
      build); see `cablesim bench peer --help`.  Its method labels say which
      scheme, inner solver and Courant number each row uses.  Newton stops at
      the position-equivalent residual 1e-7 (`--tol`), which moves the L1
      errors by at most 0.11 % against a 1e-10 solve.
    * All tools run single-threaded on the same machine; nothing else should
      run at the same time.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
from scipy.integrate import DOP853, RK45, solve_ivp

REPEATS = 5
FULL_CELLS = (25, 50, 100, 200, 400, 800, 1600)
QUICK_CELLS = (25, 50, 100, 200)
MD_COURANTS = (0.5, 0.25, 0.125, 0.0625, 0.03125)
MD_DAMPED_COURANTS = (0.5, 0.25)
MD_BAS = (0.0, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3)
STABLE_SPEED_FACTOR = 1.5
STABLE_OVER_REFERENCE = 1.05
MOL_RTOL, MOL_ATOL = 1e-8, 1e-10


# --------------------------------------------------------------------------- exact solution
def exact_params(V: float) -> dict:
    """lam1, U, theta of the self-similar solution (bisection on lam1 in (1, 10))."""

    def f(l):
        phi = l - 1.0
        return phi * (2.0 * l * math.sqrt(1.0 - 1.0 / l) - phi) - V * V

    a, b = 1.0 + 1e-14, 10.0
    if f(a) * f(b) > 0:
        raise ValueError(f"no lam1 in (1, 10) for V = {V}")
    for _ in range(200):
        m = 0.5 * (a + b)
        if f(a) * f(m) <= 0:
            b = m
        else:
            a = m
    lam1 = 0.5 * (a + b)
    phi = lam1 - 1.0
    U = math.sqrt(1.0 - 1.0 / lam1)
    theta = math.atan2(V / (U * lam1), 1.0 - phi / (U * lam1))
    return {"lam1": lam1, "U": U, "theta": theta, "theta_deg": math.degrees(theta), "phi": phi}


def exact_profile(S: np.ndarray, t: float, V: float, p: dict) -> np.ndarray:
    lam1, U, th, phi = p["lam1"], p["U"], p["theta"], p["phi"]
    x = np.where(S >= t, S, np.where(S >= U * t, lam1 * S - phi * t, lam1 * S * math.cos(th)))
    y = np.where(S >= U * t, 0.0, -V * t + lam1 * S * math.sin(th))
    return np.stack([x, y], axis=1)


def l1_distance(P: np.ndarray, Q: np.ndarray) -> float:
    """Trapezoid integral over S in [0,1] of |P(S) - Q(S)| on the N+1 nodes."""
    N = len(P) - 1
    e = np.linalg.norm(P - Q, axis=1)
    return float((e.sum() - 0.5 * (e[0] + e[-1])) / N)


def l1_error(P: np.ndarray, t: float, V: float, p: dict) -> float:
    N = len(P) - 1
    return l1_distance(P, exact_profile(np.arange(N + 1) / N, t, V, p))


def median(xs):
    return float(np.median(np.asarray(xs, dtype=float)))


def timing(walls) -> dict:
    """The reported wall time (the minimum of the repeats) and the median beside it."""
    return {"wall_seconds": float(min(walls)), "wall_median": median(walls), "walls": list(walls)}


# --------------------------------------------------------------------------- scipy MOL
def mol_rhs(N: int, V: float, mu: float = 0.0):
    M = N - 1
    R = np.empty((2, N + 1))
    R[:, N] = (1.0, 0.0)
    W = np.zeros((2, N + 1))
    W[:, 0] = (0.0, -V)

    def rhs(t, y):
        R[0, 0] = 0.0
        R[1, 0] = -V * t
        R[:, 1:N] = y[: 2 * M].reshape(2, M)
        a = (R[:, 1:] - R[:, :-1]) * N
        lam = np.sqrt(a[0] * a[0] + a[1] * a[1])
        F = (1.0 - 1.0 / lam) * a
        if mu:
            W[:, 1:N] = y[2 * M :].reshape(2, M)
            F = F + mu * (W[:, 1:] - W[:, :-1]) * N
        acc = (F[:, 1:] - F[:, :-1]) * N
        return np.concatenate([y[2 * M :], acc.ravel()])

    return rhs


def mol_initial(N: int) -> np.ndarray:
    M = N - 1
    return np.concatenate([np.arange(1, N) / N, np.zeros(M), np.zeros(2 * M)])


def mol_profile(y: np.ndarray, N: int, V: float, t: float) -> np.ndarray:
    M = N - 1
    P = np.zeros((N + 1, 2))
    P[0] = (0.0, -V * t)
    P[N] = (1.0, 0.0)
    P[1:N, 0] = y[:M]
    P[1:N, 1] = y[M : 2 * M]
    return P


def run_mol(N: int, method: str, V: float, t_end: float, p: dict) -> dict:
    rhs = mol_rhs(N, V)
    y0 = mol_initial(N)
    walls, sol = [], None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=MOL_RTOL, atol=MOL_ATOL, t_eval=[t_end])
        walls.append(time.perf_counter() - t0)
        if not sol.success:
            return {"cells": N, "method": f"scipy {method}", "failure": sol.message}
    # accepted steps: same solver, same settings, untimed
    cls = {"RK45": RK45, "DOP853": DOP853}[method]
    s = cls(rhs, 0.0, y0, t_end, rtol=MOL_RTOL, atol=MOL_ATOL)
    steps = 0
    while s.status == "running":
        s.step()
        steps += 1
    P = mol_profile(sol.y[:, -1], N, V, t_end)
    a = np.diff(P, axis=0) * N
    M = N - 1
    vel = sol.y[2 * M :, -1].reshape(2, M)
    vmax = max(V, float(np.sqrt(vel[0] ** 2 + vel[1] ** 2).max()))
    return {
        "method": f"scipy {method}",
        "cells": N,
        "steps": steps,
        "nfev": int(sol.nfev),
        "l1": l1_error(P, t_end, V, p),
        **timing(walls),
        "min_stretch": float(np.linalg.norm(a, axis=1).min()),
        "vmax": vmax,
        "rtol": MOL_RTOL,
        "atol": MOL_ATOL,
        "_profile": P,
    }


# --------------------------------------------------------------------------- MoorDyn
def moordyn_input(N: int, dtM: float, BA: float) -> str:
    return f"""--------------------- MoorDyn Input File ------------------------------------
cablesim peer benchmark: Hooke transverse impact, nondimensional (EA = 1, m = 1, L = 1)
---------------------- LINE TYPES ----------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI       Cd    Ca    CdAx   CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)     (N-m^2)  (-)   (-)   (-)    (-)
cable      0.01    1.0        1.0    {BA!r}      0.0      0.0   0.0   0.0    0.0
---------------------- POINTS --------------------------------------------------
ID   Attachment  X     Y     Z     Mass  Volume  CdA   Ca
(#)  (-)         (m)   (m)   (m)   (kg)  (m^3)   (m^2) (-)
1    Coupled     0.0   0.0   0.0   0.0   0.0     0.0   0.0
2    Fixed       1.0   0.0   0.0   0.0   0.0     0.0   0.0
---------------------- LINES ---------------------------------------------------
ID   LineType  AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)  (name)    (#)      (#)      (m)       (-)      (-)
1    cable     1        2        1.0       {N}      -
---------------------- OPTIONS -------------------------------------------------
0          writeLog
{dtM!r}    dtM
RK2        tScheme
0.0        g
0.0        rho
100.0      WtrDpth
0.0        kBot
0.0        cBot
0.0        TmaxIC
1          disableOutput
1          disableOutTime
------------------------- need this line ---------------------------------------
"""


@contextlib.contextmanager
def quiet_fds(logpath: str):
    """MoorDyn-C prints banners/warnings from C to fds 1 and 2: send them to a log file."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    fd = os.open(logpath, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        os.close(fd)


def moordyn_once(md, cmd, workdir: str, N: int, dtM: float, n: int, BA: float, V: float) -> dict:
    """One MoorDyn run; returns the final profile, node speeds and the loop wall time."""
    path = os.path.join(workdir, f"line_N{N}.txt")
    with open(path, "w") as fh:
        fh.write(moordyn_input(N, dtM, BA))
    log = os.path.join(workdir, "moordyn_console.log")
    with quiet_fds(log):
        system = md.Create(path)
        md.Init(system, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    try:
        line = md.GetLine(system, 1)
        if md.GetLineN(line) != N:
            raise RuntimeError("MoorDyn line has the wrong number of segments")
        P0 = np.array([md.GetLineNodePos(line, i) for i in range(N + 1)])
        S = np.arange(N + 1) / N
        # node 0 is AttachA = the coupled point at S = 0; node N the fixed point
        if np.abs(P0[:, 0] - S).max() > 1e-9 or np.abs(P0[:, 1:]).max() > 1e-9:
            raise RuntimeError("MoorDyn initial line is not the straight unstretched line")
        info = {"scheme": cmd.get_tscheme(system), "md_dt": cmd.get_dt(system), "md_cfl": cmd.get_cfl(system)}
        xd = [0.0, -V, 0.0]
        failure = None
        t0 = time.perf_counter()
        try:
            for k in range(n):
                tk = k * dtM
                md.Step(system, [0.0, -V * tk, 0.0], xd, tk, dtM)
        except RuntimeError as e:  # MoorDyn raises on NaN states
            failure = f"step {k}: {e}"
        wall = time.perf_counter() - t0
        try:
            P = np.array([md.GetLineNodePos(line, i) for i in range(N + 1)])
            Vn = np.array([md.GetLineNodeVel(line, i) for i in range(N + 1)])
        except RuntimeError as e:  # a NaN state cannot even be read back
            failure = failure or f"reading the state: {e}"
            P = np.full((N + 1, 3), np.nan)
            Vn = np.full((N + 1, 3), np.nan)
    finally:
        with quiet_fds(log):
            md.Close(system)
    ok = failure is None and np.all(np.isfinite(P)) and np.all(np.isfinite(Vn))
    return {
        "P": P[:, :2],
        "max_abs_z": float(np.abs(P[:, 2]).max()) if ok else float("nan"),
        "vmax": float(np.linalg.norm(Vn, axis=1).max()) if ok else float("inf"),
        "wall": wall,
        "failure": failure,
        **info,
    }


def run_moordyn(N: int, variant: str, V: float, t_end: float, p: dict, workdir: str, ref=None,
                ref_vmax=None) -> dict:
    """`ref`, `ref_vmax`: profile and largest node speed at t_end of the time-exact solution
    of the same semi-discretisation (None if unavailable)."""
    import cmoordyn
    import moordyn as md

    if ref_vmax is not None and math.isfinite(ref_vmax):
        vlimit = STABLE_OVER_REFERENCE * ref_vmax
    else:
        vlimit = STABLE_SPEED_FACTOR * max(V, p["phi"])
    if variant == "bare":
        candidates = [(C, 0.0) for C in MD_COURANTS]
        label = "moordyn RK2 BA=0"
    else:
        candidates = [(C, BA) for C in MD_DAMPED_COURANTS for BA in MD_BAS]
        label = "moordyn RK2 damped"
    tried = []
    chosen = None
    for C, BA in candidates:
        n = max(1, math.ceil(t_end * N / C - 1e-9))
        dtM = t_end / n
        r = moordyn_once(md, cmoordyn, workdir, N, dtM, n, BA, V)
        stable = r["failure"] is None and r["vmax"] <= vlimit
        tried.append({"courant": dtM * N, "BA": BA, "vmax": r["vmax"], "vmax_limit": vlimit,
                      "stable": bool(stable), "failure": r["failure"]})
        if stable:
            chosen = (C, BA, n, dtM, r)
            break
    if chosen is None:
        return {"method": label, "cells": N, "failure": "no stable configuration", "tried": tried}
    C, BA, n, dtM, r = chosen
    walls = []
    for _ in range(REPEATS):
        rr = moordyn_once(md, cmoordyn, workdir, N, dtM, n, BA, V)
        if rr["failure"] is not None or not np.array_equal(rr["P"], r["P"]):
            return {"method": label, "cells": N, "failure": "timed repeat differs from the stability run"}
        walls.append(rr["wall"])
    out = {
        "method": label,
        "cells": N,
        "dt": dtM,
        "courant": dtM * N,
        "BA": BA,
        "steps": n,
        "l1": l1_error(r["P"], t_end, V, p),
        **timing(walls),
        "vmax": r["vmax"],
        "max_abs_z": r["max_abs_z"],
        "scheme": r["scheme"],
        "moordyn_dtM": r["md_dt"],
        "moordyn_cfl": r["md_cfl"],
        "stability_search": tried,
        "input_file": moordyn_input(N, dtM, BA),
        "_profile": r["P"],
    }
    if ref is not None:
        out["dist_to_mol"] = l1_distance(r["P"], ref)
    return out


# --------------------------------------------------------------------------- cablesim
def run_cablesim(cells, V: float, t_end: float, workdir: str) -> dict:
    exe = os.environ.get("CABLESIM_BIN", "cablesim")
    jpath = os.path.join(workdir, "cablesim_peer.json")
    # One rung finer than the peers' finest, so that "time to the same error" can be
    # interpolated at the peers' most accurate point too.
    cells = tuple(cells) + (2 * max(cells),)
    cmd = [exe, "bench", "peer", "--cells", ",".join(str(c) for c in cells), "--speed", repr(V),
           "--t-end", repr(t_end), "--repeats", str(REPEATS), "--json", jpath]
    res = {"command": " ".join(cmd), "rows": []}
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=480)
    except FileNotFoundError:
        res["status"] = f"cablesim binary '{exe}' not found (set CABLESIM_BIN); cablesim rows skipped"
        return res
    except subprocess.TimeoutExpired:
        res["status"] = "cablesim bench peer timed out after 480 s; cablesim rows skipped"
        return res
    if proc.returncode != 0:
        msg = (proc.stderr or proc.stdout).strip().splitlines()[-3:] or ["(no output)"]
        res["status"] = (f"`cablesim bench peer` failed (exit {proc.returncode}): {' | '.join(msg)}; "
                         "cablesim rows skipped (is the `bench peer` command built yet?)")
        return res
    try:
        with open(jpath) as fh:
            raw = json.load(fh)
    except (OSError, ValueError) as e:
        res["status"] = f"could not read the cablesim JSON ({e}); rows skipped"
        return res
    for row in raw:
        l1 = row.get("l1", row.get("error"))
        r = {"method": str(row.get("method")), "cells": int(row.get("cells")), "dt": row.get("dt"),
             "l1": l1, "steps": row.get("steps")}
        if row.get("walls"):
            r.update(timing(row["walls"]))
        else:
            r["wall_seconds"] = row.get("wall_seconds")
        if row.get("failure"):
            r["failure"] = row["failure"]
        res["rows"].append(r)
    res["status"] = "ok"
    return res


# --------------------------------------------------------------------------- report
def good(r) -> bool:
    return (not r.get("failure") and r.get("l1") is not None and r.get("wall_seconds") is not None
            and np.isfinite(r["l1"]) and r["l1"] > 0 and r["wall_seconds"] > 0)


def time_at(target: float, rows) -> float | None:
    """Wall time a tool needs for L1 = target: log-log linear between neighbouring N."""
    pts = [(r["l1"], r["wall_seconds"]) for r in sorted(rows, key=lambda r: r["cells"]) if good(r)]
    for (e0, w0), (e1, w1) in zip(pts, pts[1:]):
        if min(e0, e1) <= target <= max(e0, e1):
            if e0 == e1:
                return min(w0, w1)
            s = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(w0) + s * (math.log(w1) - math.log(w0)))
    return None


def print_table(title: str, rows, extra=()):
    print(f"\n== {title} ==")
    head = f"{'N':>5} {'steps':>7} {'dt':>10} {'L1':>11} {'wall s':>10}"
    for name, _, w in extra:
        head += f" {name:>{w}}"
    print(head)
    for r in rows:
        if r.get("failure") and r.get("l1") is None:
            print(f"{r['cells']:>5}  FAILED: {r['failure']}")
            continue
        dt = r.get("dt")
        line = (f"{r['cells']:>5} {r.get('steps', float('nan')):>7} "
                f"{(f'{dt:.3e}' if dt else 'adaptive'):>10} {r['l1']:>11.4e} {r['wall_seconds']:>10.5f}")
        for _, fmt, w in extra:
            line += f" {fmt(r):>{w}}"
        print(line)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 25..200 only (under a minute)")
    ap.add_argument("--out", default=os.path.join("bench", "peers", "results.json"), help="JSON output path")
    ap.add_argument("--speed", type=float, default=0.5, help="end speed V (default 0.5)")
    ap.add_argument("--t-end", type=float, default=0.4, help="comparison time, < 1 (default 0.4)")
    args = ap.parse_args(argv)
    V, t_end = args.speed, args.t_end
    if not (0 < t_end < 1) or not (V > 0):
        ap.error("need V > 0 and 0 < t-end < 1 (the exact solution holds until t = 1)")
    cells = QUICK_CELLS if args.quick else FULL_CELLS
    p = exact_params(V)
    import moordyn  # noqa: F401  (fail early if missing)

    md_version = "2.7.2"
    try:
        from importlib.metadata import version

        md_version = version("moordyn")
    except Exception:
        pass
    print(f"Hooke transverse impact, V = {V}, t_end = {t_end}: lam1 = {p['lam1']:.6f}, "
          f"U = {p['U']:.6f}, theta = {p['theta_deg']:.3f} deg")
    print(f"N = {list(cells)}; {REPEATS} timed repeats (minimum); python {platform.python_version()}, "
          f"numpy {np.__version__}, scipy {scipy.__version__}, moordyn {md_version}, {os.cpu_count()} cpus")
    t_start = time.perf_counter()
    workdir = tempfile.mkdtemp(prefix="cablesim-peers-")
    try:
        # 1. scipy MOL (DOP853 doubles as the time-exact reference of the semi-discretisation)
        mol = {"RK45": [], "DOP853": []}
        for N in cells:
            for m in ("RK45", "DOP853"):
                mol[m].append(run_mol(N, m, V, t_end, p))
        refs = {r["cells"]: (r["_profile"], r["vmax"]) for r in mol["DOP853"] if "_profile" in r}
        for a, b in zip(mol["RK45"], mol["DOP853"]):
            if "_profile" in a and "_profile" in b:
                a["dist_to_dop853"] = l1_distance(a["_profile"], b["_profile"])
        # 2. MoorDyn
        md_rows = {"bare": [], "damped": []}
        for N in cells:
            for v in ("bare", "damped"):
                ref, ref_vmax = refs.get(N, (None, None))
                md_rows[v].append(run_moordyn(N, v, V, t_end, p, workdir, ref, ref_vmax))
        # 3. cablesim
        cs = run_cablesim(cells, V, t_end, workdir)
        log = os.path.join(workdir, "moordyn_console.log")
        md_log_errors = []
        if os.path.exists(log):
            with open(log, errors="replace") as fh:
                md_log_errors = sorted({l.strip() for l in fh if l.startswith("ERR")})[:10]
    finally:
        shutil.rmtree(workdir, ignore_errors=True)

    # ------------------------------------------------------------------ tables
    mdx = [("C=dt*N", lambda r: f"{r['courant']:.4g}", 7), ("BA", lambda r: f"{r['BA']:.0e}" if r["BA"] else "0", 6),
           ("vmax", lambda r: f"{r['vmax']:.3f}", 6), ("|md-MOL|", lambda r: f"{r.get('dist_to_mol', float('nan')):.1e}", 8)]
    print_table(f"MoorDyn {md_version}, RK2 (default), BA = 0, largest stable dtM", md_rows["bare"], mdx)
    print_table(f"MoorDyn {md_version}, RK2 (default), dtM = C*dS with C in {MD_DAMPED_COURANTS}, smallest stable BA",
                md_rows["damped"], mdx)
    print("   (|md-MOL| = L1 distance to the time-exact solution of the same semi-discretisation,"
          " i.e. MoorDyn's time error + damping effect; vmax = largest node speed, stable if"
          f" <= {STABLE_OVER_REFERENCE:.2f} x the time-exact solution's, or <="
          f" {STABLE_SPEED_FACTOR * max(V, p['phi']):.3f} without it)")
    molx = [("nfev", lambda r: str(r["nfev"]), 7)]
    print_table(f"scipy solve_ivp RK45 (rtol {MOL_RTOL:g}, atol {MOL_ATOL:g}), MOL mu = 0", mol["RK45"],
                molx + [("|RK45-DOP853|", lambda r: f"{r.get('dist_to_dop853', float('nan')):.1e}", 13)])
    print_table(f"scipy solve_ivp DOP853 (rtol {MOL_RTOL:g}, atol {MOL_ATOL:g}), MOL mu = 0", mol["DOP853"], molx)
    cs_methods = []
    if cs["status"] == "ok":
        for r in cs["rows"]:
            if r["method"] not in cs_methods:
                cs_methods.append(r["method"])
        for m in cs_methods:
            print_table(m, [r for r in cs["rows"] if r["method"] == m])
    else:
        print(f"\n== cablesim ==\n   {cs['status']}\n   command: {cs['command']}")

    # ------------------------------------------------------------------ time to the same L1
    others = [("scipy RK45", mol["RK45"]), ("scipy DOP853", mol["DOP853"])]
    others += [(m, [r for r in cs["rows"] if r["method"] == m]) for m in cs_methods]
    keys = "abcdefghijklmnop"
    same = {}
    print("\n== time to reach the same L1 error (ratio = MoorDyn wall / other wall; >1: other is faster) ==")
    for i, (name, _) in enumerate(others):
        print(f"   [{keys[i]}] {name}")
    for v, vname in (("bare", "MoorDyn RK2 BA=0"), ("damped", "MoorDyn RK2 damped")):
        print(f"-- targets: {vname} --")
        print(f"{'N':>5} {'target L1':>10} {'MD wall':>9} " + " ".join(f"{'[' + keys[i] + ']':>13}" for i in range(len(others))))
        same[v] = []
        for r in md_rows[v]:
            if not good(r):
                continue
            entry = {"cells": r["cells"], "target_l1": r["l1"], "moordyn_wall": r["wall_seconds"], "others": {}}
            cells_txt = []
            for name, rows in others:
                w = time_at(r["l1"], rows)
                if w is None:
                    entry["others"][name] = None
                    cells_txt.append(f"{'out of range':>13}")
                else:
                    entry["others"][name] = {"wall": w, "ratio": r["wall_seconds"] / w}
                    cells_txt.append(f"{r['wall_seconds'] / w:>13.3g}")
            same[v].append(entry)
            print(f"{r['cells']:>5} {r['l1']:>10.3e} {r['wall_seconds']:>9.5f} " + " ".join(cells_txt))
    if md_log_errors:
        print("MoorDyn console errors:", *md_log_errors, sep="\n   ")

    # ------------------------------------------------------------------ JSON
    def clean(rows):
        return [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]

    result = {
        "case": "hooke transverse impact (peer comparison)",
        "speed": V,
        "t_end": t_end,
        "quick": args.quick,
        "cells": list(cells),
        "exact": p,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "platform": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                     "moordyn": md_version, "cpus": os.cpu_count(), "machine": platform.machine()},
        "settings": {"repeats": REPEATS, "mol_rtol": MOL_RTOL, "mol_atol": MOL_ATOL, "md_courants": MD_COURANTS,
                     "md_damped_courants": MD_DAMPED_COURANTS, "md_stable_over_reference": STABLE_OVER_REFERENCE, "md_bas": MD_BAS,
                     "md_stable_speed_limit": STABLE_SPEED_FACTOR * max(V, p["phi"])},
        "moordyn": {"bare": clean(md_rows["bare"]), "damped": clean(md_rows["damped"]), "console_errors": md_log_errors},
        "scipy": {"RK45": clean(mol["RK45"]), "DOP853": clean(mol["DOP853"])},
        "cablesim": cs,
        "time_to_same_l1": same,
        "total_seconds": time.perf_counter() - t_start,
    }
    out = os.path.abspath(args.out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as fh:
        json.dump(result, fh, indent=1, default=float)
    print(f"\nwrote {out} (total {result['total_seconds']:.1f} s)")

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("matplotlib not installed: no plot")
        return 0
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    series = [("MoorDyn RK2 BA=0", md_rows["bare"]), ("MoorDyn RK2 damped", md_rows["damped"])] + others
    for name, rows in series:
        rr = [r for r in rows if good(r)]
        if rr:
            ax.loglog([r["wall_seconds"] for r in rr], [r["l1"] for r in rr], "o-", label=name)
    ax.set_xlabel("wall time of the time loop [s]")
    ax.set_ylabel(f"L1 profile error at t = {t_end}")
    ax.set_title(f"Hooke transverse impact, V = {V}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    png = os.path.splitext(out)[0] + ".png"
    fig.savefig(png, dpi=120, bbox_inches="tight")
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
