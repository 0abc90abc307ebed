"""Table 2 of the paper: what the logarithmic quantizer saves, and what it costs in accuracy.

``python examples/quantizer_table2.py [OUTDIR]`` prints the table for both fast-engine modes
and writes it as ``table2.csv`` into OUTDIR (default: a new temporary directory).
"""

import sys
import tempfile
from pathlib import Path

import pandas as pd

import memsgyro_ctrl as mg

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

cfg = mg.presets.paper()
rows = []
for mode in ("sampled", "continuous"):
    with_lq = mg.simulate(cfg, T=1.0, dt=1e-4, mode=mode, quantizer="log")
    without = mg.simulate(cfg, T=1.0, dt=1e-4, mode=mode, quantizer=None)
    sent_q, sent = mg.metrics.transmissions(with_lq), mg.metrics.transmissions(without)
    std_q, std = mg.metrics.steady_std(with_lq, t_from=0.5), mg.metrics.steady_std(without, t_from=0.5)
    for i in range(2):
        rows.append({"mode": mode, "input": f"u{i + 1}", "sent without LQ": sent[i], "sent with LQ": sent_q[i],
                     "variation %": 100 * (sent_q[i] - sent[i]) / sent[i], "std e_p without LQ": std[i],
                     "std e_p with LQ": std_q[i], "paper: variation %": mg.presets.PAPER_TABLE2["variation_percent"][i]})
table = pd.DataFrame(rows)
print(table.to_string(index=False))
table.to_csv(out / "table2.csv", index=False)
print("wrote", out / "table2.csv")
