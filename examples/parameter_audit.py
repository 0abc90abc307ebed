"""Table 1 as printed against the runnable preset: where the printed one leaves the funnel.

``python examples/parameter_audit.py [OUTDIR]`` prints where each configuration leaves the
prescribed funnel and writes ``parameter_audit.png`` (and .svg) into OUTDIR (default: a new
temporary directory).
"""

import sys
import tempfile
from pathlib import Path

import memsgyro_ctrl as mg
from memsgyro_ctrl import plotting

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

printed = mg.presets.paper_as_printed()
configs = {"Table 1 as printed": printed}
for name, (value, reason) in mg.presets.PAPER_DEVIATIONS.items():
    configs[f"printed, only {name} changed"] = printed.replace(**{name: value})
    print(f"deviation {name}: {printed.get(name)} -> {value}: {reason}")
configs["runnable preset"] = mg.presets.paper()

runs = {}
for label, cfg in configs.items():
    # on_violation="stop": keep the trajectory up to the violation instead of raising
    res = mg.simulate(cfg, T=0.1, dt=1e-4, mode="sampled", on_violation="stop")
    runs[label] = res
    v = res.violation
    print(f"{label:34s}", "stays inside the funnel" if v is None else
          f"leaves the funnel at t = {v['t']:.4g} s on axis {v['axis']} ({('drive', 'sense')[v['axis']]}), zeta = {v['zeta']:.4f}")

# Without on_violation="stop" the printed table fails loudly:
try:
    mg.simulate(printed, T=0.1, dt=1e-4, mode="sampled")
except mg.FunnelViolation as exc:
    print("FunnelViolation:", exc.t, exc.axis, round(exc.zeta, 4))

print("wrote", *plotting.save_figure(plotting.funnel_audit(runs), out / "parameter_audit"))
