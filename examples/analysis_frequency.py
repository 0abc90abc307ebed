"""Linear analysis of the gyroscope loop: plant, frozen-time loops, a dense scan, Floquet, LQ describing function.

``python examples/analysis_frequency.py [OUTDIR]`` walks through the API of
:mod:`memsgyro_ctrl.analysis` and then writes every figure and table of ``memsgyro analyze``
into OUTDIR (default: a new temporary directory).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import memsgyro_ctrl as mg
from memsgyro_ctrl import analysis as an

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_analysis_"))
cfg = mg.presets.paper()

# 1. The plant: transfer matrix from u_q to x_p, resonances against sqrt(eig K)
P = an.plant_tf(cfg)
res = an.resonances(cfg)
print("plant inputs", P.input_labels, "outputs", P.output_labels)
print("sqrt(eig K)   ", np.round(res.undamped, 5), "rad/s")
print("Bode peaks    ", np.round(res.peaks, 5), "rad/s; damping ratios", np.round(res.damping_ratio, 6))

# 2. Frozen-time linearisation at four points after the funnel's transient, loop broken at u_q
fl = an.frozen_linearization(cfg, n_points=4)
for row in fl.table():
    print(f"t = {row['t']:.3f} s: PM1 {row['pm1_deg']:5.1f} deg, PM2 {row['pm2_deg']:5.1f} deg, "
          f"peak |S| {row['S_peak_db']:5.1f} dB (exact), circle margin {row['circle_margin']:.2f}, "
          f"disk margin of both loops {row['dm']:.3f} ({row['dpm_deg']:.1f} deg)")

# 2b. Between such points the frozen loop can go unstable: a dense scan of the first 0.5 s of the window
sc = an.frozen_scan(cfg, t_from=0.5, t_to=1.0, n=500)
print(f"frozen loop stable at {100 * sc.stable_fraction:.1f} % of [0.5, 1.0] s; unstable in",
      ", ".join(f"{a:.3f}-{b:.3f}" for a, b in sc.unstable_intervals), "s")

# 3. The logarithmic quantizer as a describing-function nonlinearity (python-control)
F = an.LogQuantizerNonlinearity.from_config(cfg)
print("sector", F.sector, "N(0.4) =", F.describing_function(0.4), "N(100) =", round(F.describing_function(100.0), 5))

# 4. Everything, with the Floquet analysis of the periodic orbit, as figures and tables
r = an.report.analyze(cfg, out, n_points=12, quick=True, scan_points=300)
s = r["floquet"].summary()
print(f"orbit: spectral radius of the monodromy matrix {s['spectral_radius']:.3g}, "
      f"decay rate {s['decay_rate']:.2f} 1/s; frozen max Re eig up to {s['frozen_max_re_max']:.1f} 1/s")
print("figures and tables in", out)
