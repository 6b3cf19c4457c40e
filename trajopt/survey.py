"""What a URDF holds, before a :class:`~trajopt.robot.Robot` is made of it: its joints (type,
limits, links), its links, which links end a chain (candidate end effectors), and which joints
to lock so that only the arms move.

``trajopt robot URDF [--ee FRAME ...]`` prints it; :func:`survey` returns it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from trajopt import urdf as urdf_text

MOVING = ("revolute", "continuous")


@dataclass(frozen=True)
class Joint:
    """One URDF joint: its type, its parent and child links and its limits (rad, rad/s; m, m/s
    for a prismatic joint; None where the URDF gives none)."""

    name: str
    type: str
    parent: str
    child: str
    lower: float | None
    upper: float | None
    velocity: float | None


@dataclass(frozen=True)
class Survey:
    """A URDF's joints and links, and a lock list for the given end effectors.

    Attributes:
        root: the root link (the base; Σ_b is its frame).
        joints: every joint, in file order.
        links: every link name (each is a frame an end effector may be).
        leaves: links that no joint continues from: candidate end effectors.
        ee_frames: the end-effector links asked about (empty: none given).
        arm_joints: the moving joints on the chains from the root to ``ee_frames``.
        shared_joints: those of them on more than one chain (a torso): each moves every arm
            below it.
        suggested_locks: joints to pass as ``locked_joints``: prismatic and other joints that
            cannot move on a floating base, and, when end effectors are given, every moving
            joint on none of their chains (heads, legs, wheels, fingers).
    """

    root: str
    joints: tuple[Joint, ...]
    links: tuple[str, ...]
    leaves: tuple[str, ...]
    ee_frames: tuple[str, ...]
    arm_joints: tuple[str, ...]
    shared_joints: tuple[str, ...]
    suggested_locks: tuple[str, ...]

    def __str__(self) -> str:
        def limit(value: float | None) -> str:
            return "–" if value is None else f"{value:.4g}"

        width = max(len(j.name) for j in self.joints) if self.joints else 5
        lines = [f"root link (base, Σ_b): {self.root}",
                 f"{'joint':<{width}}  {'type':<10}  {'lower':>8}  {'upper':>8}  "
                 f"{'velocity':>8}  parent → child"]
        for j in self.joints:
            mark = " *" if j.name in self.arm_joints else ""
            lines.append(f"{j.name:<{width}}  {j.type:<10}  {limit(j.lower):>8}  "
                         f"{limit(j.upper):>8}  {limit(j.velocity):>8}  "
                         f"{j.parent} → {j.child}{mark}")
        lines.append(f"candidate end-effector links (chain ends): {list(self.leaves)}")
        if self.ee_frames:
            lines.append(f"joints of the arms to {list(self.ee_frames)} (*): "
                         f"{list(self.arm_joints)}")
        if self.shared_joints:
            lines.append(f"joints on more than one arm: {list(self.shared_joints)}")
        lines.append(f"suggested locked_joints: {list(self.suggested_locks)}")
        return "\n".join(lines)


def survey(path: str | Path, ee_frames: tuple[str, ...] | list[str] = ()) -> Survey:
    """The joints and links of the URDF at ``path`` (checked as :class:`Robot` checks it), with
    the lock list that leaves only the chains to ``ee_frames`` (link names) moving."""
    root = urdf_text.read(path)
    joints = []
    for element in root.findall("joint"):  # not the <joint>s of <transmission>s
        limit = element.find("limit")

        def number(field: str, limit=limit) -> float | None:
            return None if limit is None or limit.get(field) is None else float(limit.get(field))

        kind = element.get("type", "")
        continuous = kind == "continuous"
        joints.append(Joint(element.get("name", ""), kind, element.find("parent").get("link"),
                            element.find("child").get("link"),
                            None if continuous else number("lower"),
                            None if continuous else number("upper"), number("velocity")))
    links = tuple(link.get("name", "") for link in root.findall("link"))
    by_child = {j.child: j for j in joints}
    parents = {j.parent for j in joints}
    base = next((link for link in links if link not in by_child), links[0] if links else "")
    unknown = [frame for frame in ee_frames if frame not in links]
    if unknown:
        raise ValueError(f"{path}: no link(s) {unknown}; the links are {list(links)}")
    on_chains: list[str] = []
    shared: list[str] = []
    for frame in ee_frames:
        link, chain = frame, []
        while link in by_child:
            joint = by_child[link]
            if joint.type in MOVING:
                chain.append(joint.name)
            link = joint.parent
        shared += [name for name in reversed(chain) if name in on_chains and name not in shared]
        on_chains += [name for name in reversed(chain) if name not in on_chains]
    locks = [j.name for j in joints if j.type != "fixed"
             and (j.type not in MOVING or (ee_frames and j.name not in on_chains))]
    return Survey(base, tuple(joints), links,
                  tuple(link for link in links if link not in parents), tuple(ee_frames),
                  tuple(on_chains), tuple(shared), tuple(locks))
