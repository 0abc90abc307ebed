"""Fig. 7 of the paper: the proposed controller against backstepping with the same gains.

Run it as ``python examples/compare_backstepping.py [OUTDIR]``; it writes
``compare_backstepping.png`` into OUTDIR (default: a new temporary directory) and prints
the transient and steady-state figures of both loops.
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: write files, never open a window
import matplotlib.pyplot as plt

import memsgyro_ctrl as mg

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

cfg = mg.presets.paper()  # Table 1 with the two deviations of erratum E5

# Both closed loops come from the same wiring call; only the controller block differs.
# The paper's Fig. 7 runs the baseline without funnel, filter or quantizer ("the same
# control parameters" k1, k2; the same estimator block).
proposed = mg.build_closed_loop(cfg, controller="ppc", estimator="mlp", quantizer="log")
baseline = mg.build_closed_loop(cfg, controller="backstepping", estimator="mlp", quantizer=None)
print(proposed.name, ":", proposed.nstates, "states, outputs", proposed.output_labels[:6], "...")
print(baseline.name, ":", baseline.nstates, "states")

# Simulate the same two structures with the fast engine: the digital controller at 10 kHz
# holding Q(u) (mode="sampled"), 1 s as in the paper.
runs = {
    "proposed (PPC + DSC + LQ)": mg.simulate(cfg, T=1.0, dt=1e-4, mode="sampled", controller="ppc", quantizer="log"),
    "backstepping [7]": mg.simulate(cfg, T=1.0, dt=1e-4, mode="sampled", controller="backstepping", quantizer=None),
}

for label, res in runs.items():
    print(f"{label:28s} peak |e_p| {mg.metrics.peak_error(res)}  settling {mg.metrics.settling_time(res)} s  "
          f"steady std {mg.metrics.steady_std(res, t_from=0.5)}")

fig, axes = plt.subplots(2, 2, figsize=(8, 5), layout="constrained")
res0 = runs["proposed (PPC + DSC + LQ)"]
lo, hi = res0.eps_bounds  # the funnel -eps_lo*rho < e_p < eps_up*rho
for i, name in enumerate(["drive axis (1)", "sense axis (2)"]):
    transient, steady = res0.window(0, 0.1), res0.window(0.5)
    axes[i, 0].plot(res0.t[transient], hi[transient, i], "g--", lw=0.8, label="funnel")
    axes[i, 0].plot(res0.t[transient], lo[transient, i], "g--", lw=0.8)
    for label, res in runs.items():
        axes[i, 0].plot(res.t[transient], res.e_p[transient, i], label=label)
        axes[i, 1].plot(res.t[steady], res.e_p[steady, i], label=label)
    axes[i, 0].set_title(f"Transient, {name}")
    axes[i, 1].set_title(f"Steady state, {name}")
    for ax in axes[i]:
        ax.set_ylabel(f"$e_{{p{i + 1}}}$")
        ax.grid(alpha=0.3)
for ax in axes[1]:
    ax.set_xlabel("Time (s)")
axes[0, 0].legend(loc="lower right", fontsize=8)
fig.savefig(out / "compare_backstepping.png", dpi=150)
print("wrote", out / "compare_backstepping.png")
