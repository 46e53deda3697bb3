"""Peer comparison: cablesim against MoorDyn (every time scheme it offers) and scipy's method of lines.

WHAT IT MEASURES
    The Hooke transverse impact, nondimensional: a string of unit reference length, EA = 1,
    mass per unit length 1 (wave speed 1), T = lam - 1, straight from (0,0) to (1,0) at rest;
    for t > 0 the end S = 0 moves with constant velocity (0, -V), the end S = 1 is fixed; no
    gravity, no fluid, inviscid.  Until t = 1 the exact solution is the self-similar one
    (kink at S = U t, longitudinal front at S = t).  Every tool's error is computed here, by
    one function: the L1 profile error at t_end (trapezoid rule over the N+1 nodes, node i at
    S = i/N, of |r_num(S) - r_exact(S)|).

    Tools and configurations (each a point in the error / time plane):
      * MoorDyn 2.7.2 (PyPI, MoorDyn-C through its Python API).  Every tScheme name of 2.7.2
        is probed (the list is read from the library's create_time_scheme: euler, leuler,
        heun, rk2, rk4, ab2..ab4, lab2..lab4, and the iterated semi-implicit beulerK,
        midpointK, acaK, wilsonK; unknown names silently fall back to RK2, which the probe
        detects from the scheme's reported name).  Each scheme that is stable somewhere is
        then swept over segments N x Courant C = dtM/dS and three axial damping forms:
        BA = 0, absolute BA > 0 and -zeta (a negative BA: MoorDyn sets BA = zeta dS sqrt(EA m),
        i.e. zeta/N here).  Damped runs are swept only at Courant numbers above the largest
        undamped-stable one (below it damping only adds error); for each (scheme, form, N, C)
        the smallest stable damping of the ladder is taken, then larger values while the
        error keeps falling.
      * scipy solve_ivp method of lines of exactly the same semi-discretisation (MoorDyn with
        BA = 0 and cablesim's spatial scheme are the same lumped-mass chain): DOP853 at
        rtol 1e-10 / atol 1e-12 is the time-exact reference (untimed; it also sets the
        stability bound below), and separately a competitor sweep over methods x rtol.
      * cablesim: the rows of `cablesim bench peer --json` (its internal timer around the
        stepping loop), and whole-process runs `cablesim run transverse-impact --law hooke
        ... --no-rrd --no-mcap --quiet` of each scheme in CABLESIM_SCHEMES (a scheme or a flag
        the binary rejects is skipped with a note), timed from here with time.perf_counter
        around subprocess.run, next to the run's own `wall_seconds` from its summary JSON.
        Their error comes from one extra untimed run that writes the final state to MCAP.

STABILITY
    A run is stable if it completes without MoorDyn's NaN error and its largest node speed at
    t_end is at most 5 % above that of the time-exact solution of the same semi-discretisation
    (the DOP853 reference).  The bound catches weak instabilities that have not blown up yet.

TIMING
    Search runs (stability, errors) are untimed.  The configurations kept are then timed in
    R rounds; in every round each configuration of every tool runs once, in a freshly
    shuffled order (seeded), so slow phases of a shared machine hit all tools alike.  Every
    row reports the median, min, max and quartiles of its repeats; comparisons use medians.
    MoorDyn is timed two ways: "as is", one Python md.Step call per time step (the coupling
    loop a user writes; coupled end x = (0, -V t_k), xd = (0, -V)), and "one call", a single
    md.Step over [0, t_end] in which MoorDyn substeps at dtM itself (the coupled point is
    extrapolated linearly, exact for this motion; the final state equals the per-step loop's
    to 2e-16).  The Python overhead per md.Step call is measured separately (a 1-segment
    line, Euler, 20,000 calls) and reported.  Create/Init/Close are not timed.  Pruning
    before timing: within one MoorDyn family (scheme + damping form) a configuration whose
    error and node-steps are both no better than another's is dropped (the cost per
    node-step is the family's); across families, one that another configuration beats with
    no larger error in under a third of the (untimed, one-call) search run's time.

EQUAL-ERROR SPEED RATIO
    Target error: the smallest L1 error MoorDyn RK4 with BA = 0 reaches at 800 segments
    (over its Courant ladder); in --quick mode (no 800) the largest N swept instead, and the
    JSON says so.  For each side the fastest measured configuration (median) with L1 <= the
    target; no interpolation.  Reported against MoorDyn as is and in one call, for cablesim
    whole-process time and for its internal timer.

HOW TO RUN (from the repository root; one command, writes everything)
    CABLESIM_BIN=$CARGO_TARGET_DIR/release/cablesim \\
        $HOME/.cache/cablesim-venv/bin/python bench/peers/compare.py [--quick]
    writes bench/results/peers.json (--quick: bench/results/peers-quick.json) and the chart
    beside it (same stem, .png).  --plot-only JSON redraws the chart from a JSON file.
    --repeats R (default 7; quick 3), --out PATH, --speed V (0.5), --t-end T (0.4, < 1).
    CABLESIM_SCHEMES (default "paper,generalized-alpha,leapfrog") names the schemes of the
    whole-process runs.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import platform
import random
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

# --------------------------------------------------------------------------- settings
PROFILES = {
    "full": {
        "cells": (25, 50, 100, 200, 400, 800, 1600),
        "probe_cells": 200,
        "repeats": 7,
        "mol_methods": ("RK45", "DOP853", "LSODA"),
        "mol_rtols": (1e-3, 1e-4, 1e-5, 1e-6, 1e-8),
        "lsoda_max_cells": 400,
        "md_courants": (2.0, 1.7, 1.4, 1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125, 0.088, 0.0625, 0.044, 0.03125),
        "md_damped_courants": (2.0, 1.4, 1.0, 0.7, 0.5, 0.35, 0.25, 0.125, 0.0625),
        "md_bas": (1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2),
        "md_zetas": (0.03, 0.1, 0.3, 1.0, 3.0),
    },
    "quick": {
        "cells": (50, 100, 200),
        "probe_cells": 100,
        "repeats": 3,
        "mol_methods": ("RK45", "DOP853", "LSODA"),
        "mol_rtols": (1e-3, 1e-6),
        "lsoda_max_cells": 50,
        "md_courants": (1.4, 1.0, 0.5, 0.25, 0.125, 0.0625),
        "md_damped_courants": (1.4, 1.0, 0.5, 0.25),
        "md_bas": (1e-4, 1e-3, 1e-2),
        "md_zetas": (0.1, 1.0),
    },
}
# Every name MoorDyn 2.7.2's create_time_scheme knows (from the library's strings and the
# MoorDyn source), the iterated semi-implicit ones with a few iteration counts.
MD_SCHEMES = ("euler", "leuler", "heun", "rk2", "rk4", "ab2", "ab3", "ab4", "lab2", "lab3", "lab4",
              "midpoint2", "midpoint4", "beuler4", "aca4", "aca8", "wilson4")
# Local-time-step variants: on one line with one segment length they are the same scheme as
# their global counterparts (probed to show it, not swept).
MD_SAME_AS = {"leuler": "euler", "lab2": "ab2", "lab3": "ab3", "lab4": "ab4"}
STABLE_OVER_REFERENCE = 1.05
REF_RTOL, REF_ATOL = 1e-10, 1e-12
# cablesim whole-process runs: scheme -> Courant numbers dt/dS
CS_COURANTS = {"paper": (0.25, 0.5), "generalized-alpha": (0.5, 1.0, 2.0), "leapfrog": (0.5, 0.9, 1.0)}
CS_TOL = 1e-7
SEED = 14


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


def stats(walls) -> dict:
    """Median and spread of the timed repeats (seconds)."""
    w = np.asarray(walls, dtype=float)
    q1, med, q3 = np.percentile(w, [25, 50, 75])
    return {"median": float(med), "min": float(w.min()), "max": float(w.max()), "q1": float(q1), "q3": float(q3),
            "n": int(w.size), "walls": [float(x) for x in w]}


def git_state(root: str) -> dict:
    def git(*a):
        r = subprocess.run(["git", "-C", root, *a], capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else None

    status = git("status", "--porcelain")
    return {"commit": git("rev-parse", "HEAD"), "branch": git("rev-parse", "--abbrev-ref", "HEAD"),
            "dirty": bool(status) if status is not None else None,
            "dirty_files": status.splitlines()[:20] if status else []}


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


def mol_solve(N: int, V: float, t_end: float, method: str, rtol: float, atol: float):
    rhs = mol_rhs(N, V)
    y0 = mol_initial(N)

    def go():
        return solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol, t_eval=[t_end])

    return go


def mol_result(sol, N: int, V: float, t_end: float, p: dict) -> dict:
    if not sol.success:
        return {"failure": str(sol.message)}
    P = mol_profile(sol.y[:, -1], N, V, t_end)
    M = N - 1
    vel = sol.y[2 * M:, -1].reshape(2, M)
    vmax = max(V, float(np.sqrt(vel[0] ** 2 + vel[1] ** 2).max()))
    return {"l1": l1_error(P, t_end, V, p), "nfev": int(sol.nfev), "vmax": vmax, "_profile": P}


def mol_reference(cells, V, t_end, p) -> dict:
    """The time-exact solution of the semi-discretisation, per N (untimed)."""
    out = {}
    for N in cells:
        t0 = time.perf_counter()
        r = mol_result(mol_solve(N, V, t_end, "DOP853", REF_RTOL, REF_ATOL)(), N, V, t_end, p)
        r["seconds"] = time.perf_counter() - t0
        out[N] = r
    return out


# --------------------------------------------------------------------------- MoorDyn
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


def moordyn_input(N: int, dtM: float, BA: float, scheme: str) -> str:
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
{scheme}   tScheme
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


def md_ba(form: str, value: float) -> float:
    """The BA column: 0, an absolute BA, or -zeta."""
    return {"none": 0.0, "BA": value, "zeta": -value}[form]


class MoorDyn:
    """Runs of one MoorDyn line; console output goes to a log file."""

    def __init__(self, workdir: str, V: float, t_end: float, p: dict, refs: dict):
        import cmoordyn
        import moordyn

        self.md, self.cmd = moordyn, cmoordyn
        self.workdir, self.V, self.t_end, self.p, self.refs = workdir, V, t_end, p, refs
        self.log = os.path.join(workdir, "moordyn_console.log")

    def steps(self, N: int, C: float) -> tuple[int, float]:
        n = max(1, math.ceil(self.t_end * N / C - 1e-9))
        return n, self.t_end / n

    def run(self, scheme: str, N: int, C: float, BA: float, mode: str = "one-call") -> dict:
        """One run; `mode` "per-step" (a Python md.Step per time step) or "one-call"."""
        md, V = self.md, self.V
        n, dtM = self.steps(N, C)
        path = os.path.join(self.workdir, f"line_{scheme}_N{N}.txt")
        with open(path, "w") as fh:
            fh.write(moordyn_input(N, dtM, BA, scheme))
        with quiet_fds(self.log):
            system = md.Create(path)
            md.Init(system, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        failure = None
        try:
            label = self.cmd.get_tscheme(system)
            line = md.GetLine(system, 1)
            xd = [0.0, -V, 0.0]
            with quiet_fds(self.log):
                t0 = time.perf_counter()
                try:
                    if mode == "per-step":
                        for k in range(n):
                            tk = k * dtM
                            md.Step(system, [0.0, -V * tk, 0.0], xd, tk, dtM)
                    else:
                        md.Step(system, [0.0, 0.0, 0.0], xd, 0.0, self.t_end)
                except RuntimeError as e:  # MoorDyn raises on NaN states
                    failure = f"MoorDyn error: {str(e)[:80]}"
                wall = time.perf_counter() - t0
            try:
                P = np.array([md.GetLineNodePos(line, i) for i in range(N + 1)])
                Vn = np.array([md.GetLineNodeVel(line, i) for i in range(N + 1)])
            except RuntimeError as e:
                failure = failure or f"reading the state: {e}"
                P = Vn = np.full((N + 1, 3), np.nan)
        finally:
            with quiet_fds(self.log):
                md.Close(system)
        with np.errstate(over="ignore", invalid="ignore"):  # blown-up runs: huge finite states
            finite = bool(np.all(np.isfinite(P)) and np.all(np.isfinite(Vn)))
            vmax = float(np.linalg.norm(Vn, axis=1).max()) if finite else float("inf")
            finite = finite and math.isfinite(vmax)
        ref = self.refs.get(N, {})
        vlimit = STABLE_OVER_REFERENCE * ref["vmax"] if "vmax" in ref else STABLE_OVER_REFERENCE * 1.5 * max(V, self.p["phi"])
        out = {"scheme_name": label, "cells": N, "courant": dtM * N, "dt": dtM, "steps": n, "BA": BA,
               "wall": wall, "vmax": vmax, "vmax_limit": vlimit, "failure": failure}
        out["stable"] = failure is None and finite and vmax <= vlimit
        if finite:
            out["l1"] = l1_error(P[:, :2], self.t_end, V, self.p)
            out["max_abs_z"] = float(np.abs(P[:, 2]).max())
            if "_profile" in ref:
                out["dist_to_reference"] = l1_distance(P[:, :2], ref["_profile"])
        return out

    def call_overhead(self, calls: int = 20000) -> dict:
        """Seconds per md.Step call on a 1-segment line with Euler at a tiny step."""
        md = self.md
        path = os.path.join(self.workdir, "overhead.txt")
        dt = 1e-4
        with open(path, "w") as fh:
            fh.write(moordyn_input(1, dt, 0.0, "euler"))
        with quiet_fds(self.log):
            system = md.Create(path)
            md.Init(system, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        xd = [0.0, -self.V * 1e-3, 0.0]
        t0 = time.perf_counter()
        for k in range(calls):
            md.Step(system, [0.0, -self.V * 1e-3 * k * dt, 0.0], xd, k * dt, dt)
        per = (time.perf_counter() - t0) / calls
        with quiet_fds(self.log):
            md.Close(system)
        return {"seconds_per_call": per, "calls": calls,
                "how": "1 segment, euler, dt 1e-4, end speed 5e-4: md.Step's Python + C call cost with "
                       "almost no work inside"}


def md_probe(m: MoorDyn, N: int, prof: dict) -> dict:
    """Every scheme name at BA = 0 over the Courant ladder at one N: stability evidence."""
    out = {}
    for name in MD_SCHEMES:
        rows = []
        for C in prof["md_courants"]:
            r = m.run(name, N, C, 0.0)
            rows.append({k: r.get(k) for k in ("courant", "steps", "l1", "vmax", "vmax_limit", "stable", "failure",
                                               "scheme_name")})
        label = rows[0]["scheme_name"]
        fallback = name not in ("rk2",) and label == "2nd order Runge-Kutta"
        stable = [r["courant"] for r in rows if r["stable"]]
        out[name] = {"scheme_name": label, "falls_back_to_rk2": fallback, "runs": rows,
                     "largest_stable_courant": max(stable) if stable else None,
                     "same_as": MD_SAME_AS.get(name)}
    return out


def md_family_sweep(m: MoorDyn, scheme: str, cells, undamped_only: bool, prof: dict) -> list[dict]:
    """Stable configurations of one scheme over N x Courant x damping form (untimed)."""
    found = []
    for N in cells:
        # BA = 0: descend the Courant ladder; stop once the error no longer falls by 2 %
        best_c = None
        prev = None
        for C in prof["md_courants"]:
            r = m.run(scheme, N, C, 0.0)
            if not r["stable"]:
                if best_c is not None:
                    break  # a smaller C that is unstable after a stable one: stop (rare)
                continue
            r["form"], r["damping"] = "none", 0.0
            found.append(r)
            if best_c is None:
                best_c = r["courant"]
            if prev is not None and r["l1"] > 0.98 * prev:
                break
            prev = r["l1"]
        if undamped_only:
            continue
        # damped: Courant numbers above the largest undamped-stable one (and at it)
        cmax = best_c if best_c is not None else 0.0
        for form, ladder in (("BA", prof["md_bas"]), ("zeta", prof["md_zetas"])):
            for C in prof["md_damped_courants"]:
                if C < cmax - 1e-12:
                    continue
                last = None
                for value in ladder:
                    r = m.run(scheme, N, C, md_ba(form, value))
                    if not r["stable"]:
                        if last is not None:
                            break
                        continue
                    if last is not None and r["l1"] >= last["l1"]:
                        break
                    r["form"], r["damping"] = form, value
                    found.append(r)
                    last = r
    return found


def prune_family(rows: list[dict]) -> list[dict]:
    """Drop configurations with error and node-steps both no better than another's (same family)."""
    keep = []
    for r in rows:
        cost = r["steps"] * r["cells"]
        dominated = any((o is not r) and o["l1"] <= r["l1"] and o["steps"] * o["cells"] <= cost
                        and (o["l1"] < r["l1"] or o["steps"] * o["cells"] < cost) for o in rows)
        if not dominated:
            keep.append(r)
    return keep


