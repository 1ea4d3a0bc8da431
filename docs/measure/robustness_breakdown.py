"""Monte Carlo details from a saved study: acceptance by force-lag range and rank correlations.

Usage: ``odyssey-sim robustness --samples 40 --seed 0 --json robustness.json`` first, then
``python docs/measure/robustness_breakdown.py robustness.json``.
"""

import json
import sys

import numpy as np

from odyssey_sim.closed_loop.metrics import acceptable

result = json.load(open(sys.argv[1] if len(sys.argv) > 1 else "robustness.json"))
tau = np.array([s["thrust_time_constant_s"] for s in result["samples"]])
for name in result["controllers"]:
    ok = np.array([acceptable(m) for m in result["metrics"][name]])
    corr = result["summary"][name]["factor_rank_correlation"]
    top = sorted(((abs(v), k, v) for k, v in corr.items() if v is not None), reverse=True)[:3]
    print(
        f"{name}: acceptable {ok.mean():.0%}; tau < 0.10 s: {ok[tau < 0.10].sum()}/"
        f"{(tau < 0.10).sum()}, tau >= 0.10 s: {ok[tau >= 0.10].sum()}/{(tau >= 0.10).sum()}; "
        "largest |Spearman rho| vs worst settling: " + ", ".join(f"{k} {v:+.2f}" for _, k, v in top)
    )
