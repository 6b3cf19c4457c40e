"""The bundled Panda pair with goals given as poses (position in m, orientation as fixed-axis
angles), planned by the Hybrid. Needs ``pip install -e ".[robots]"``.

    python examples/panda_pair_poses.py
"""

import math

import numpy as np
from scipy.spatial.transform import Rotation

import trajopt

robot = trajopt.load("panda_pair")
ready = [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4]


def pose(position, xyz_deg) -> trajopt.Pose:
    """A goal in Σ_I: position (m) and the rotation of fixed-axis x-y-z angles (deg)."""
    return trajopt.Pose(np.array(position),
                        Rotation.from_euler("xyz", xyz_deg, degrees=True).as_matrix())


goals = [pose([0.888, 0.554, -0.416], [-100.4, 68.8, 75.7]),
         pose([0.888, -0.554, -0.416], [102.8, 72.8, -73.2])]
p = trajopt.define(robot, ready + ready, goals, capsule_radius=0.06, base_box=(0.4, 0.4, 0.4))
r = trajopt.Hybrid().solve(p, seed=0)
m = p.metrics(r.x)
print(f"{r.message}\nsuccess {r.success}: e_p {m['e_p'] * 1e3:.2f} mm, "
      f"e_o {math.degrees(m['e_o']):.3f}°, t_f {m['tf']:.0f} s, {r.wall_time:.1f} s")