def prune_across(rows: list[dict], margin: float = 3.0) -> list[dict]:
    """Drop configurations that another MoorDyn configuration (any family) beats clearly: no larger
    error in less than 1/margin of the untimed search run's wall time (one call, no Python).  The
    margin is well above this machine's timing noise, so nothing that could be on a front is lost."""
    return [r for r in rows
            if not any(o["l1"] <= r["l1"] and o["wall"] * margin < r["wall"] for o in rows if o is not r)]


# --------------------------------------------------------------------------- cablesim
class Cablesim:
    def __init__(self, exe: str, workdir: str, V: float, t_end: float, p: dict):
        self.exe, self.workdir, self.V, self.t_end, self.p = exe, workdir, V, t_end, p
        self.notes = []

    def version(self) -> str | None:
        try:
            r = subprocess.run([self.exe, "--version"], capture_output=True, text=True, timeout=60)
        except (FileNotFoundError, PermissionError) as e:
            self.notes.append(f"cablesim binary '{self.exe}' not runnable ({e}); cablesim skipped (set CABLESIM_BIN)")
            return None
        return r.stdout.strip() if r.returncode == 0 else None

    # ---- bench peer rows (internal timer)
    def bench_peer(self, cells, repeats: int = 1) -> dict:
        jpath = os.path.join(self.workdir, "cablesim_peer.json")
        cmd = [self.exe, "bench", "peer", "--cells", ",".join(str(c) for c in cells), "--speed", repr(self.V),
               "--t-end", repr(self.t_end), "--repeats", str(repeats), "--tol", repr(CS_TOL), "--json", jpath]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip().splitlines()[-3:] or ["(no output)"]
            return {"command": " ".join(cmd), "failure": f"exit {proc.returncode}: {' | '.join(msg)}"}
        with open(jpath) as fh:
            return {"command": " ".join(cmd), "rows": json.load(fh)}

    # ---- whole-process runs
    def run_args(self, scheme: str, N: int, C: float) -> tuple[list[str], int | None]:
        """`cablesim run` arguments of one configuration (no output flags) and its step count."""
        args = ["run", "transverse-impact", "--law", "hooke", "--cells", str(N), "--speed", repr(self.V),
                "--scheme", scheme, "--tol", repr(CS_TOL), "--no-loops"]
        if scheme == "leapfrog":
            # dt from the scheme's own stability limit: --courant C; t_end rounded by cablesim
            return args + ["--mu", "0", "--courant", repr(C), "--t-end", repr(self.t_end)], None
        n = max(1, math.ceil(self.t_end * N / C - 1e-9))
        mu = 0.125 / N if scheme == "paper" else 0.0  # as `bench peer`: the paper's scheme needs its viscosity
        return args + ["--mu", repr(mu), "--dt", repr(self.t_end / n), "--steps", str(n)], n

    def accepts(self, scheme: str) -> str | None:
        """None if the binary accepts the scheme (and its flags), else its message."""
        args, _ = self.run_args(scheme, 50, CS_COURANTS.get(scheme, (1.0,))[0])
        r = subprocess.run([self.exe, *args, "--print-scene"], capture_output=True, text=True, timeout=60)
        if r.returncode == 0:
            return None
        return (r.stderr or r.stdout).strip().splitlines()[0] if (r.stderr or r.stdout).strip() else f"exit {r.returncode}"

    def final_state(self, scheme: str, N: int, C: float) -> dict:
        """An untimed run that writes the final state to MCAP: the error (computed here) and cablesim's own."""
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory

        args, n = self.run_args(scheme, N, C)
        name = f"probe_{scheme}_{N}_{C}"
        cmd = [self.exe, *args, "--no-rrd", "--quiet", "--out", self.workdir, "--name", name,
               "--log-every", str(n if n else 10**9), "--flush-every", "3600"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0:
            return {"failure": f"exit {proc.returncode}: {(proc.stderr or proc.stdout).strip()[-200:]}"}
        last = None
        with open(os.path.join(self.workdir, name + ".mcap"), "rb") as fh:
            for _, _, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=["/cable/state"]):
                if last is None or msg.step >= last.step:
                    last = msg
        with open(os.path.join(self.workdir, name + ".summary.json")) as fh:
            summ = json.load(fh)
        P = np.stack([np.asarray(last.x), np.asarray(last.y)], axis=1)
        return {"l1": l1_error(P, last.time, self.V, self.p), "l1_cablesim": float(last.reference_l1),
                "final_time": float(last.time), "steps": int(summ["steps"]), "dt": summ["config"]["numerics"]["dt"],
                "status": summ["status"], "inner_iterations_mean": summ.get("inner_iterations_mean")}

    def timed_run(self, scheme: str, N: int, C: float, k: int) -> dict:
        """One whole-process run, timed around subprocess.run; the run's own wall_seconds beside it."""
        args, _ = self.run_args(scheme, N, C)
        spath = os.path.join(self.workdir, f"t_{scheme}_{N}_{C}_{k}.summary.json")
        cmd = [self.exe, *args, "--no-rrd", "--no-mcap", "--quiet", "--out", self.workdir, "--name", "timed",
               "--summary", spath]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"cablesim run failed (exit {proc.returncode}): {proc.stderr.decode()[-200:]}")
        with open(spath) as fh:
            internal = json.load(fh)["wall_seconds"]
        os.remove(spath)
        return {"process": wall, "internal": internal}

    def process_floor(self) -> float:
        t0 = time.perf_counter()
        subprocess.run([self.exe, "--version"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


# --------------------------------------------------------------------------- analysis
def pareto(points: list[dict], time_key: str = "time") -> list[dict]:
    """The points no other point beats in both error and (median) time, by increasing time."""
    pts = sorted((q for q in points if q.get("l1") is not None and q.get(time_key) is not None),
                 key=lambda q: (q[time_key], q["l1"]))
    front, best = [], math.inf
    for q in pts:
        if q["l1"] < best:
            front.append(q)
            best = q["l1"]
    return front


def fastest_at(points: list[dict], target: float, time_key: str = "time") -> dict | None:
    ok = [q for q in points if q.get("l1") is not None and q["l1"] <= target and q.get(time_key) is not None]
    return min(ok, key=lambda q: q[time_key]) if ok else None


def short(q: dict | None) -> dict | None:
    if q is None:
        return None
    keys = ("tool", "family", "label", "cells", "courant", "form", "damping", "l1", "time", "time_one_call",
            "time_internal", "steps")
    return {k: q[k] for k in keys if k in q}


# --------------------------------------------------------------------------- chart
def plot(result: dict, png: str) -> str | None:
    try:
        import matplotlib
    except ImportError:
        print("matplotlib not installed: no chart")
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 7))
    styles = {"moordyn": ("o", "-"), "scipy": ("s", "--"), "cablesim": ("D", "-"), "cablesim-internal": ("d", ":")}
    cmap = plt.get_cmap("tab20")
    k = 0
    for fam in result["families"]:
        pts = [q for q in result["points"] if q["family"] == fam["family"]]
        if not pts:
            continue
        marker, ls = styles.get(fam["tool"], ("x", "-"))
        color = cmap(k % 20)
        k += 1
        ax.loglog([q["time"] for q in pts], [q["l1"] for q in pts], marker, ms=3, alpha=0.35, color=color,
                  linestyle="none")
        front = pareto(pts)
        ax.loglog([q["time"] for q in front], [q["l1"] for q in front], marker=marker, ms=5, linestyle=ls,
                  color=color, label=fam["family"] + (f" (N {min(q['cells'] for q in front)}-"
                                                      f"{max(q['cells'] for q in front)})" if front else ""))
    ratio = result.get("equal_error")
    if ratio and ratio.get("target_l1"):
        ax.axhline(ratio["target_l1"], color="grey", lw=0.8, ls=":")
        ax.text(ax.get_xlim()[0] * 1.1, ratio["target_l1"] * 1.05, ratio.get("target_label", ""), fontsize=7,
                color="grey")
    ax.set_xlabel("wall time [s]: median of the interleaved repeats (MoorDyn: the faster of its per-step loop and "
                  "one call; cablesim run: whole process)", fontsize=8)
    ax.set_ylabel(f"L1 profile error at t = {result['t_end']} against the exact solution")
    git = result.get("git", {})
    ax.set_title(f"Hooke transverse impact, V = {result['speed']}: error against time, lines = Pareto fronts\n"
                 f"cablesim {(git.get('commit') or '?')[:10]}{' (dirty)' if git.get('dirty') else ''}, "
                 f"{result['date']}{', quick profile' if result.get('quick') else ''}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(png, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return png


# --------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 50..200, 3 repeats (CI speed, under 2 minutes)")
    ap.add_argument("--out", help="JSON output (default bench/results/peers.json, --quick: peers-quick.json)")
    ap.add_argument("--repeats", type=int, help="timed repeats per configuration (default 7, quick 3)")
    ap.add_argument("--speed", type=float, default=0.5, help="end speed V (default 0.5)")
    ap.add_argument("--t-end", type=float, default=0.4, help="comparison time, < 1 (default 0.4)")
    ap.add_argument("--cells", help="override the profile's segment ladder, e.g. 400,800,1600")
    ap.add_argument("--plot-only", metavar="JSON", help="redraw the chart of a results JSON and exit")
    args = ap.parse_args(argv)
    if args.plot_only:
        with open(args.plot_only) as fh:
            res = json.load(fh)
        print("wrote", plot(res, os.path.splitext(args.plot_only)[0] + ".png"))
        return 0
    V, t_end = args.speed, args.t_end
    if not (0 < t_end < 1) or not (V > 0):
        ap.error("need V > 0 and 0 < t-end < 1 (the exact solution holds until t = 1)")
    prof = PROFILES["quick" if args.quick else "full"]
    repeats = args.repeats or prof["repeats"]
    if repeats < 1:
        ap.error("--repeats must be >= 1")
    cells = tuple(int(c) for c in args.cells.split(",")) if args.cells else prof["cells"]
    if any(c < 2 for c in cells):
        ap.error("--cells: every N must be >= 2")
    root = os.path.realpath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", ".."))
    out = os.path.abspath(args.out or os.path.join(root, "bench", "results",
                                                   "peers-quick.json" if args.quick else "peers.json"))
    p = exact_params(V)
    from importlib.metadata import version

    versions = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                "moordyn": version("moordyn")}
    t_start = time.perf_counter()
    print(f"Hooke transverse impact, V = {V}, t_end = {t_end}: lam1 = {p['lam1']:.6f}, U = {p['U']:.6f}; "
          f"N = {list(cells)}, {repeats} interleaved repeats; {versions}")
    workdir = tempfile.mkdtemp(prefix="cablesim-peers-")
    notes = []
    try:
        # 1. time-exact reference of the semi-discretisation
        refs = mol_reference(sorted(set(cells) | {prof["probe_cells"]}), V, t_end, p)
        print(f"[{time.perf_counter() - t_start:6.1f} s] reference (DOP853 rtol {REF_RTOL:g}): "
              + ", ".join(f"N {N}: {r['l1']:.3e}" for N, r in sorted(refs.items()) if "l1" in r))
        # 2. MoorDyn: probe every scheme, then sweep the stable ones
        m = MoorDyn(workdir, V, t_end, p, refs)
        probe = md_probe(m, prof["probe_cells"], prof)
        print(f"[{time.perf_counter() - t_start:6.1f} s] MoorDyn probe at N = {prof['probe_cells']}, BA = 0:")
        for name, pr in probe.items():
            print(f"   {name:10s} {pr['scheme_name']:45s} largest stable Courant: {pr['largest_stable_courant']}"
                  + ("  (falls back to RK2)" if pr["falls_back_to_rk2"] else "")
                  + (f"  (= {pr['same_as']} on one line)" if pr["same_as"] else ""))
        md_rows = {}
        explicit = ("euler", "heun", "rk2", "rk4", "ab2", "ab3", "ab4")
        for name, pr in probe.items():
            if pr["falls_back_to_rk2"] or pr["same_as"]:
                continue
            if name not in explicit and pr["largest_stable_courant"] is None:
                continue  # a semi-implicit scheme unstable at every Courant number undamped
            rows = md_family_sweep(m, name, cells, undamped_only=name not in explicit, prof=prof)
            md_rows[name] = rows
            print(f"[{time.perf_counter() - t_start:6.1f} s] MoorDyn {name}: {len(rows)} stable configurations")
        candidates = []
        for name, rows in md_rows.items():
            for form in ("none", "BA", "zeta"):
                fam = [r for r in rows if r["form"] == form and r.get("l1") is not None]
                kept = prune_family(fam)
                for r in kept:
                    r["family"] = f"MoorDyn {name.upper()} " + {"none": "BA=0", "BA": "BA>0", "zeta": "-zeta"}[form]
                    r["scheme"] = name
                candidates += kept
        n_family = len(candidates)
        candidates = prune_across(candidates)
        print(f"   {len(candidates)} MoorDyn configurations to time ({n_family} after pruning within families)")
        # 3. scipy competitor sweep (untimed first solve: error, success)
        mol_cands = []
        for method in prof["mol_methods"]:
            for rtol in prof["mol_rtols"]:
                for N in cells:
                    if method == "LSODA" and N > prof["lsoda_max_cells"]:
                        continue
                    go = mol_solve(N, V, t_end, method, rtol, rtol * 1e-2)
                    r = mol_result(go(), N, V, t_end, p)
                    r.update({"method": method, "rtol": rtol, "atol": rtol * 1e-2, "cells": N, "_go": go})
                    if "_profile" in r and "_profile" in refs.get(N, {}):
                        r["dist_to_reference"] = l1_distance(r["_profile"], refs[N]["_profile"])
                    mol_cands.append(r)
        print(f"[{time.perf_counter() - t_start:6.1f} s] scipy: {len(mol_cands)} configurations")
        # 4. cablesim
        exe = os.environ.get("CABLESIM_BIN", "cablesim")
        cs = Cablesim(exe, workdir, V, t_end, p)
        cs_version = cs.version()
        cs_cells = tuple(cells) + (2 * max(cells),)
        cs_cands, cs_skipped = [], {}
        peer_ok = False
        if cs_version:
            first = cs.bench_peer(cs_cells, 1)
            peer_ok = "rows" in first
            if not peer_ok:
                notes.append(f"`cablesim bench peer` failed: {first['failure']}")
            schemes = [s.strip() for s in os.environ.get("CABLESIM_SCHEMES", "paper,generalized-alpha,leapfrog").split(",")
                       if s.strip()]
            for scheme in schemes:
                why = cs.accepts(scheme)
                if why:
                    cs_skipped[scheme] = why
                    print(f"   note: cablesim rejects scheme '{scheme}' ({why}); skipped")
                    continue
                for C in CS_COURANTS.get(scheme, (0.5, 1.0)):
                    for N in cs_cells:
                        r = cs.final_state(scheme, N, C)
                        r.update({"scheme": scheme, "cells": N, "courant": C})
                        cs_cands.append(r)
            print(f"[{time.perf_counter() - t_start:6.1f} s] cablesim {cs_version}: {len(cs_cands)} whole-process "
                  f"configurations, bench peer {'ok' if peer_ok else 'failed'}")
        else:
            notes += cs.notes

        # 5. the timed rounds, interleaved across tools
        items = []
        for i, r in enumerate(candidates):
            for mode in ("per-step", "one-call"):
                items.append((("md", i, mode),
                              (lambda r=r, mode=mode: m.run(r["scheme"], r["cells"], r["courant"], r["BA"], mode)["wall"])))
        for i, r in enumerate(mol_cands):
            if "l1" in r:
                def go_t(go=r["_go"]):
                    t0 = time.perf_counter()
                    go()
                    return time.perf_counter() - t0
                items.append((("mol", i), go_t))
        for i, r in enumerate(cs_cands):
            if "l1" in r:
                items.append((("cs", i), (lambda r=r, k=i: cs.timed_run(r["scheme"], r["cells"], r["courant"], k))))
        if peer_ok:
            items.append((("peer",), (lambda: cs.bench_peer(cs_cells, 1))))
            items.append((("floor",), cs.process_floor))
        items.append((("overhead",), (lambda: m.call_overhead()["seconds_per_call"])))
        samples = {key: [] for key, _ in items}
        rng = random.Random(SEED)
        for k in range(repeats):
            order = list(items)
            rng.shuffle(order)
            t_round = time.perf_counter()
            for key, fn in order:
                samples[key].append(fn())
            print(f"[{time.perf_counter() - t_start:6.1f} s] round {k + 1}/{repeats}: {len(order)} timed runs in "
                  f"{time.perf_counter() - t_round:.1f} s")
        with open(m.log, errors="replace") as fh:
            md_log_errors = sorted({ln.strip() for ln in fh if ln.startswith("ERR")})[:10]
    finally:
        shutil.rmtree(workdir, ignore_errors=True)

    # ------------------------------------------------------------------ points
    points, families = [], []

    def family(name, tool, **kw):
        if not any(f["family"] == name for f in families):
            families.append({"family": name, "tool": tool, **kw})

    overhead = stats(samples[("overhead",)])
    for i, r in enumerate(candidates):
        asis, one = stats(samples[("md", i, "per-step")]), stats(samples[("md", i, "one-call")])
        family(r["family"], "moordyn", scheme=r["scheme"], scheme_name=r["scheme_name"], form=r["form"])
        points.append({"tool": "moordyn", "family": r["family"], "cells": r["cells"], "courant": r["courant"],
                       "dt": r["dt"], "steps": r["steps"], "form": r["form"], "damping": r["damping"], "BA": r["BA"],
                       "l1": r["l1"], "vmax": r["vmax"], "vmax_limit": r["vmax_limit"],
                       "dist_to_reference": r.get("dist_to_reference"),
                       "time": min(asis["median"], one["median"]), "time_as_is": asis["median"],
                       "time_one_call": one["median"], "as_is": asis, "one_call": one,
                       "python_overhead_estimate": r["steps"] * overhead["median"]})
    for i, r in enumerate(mol_cands):
        fam = f"scipy {r['method']}"
        family(fam, "scipy", method=r["method"])
        if "l1" not in r:
            points.append({"tool": "scipy", "family": fam, "cells": r["cells"], "rtol": r["rtol"], "failure": r["failure"]})
            continue
        st = stats(samples[("mol", i)])
        points.append({"tool": "scipy", "family": fam, "cells": r["cells"], "rtol": r["rtol"], "atol": r["atol"],
                       "nfev": r["nfev"], "l1": r["l1"], "vmax": r["vmax"], "dist_to_reference": r.get("dist_to_reference"),
                       "time": st["median"], "timing": st})
    for i, r in enumerate(cs_cands):
        fam = f"cablesim run {r['scheme']} Cn {r['courant']:g}"
        family(fam, "cablesim", scheme=r["scheme"], courant=r["courant"])
        if "l1" not in r:
            points.append({"tool": "cablesim", "family": fam, "cells": r["cells"], "failure": r["failure"]})
            continue
        proc = stats([s["process"] for s in samples[("cs", i)]])
        internal = stats([s["internal"] for s in samples[("cs", i)]])
        points.append({"tool": "cablesim", "family": fam, "cells": r["cells"], "courant": r["courant"], "dt": r["dt"],
                       "steps": r["steps"], "final_time": r["final_time"], "l1": r["l1"],
                       "l1_cablesim": r["l1_cablesim"], "inner_iterations_mean": r["inner_iterations_mean"],
                       "time": proc["median"], "time_internal": internal["median"], "process": proc,
                       "internal": internal})
    if peer_ok:
        by = {}
        for res in samples[("peer",)]:
            for row in res.get("rows", []):
                by.setdefault((row["method"], row["cells"]), []).append(row)
        for (method, N), rows in by.items():
            if any(r.get("failure") for r in rows):
                continue
            fam = f"{method} (bench peer, internal timer)"
            family(fam, "cablesim-internal")
            st = stats([r["wall_seconds"] for r in rows])
            points.append({"tool": "cablesim-internal", "family": fam, "cells": N, "dt": rows[0]["dt"],
                           "steps": rows[0]["steps"], "l1": rows[0]["l1"], "time": st["median"], "timing": st})
    floor = stats(samples[("floor",)]) if ("floor",) in samples else None

    # ------------------------------------------------------------------ fronts and the equal-error ratio
    for f in families:
        f["pareto"] = [short(q) for q in pareto([q for q in points if q["family"] == f["family"]])]
    md_pts = [q for q in points if q["tool"] == "moordyn"]
    cs_pts = [q for q in points if q["tool"] == "cablesim"]
    target_n = 800 if 800 in cells else max(cells)
    rk4 = [r for r in md_rows.get("rk4", []) if r["form"] == "none" and r["cells"] == target_n]
    equal = {"target_cells": target_n, "target_label": None, "target_l1": None}
    if rk4:
        best = min(rk4, key=lambda r: r["l1"])
        equal.update({"target_l1": best["l1"], "target_courant": best["courant"],
                      "target_label": f"MoorDyn RK4 BA=0, {target_n} segments, Courant {best['courant']:.3g}: "
                                      f"L1 {best['l1']:.3e}"})
        md_best = fastest_at(md_pts, best["l1"])
        md_best_asis = fastest_at(md_pts, best["l1"], "time_as_is")
        cs_best = fastest_at(cs_pts, best["l1"])
        cs_best_int = fastest_at(cs_pts, best["l1"], "time_internal")
        equal.update({"moordyn_fastest": short(md_best), "moordyn_fastest_as_is": short(md_best_asis),
                      "cablesim_fastest": short(cs_best), "cablesim_fastest_internal": short(cs_best_int)})
        if md_best and cs_best:
            equal["ratio_whole_process"] = md_best["time"] / cs_best["time"]
            equal["ratio_whole_process_vs_md_as_is"] = md_best_asis["time_as_is"] / cs_best["time"]
            equal["ratio_internal"] = md_best["time"] / cs_best_int["time_internal"]
            spread = [(md_best["one_call"] if md_best["time"] == md_best["time_one_call"] else md_best["as_is"]),
                      cs_best["process"]]
            equal["ratio_whole_process_range"] = [spread[0]["min"] / spread[1]["max"], spread[0]["max"] / spread[1]["min"]]
    md_front = pareto(md_pts)
    along = []
    for q in md_front:
        c = fastest_at(cs_pts, q["l1"])
        along.append({"moordyn": short(q), "cablesim": short(c), "ratio": (q["time"] / c["time"]) if c else None})

    def clean(x):
        return {k: v for k, v in x.items() if not k.startswith("_")}

    result = {
        "case": "hooke transverse impact (peer comparison)", "speed": V, "t_end": t_end, "exact": p,
        "quick": args.quick, "cells": list(cells), "repeats": repeats, "seed": SEED,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "git": git_state(root), "cablesim_bin": shutil.which(exe) or exe, "cablesim_version": cs_version,
        "platform": {**versions, "cpus": os.cpu_count(), "machine": platform.machine(), "node": platform.node()},
        "command": " ".join([os.path.basename(sys.executable), *sys.argv]),
        "settings": {"md_schemes": MD_SCHEMES, **{k: prof[k] for k in ("md_courants", "md_bas", "md_zetas",
                                                                           "md_damped_courants")},
                     "stable_over_reference": STABLE_OVER_REFERENCE,
                     "reference": {"method": "DOP853", "rtol": REF_RTOL, "atol": REF_ATOL},
                     "mol_methods": prof["mol_methods"], "mol_rtols": prof["mol_rtols"], "mol_atol": "rtol * 1e-2",
                     "lsoda_max_cells": prof["lsoda_max_cells"], "cablesim_courants": CS_COURANTS, "cablesim_tol": CS_TOL},
        "reference": {str(N): {k: v for k, v in r.items() if not k.startswith("_")} for N, r in refs.items()},
        "moordyn_probe": {"cells": prof["probe_cells"], "schemes": probe},
        "moordyn_stable_configurations": {k: [clean(r) for r in v] for k, v in md_rows.items()},
        "moordyn_python_overhead_per_call": overhead,
        "moordyn_console_errors": md_log_errors,
        "cablesim_process_floor": floor, "cablesim_skipped_schemes": cs_skipped,
        "families": families, "points": points,
        "equal_error": equal, "along_moordyn_front": along, "notes": notes,
        "total_seconds": time.perf_counter() - t_start,
    }
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as fh:
        json.dump(result, fh, indent=1, default=float)
    report(result)
    png = plot(result, os.path.splitext(out)[0] + ".png")
    print(f"\nwrote {out}" + (f" and {png}" if png else "") + f" (total {result['total_seconds']:.0f} s)")
    return 0


