"""Each solver on one bundled task, through the same call: ``solve(problem, x0=..., seed=...)``.

    python examples/solvers_compared.py [SCENARIO]
"""

import math
import sys

import trajopt

name = sys.argv[1] if len(sys.argv) > 1 else "single_arm_reach"
p = trajopt.get(name)
swarm = trajopt.ConstrainedPSO(max_evaluations=12_000)
runs = {
    "paper's PSO": trajopt.ConstrainedPSO.paper(max_evaluations=12_000).solve(p, seed=0),
    "default swarm": swarm.solve(p, seed=0),
    "IPOPT": trajopt.Ipopt().solve(p),                        # from the default guess
    "IPOPT, exact Hessian": trajopt.Ipopt(hessian="exact").solve(p),  # the paper's baseline
    "Hybrid": trajopt.Hybrid().solve(p, seed=0),              # swarm, then IPOPT
}
# the Hybrid's IPOPT stage, on the default swarm's point
runs["IPOPT from the swarm"] = trajopt.Ipopt(hessian="exact").solve(p, x0=runs["default swarm"].x)
unit, scale = ("s", 1.0) if p.scenario.objective == "tf" else ("deg²", math.degrees(1) ** 2)
print(f"{name}: objective in {unit}")
for label, r in runs.items():
    print(f"{label:>22}: success {str(r.success):5}  objective {r.f * scale:10.4g}  "
          f"evaluations {r.nfev:6d}  {r.wall_time:6.2f} s")
