"""Plan the paper's dual-arm reach: the swarm, then IPOPT from its best point.

    python examples/quickstart.py
"""

import math

import trajopt

p = trajopt.get("dual_arm_reach")             # DASR-7, both arms to new poses, min Φ_int
guess = p.default_guess()                     # straight line to the fixed-base IK of the goals
print("default guess succeeds:", p.metrics(guess)["success"])  # no: the base moves, arms miss

r = trajopt.Hybrid().solve(p, seed=0)         # 12,000 swarm evaluations, then IPOPT
m = p.metrics(r.x)
print(f"{r.message}\nsuccess {r.success}: worst e_p {m['e_p'] * 1e3:.2f} mm, "
      f"Φ_int {m['phi_int'] * math.degrees(1) ** 2:.3g} deg², t_f {m['tf']:.1f} s, "
      f"{r.wall_time:.1f} s")

traj = p.rollout(r.x)                         # the motion: t, theta, base_quat, ee_pos, ...
print("final base attitude (w, x, y, z):", traj.base_quat[-1].round(6))