def report(res: dict) -> None:
    print("\n== Pareto fronts (median time; MoorDyn: the faster of its two loops) ==")
    for f in res["families"]:
        front = f["pareto"]
        if not front:
            print(f"{f['family']}: no stable point")
            continue
        pts = ", ".join(f"N{q['cells']}" + (f" C{q['courant']:.3g}" if q.get("courant") else "")
                        + (f" {q['form']} {q['damping']:g}" if q.get("form") not in (None, "none") else "")
                        + f": {q['l1']:.2e} / {q['time']:.3g} s" for q in front)
        print(f"{f['family']}: {pts}")
    o = res["moordyn_python_overhead_per_call"]
    print(f"\nMoorDyn md.Step call overhead: {o['median'] * 1e6:.2f} us per call (median; {o['min'] * 1e6:.2f}-"
          f"{o['max'] * 1e6:.2f})")
    if res.get("cablesim_process_floor"):
        f = res["cablesim_process_floor"]
        print(f"cablesim --version process: {f['median'] * 1e3:.2f} ms (median; {f['min'] * 1e3:.2f}-{f['max'] * 1e3:.2f})")
    e = res["equal_error"]
    print(f"\n== equal error: {e.get('target_label')} ==")
    for k in ("moordyn_fastest", "moordyn_fastest_as_is", "cablesim_fastest", "cablesim_fastest_internal"):
        print(f"   {k}: {e.get(k)}")
    if e.get("ratio_whole_process"):
        print(f"   ratio (MoorDyn fastest / cablesim whole process): {e['ratio_whole_process']:.1f}x "
              f"(range over repeats {e['ratio_whole_process_range'][0]:.1f}-{e['ratio_whole_process_range'][1]:.1f}x); "
              f"vs MoorDyn as is {e['ratio_whole_process_vs_md_as_is']:.1f}x; internal timer {e['ratio_internal']:.1f}x")
    print("\n== along MoorDyn's overall front: cablesim's fastest whole process at that error ==")
    for a in res["along_moordyn_front"]:
        q, c = a["moordyn"], a["cablesim"]
        print(f"   {q['family']} N{q['cells']} C{q['courant']:.3g}: {q['l1']:.2e} in {q['time']:.3g} s"
              + (f" | {c['family']} N{c['cells']}: {c['l1']:.2e} in {c['time']:.3g} s: {a['ratio']:.1f}x" if c else
                 " | cablesim: out of range"))
    for n in res["notes"]:
        print("note:", n)


if __name__ == "__main__":
    sys.exit(main())
