# %% [markdown]
# # cablesim from Python
#
# A notebook in plain Python (`# %%` cells: Jupyter, VS Code and Spyder run them one by
# one; `python examples/python/cable_notebook.py OUT_DIR` runs them all and writes the
# figure `OUT_DIR/cable_notebook.png`).  Needs the package (`pip install ./python`) and
# matplotlib.
#
# 1. The transverse impact stepped from Python against its exact solution.
# 2. The pressure impact at three viscosities: loops and the smallest stretch over the first
#    two wave interactions.

# %%
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import cablesim

out = Path(sys.argv[1] if len(sys.argv) > 1 else "recordings")
out.mkdir(parents=True, exist_ok=True)
fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))

# %% [markdown]
# ## 1. The transverse impact against its exact solution
#
# The end moves at speed 1 across a Mooney–Rivlin cable (beta 0.6); the exact solution is a
# kink running into the cable.  `Stepper.step_to` steps in Rust; `positions` and
# `reference_positions()` are numpy copies of the nodes and of the exact solution there.

# %%
scene = cablesim.load_scene("transverse-impact")
stepper = cablesim.Stepper(scene)
ax = axes[0]
for t in (0.2, 0.4, 0.6, 0.8):
    stepper.step_to(t)
    x, exact = stepper.positions, stepper.reference_positions()
    err = np.hypot(*(x - exact).T).mean()
    print(f"t = {stepper.time:.2f}: mean nodal distance to the exact solution {err:.2e}")
    ax.plot(x[:, 0], x[:, 1], lw=1.5, label=f"t = {t}")
    ax.plot(exact[:, 0], exact[:, 1], "k--", lw=0.8)
ax.set_title(f"Transverse impact, {stepper.cells} cells: numerical, exact (dashed)")
ax.set_xlabel("x")
ax.set_ylabel("y")
ax.set_aspect("equal")
ax.legend()

# %% [markdown]
# ## 2. Three viscosities
#
# `cablesim.run` runs a whole scene in Rust and hands back every step's figures as numpy
# arrays (`series`), the logged shapes and the loop events.  4000 steps: the load, the first
# reflection (t = 0.5), the first interaction (t = 1) and the second (t = 2).

# %%
ax_loops, ax_lam = axes[1], axes[2]
for mu in (1e-4, 2.5e-4, 1e-3):
    r = cablesim.run(cablesim.load_scene("pressure-impact", set={"cable.mu": mu, "numerics.steps": 4000}))
    s = r.series
    formed = sum(e["kind"] == "formed" for e in r.loop_events)
    print(f"mu = {mu:g}: {formed} loops formed, smallest stretch {s['lambda_min'].min():.3f}, E_T(2) = {s['E_T'][-1]:.3f}")
    ax_loops.plot(s["time"], s["loops"], lw=1, label=f"mu = {mu:g}")
    ax_lam.plot(s["time"], s["lambda_min"], lw=1, label=f"mu = {mu:g}")
ax_loops.set_title("Pressure impact: loops alive")
ax_loops.set_xlabel("t")
ax_loops.set_ylabel("loops")
ax_loops.legend()
ax_lam.axhline(0.5, color="grey", lw=0.8)
ax_lam.set_title("Smallest stretch (lam = 0.5 grey)")
ax_lam.set_xlabel("t")
ax_lam.set_ylabel("lambda min")
ax_lam.set_ylim(0, 1.5)
ax_lam.legend()

# %%
fig.tight_layout()
png = out / "cable_notebook.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}")
