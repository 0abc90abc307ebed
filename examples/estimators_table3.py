"""Table 3 of the paper: the MLP estimator against the RBFNN as the number of nodes grows.

``python examples/estimators_table3.py [OUTDIR]`` runs the closed loop with both estimators
for a few node counts, times one estimator update with the compiled kernels
(:func:`memsgyro_ctrl.study.timing.update_time`), prints the table and writes
``table3.csv`` and ``table3.png`` into OUTDIR (default: a new temporary directory).
"""

import sys
import tempfile
from pathlib import Path

import pandas as pd

import memsgyro_ctrl as mg
from memsgyro_ctrl import plotting
from memsgyro_ctrl.study.timing import update_time

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="memsgyro_"))
out.mkdir(parents=True, exist_ok=True)

cfg = mg.presets.paper()
rows = []
for n in (5, 10, 20, 50):
    cfg_n = cfg.replace(n_nodes=n)  # default centres for n nodes (open choice E4)
    for est, label in (("mlp", "MLP"), ("rbf", "RBFNN")):
        res = mg.simulate(cfg_n, T=1.0, dt=1e-4, mode="sampled", estimator=est)
        std = mg.metrics.steady_std(res, t_from=0.5)
        rows.append({"estimator": label, "nodes": n, "adapted parameters": 2 * res.est_state.shape[2],
                     "steady_std_e_p[0]": std[0], "steady_std_e_p[1]": std[1],
                     "update_time_ns": 1e9 * update_time(est, n, n_iter=50_000, repeats=3)})
table = pd.DataFrame(rows)
print(table.to_string(index=False))
table.to_csv(out / "table3.csv", index=False)
print("wrote", out / "table3.csv", *plotting.save_figure(plotting.estimator_cost(table), out / "table3"))
