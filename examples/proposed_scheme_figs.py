"""Figs 3-6 of the paper: the proposed scheme on the runnable preset.

``python examples/proposed_scheme_figs.py [OUTDIR]`` writes ``fig3_tracking_errors``,
``fig4_tracking``, ``fig5_disturbance_estimate`` and ``fig6_quantized_input`` (PNG and SVG)
into OUTDIR (default: a new temporary directory).
"""

import sys
import tempfile
from pathlib import Path

import memsgyro_ctrl as mg
from memsgyro_ctrl import plotting

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

cfg = mg.presets.paper()
res = mg.simulate(cfg, T=1.0, dt=1e-4, engine="fast", mode="sampled")  # x_p(0) = [-0.9, 0.5], as in the paper
print(res)
print("funnel margin (fraction of rho):", mg.metrics.funnel_margin(res))
print("transmissions of Q(u):", mg.metrics.transmissions(res), "of", res.n - 1, "samples")

figures = {
    "fig3_tracking_errors": plotting.tracking_errors(res, t_steady=0.5),
    "fig4_tracking": plotting.tracking(res),
    "fig5_disturbance_estimate": plotting.disturbance_estimate(res),
    "fig6_quantized_input": plotting.quantized_input(res, t_zoom=0.5),
}
for stem, fig in figures.items():
    print("wrote", *plotting.save_figure(fig, out / stem))
