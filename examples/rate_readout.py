"""The gyroscope's output: the angular rate read from the sense force, and what limits it.

``python examples/rate_readout.py [OUTDIR]`` runs the paper's loop with the force-rebalance readout
(``cfg.replace(readout=True)``) and prints

- the rate at constant Omega_z = 0.05, 0.1, 0.2 from the least-squares fit and from the readout block,
  each after the zero-rate output of a zero-rate run is subtracted, with the scale factor and its
  nonlinearity;
- where the zero-rate output comes from (the damping coupling D_12 and the loop);
- the readout's bandwidth from a rate step;
- the Allan deviation of the readout over 300 s, exact measurements against a digital
  implementation (noise, a 16-bit ADC, a one-sample delay);

and writes ``rate_readout.csv`` and ``rate_readout.png`` into OUTDIR (default: a new temporary
directory). About a minute the first time (the structures compile), 30 s afterwards.
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import signal as sps

import memsgyro_ctrl as mg
from memsgyro_ctrl.blocks.rate import READOUT_BANDWIDTH_TAU

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

cfg = mg.presets.paper().replace(readout=True)
T, t_fit, t_blk = 10.0, 1.0, 8.0

# ----------------------------------------------------------------------------- constant rates
rates = (0.0, 0.05, 0.1, 0.2)
runs = {om: mg.simulate(cfg.replace(Omega_z=om), T=T, dt=1e-4) for om in rates}
zero = runs[0.0]
rows = []
for om in rates:
    r = runs[om]
    fit = mg.metrics.rate_estimate(r, t_from=t_fit)
    blk = mg.metrics.rate_output(r, t_blk, source="readout")
    row = {"Omega_z": om, "fit": fit.Omega_z_hat, "quadrature": fit.quadrature, "readout": blk}
    if om > 0:
        row["fit - zero-rate"] = mg.metrics.rate_output(r, t_fit, reference=zero)
        row["readout - zero-rate"] = mg.metrics.rate_output(r, t_blk, source="readout", reference=zero)
        row["fit error %"] = 100 * (row["fit - zero-rate"] - om) / om
        row["readout error %"] = 100 * (row["readout - zero-rate"] - om) / om
    rows.append(row)
table = pd.DataFrame(rows)
print(f"Constant rates, T = {T:g} s, sampled at 1e-4 s; fit over t >= {t_fit:g} s, readout averaged over "
      f"t >= {t_blk:g} s (tau = {cfg.readout.tau:g} s)")
print(table.to_string(index=False, float_format=lambda v: f"{v:.5g}"))
table.to_csv(out / "rate_readout.csv", index=False)
worst = max(abs(table["fit error %"].iloc[1:]).max(), abs(table["readout error %"].iloc[1:]).max())
print(f"largest error after the zero-rate output: {worst:.4f} %")
sf = mg.metrics.scale_factor([runs[om] for om in rates], t_from=t_fit)
sfb = mg.metrics.scale_factor([runs[om] for om in rates], t_from=t_blk, source="readout", reference=zero)
print(f"scale factor (fit): {sf.scale_factor:.5f}, bias {sf.bias:.3e}, nonlinearity {1e6 * sf.nonlinearity:.0f} ppm")
print(f"scale factor (readout, less the zero-rate run): {sfb.scale_factor:.5f}, "
      f"nonlinearity {1e6 * sfb.nonlinearity:.0f} ppm")

# ----------------------------------------------------------------------------- the zero-rate output
b = mg.metrics.rate_budget(zero, t_from=t_fit)
raw = mg.metrics.zero_rate_output(zero, d12=0.0)
print(f"zero-rate output, uncalibrated: {raw:.3e} = D_12/2 {b.damping_coupling:.3e} + loop {b.loop:.3e} "
      f"(sense inertia {b.sense_inertia:.2e}, damping {b.sense_damping:.2e}, stiffness {b.sense_stiffness:.2e}, "
      f"disturbance {b.disturbance:.2e}; unexplained {b.unexplained:.1e})")

# ----------------------------------------------------------------------------- a rate step
step_cfg = cfg.replace(rate_profile="step", rate_amp=0.1, rate_t0=2.0)
step = mg.simulate(step_cfg, T=16.0, dt=1e-4, stride=10)
still = mg.simulate(step_cfg.replace(rate_amp=0.0), T=16.0, dt=1e-4, stride=10)
bw = mg.metrics.bandwidth(step, reference=still)
print(f"bandwidth from a rate step: {bw.bandwidth:.4f} rad/s ({bw.bandwidth_hz:.4f} Hz), rise time "
      f"{bw.rise_time:.3f} s; the filter alone: {READOUT_BANDWIDTH_TAU / cfg.readout.tau:.4f} rad/s")

# ----------------------------------------------------------------------------- noise: the Allan deviation
digital = cfg.replace(noise_std_p=1e-4, noise_std_v=1e-3, noise_seed=1, adc_bits=16, compute_delay=True)
long = {"exact measurements": mg.simulate(cfg, T=300.0, dt=1e-4, stride=100),
        "noise, 16-bit ADC, delay": mg.simulate(digital, T=300.0, dt=1e-4, stride=100)}
adev = {k: mg.metrics.allan_deviation(r, t_from=5.0, taus="octave") for k, r in long.items()}
for k, a in adev.items():
    tau_min, ad_min = a.minimum
    peak = int(np.argmax(a.adev))
    print(f"Allan deviation, {k}: peak {a.adev[peak]:.2e} at tau = {a.taus[peak]:.3g} s, "
          f"{a.adev[-1]:.2e} at tau = {a.taus[-1]:.3g} s; resolution (std) "
          f"{mg.metrics.resolution(long[k], 5.0):.2e}; mean {np.mean(long[k].Omega_z_hat[long[k].window(5.0)]):.5f}")

# ----------------------------------------------------------------------------- the figure
fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
for om in rates:
    r = runs[om]
    line, = ax[0].plot(r.t, r.Omega_z_hat, lw=1, label=f"Omega_z = {om:g}")
    ax[0].axhline(om, color=line.get_color(), ls=":", lw=1)
ax[0].set(xlabel="t (s)", ylabel="Omega_z_hat (nondimensional)", ylim=(-0.05, 0.25),
          title="readout at constant rates (dotted: true)")
ax[0].legend(fontsize=8, loc="lower right")
_, ideal = sps.step(([cfg.readout.tau ** -4], np.poly([-1.0 / cfg.readout.tau] * 4)), T=bw.time)
ax[1].plot(bw.time, bw.step, label="readout, less the run without the step")
ax[1].plot(bw.time, ideal, "--", label="its filter 1/(1 + s tau)^4 alone")
ax[1].set(xlabel="t - t_step (s)", ylabel="normalised step response",
          title=f"rate step of 0.1: bandwidth {bw.bandwidth:.3f} rad/s")
ax[1].legend(fontsize=8, loc="lower right")
for k, a in adev.items():
    ax[2].loglog(a.taus, a.adev, "o-", ms=3, label=k)
ax[2].set(xlabel="averaging time tau (s)", ylabel="Allan deviation of Omega_z_hat",
          title="Allan deviation, 300 s at Omega_z = 0.1")
ax[2].legend(fontsize=8)
ax[2].grid(True, which="both", alpha=0.3)
fig.tight_layout()
fig.savefig(out / "rate_readout.png", dpi=110)
print("wrote", out / "rate_readout.csv", "and", out / "rate_readout.png")
