"""Figures of the cell chapter(s); plotting code lives here so notebooks show only the idea.

``layout(sim)`` draws the *compiled MuJoCo model* (every box, capsule, cylinder and sphere where
MuJoCo puts it), seen from above and from the side, with the cell's points labelled: the
picture is the model, not a sketch of it.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon

from .. import _checks
from . import _args

_AX = {"top": (0, 1), "side": (0, 2)}
_LABELS = {"shared_ws": "shared workspace", "robot_bin": "robot bin", "human_bin": "human bin",
           "human_ws": "worker's place point"}


def _box_corners(pos, R, half):
    s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return pos + (s * half) @ R.T


def _hull(pts):
    """Convex hull of 2-D points (monotone chain), for projected boxes."""
    pts = sorted(map(tuple, np.round(pts, 9)))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and np.cross(np.subtract(out[-1], out[-2]), np.subtract(p, out[-2])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def draw_model(ax, sim, view: str = "top", groups=(0, 1), skip=("floor",)):
    """Project the geoms of ``sim.physics`` onto the plane of ``view`` ("top": x-y, "side": x-z)."""
    if view not in _AX:
        raise ValueError(f"view = {view!r} is invalid: must be 'top' or 'side'")
    i, j = _AX[view]
    m, d = sim.physics.model, sim.physics.data
    depth = 2 if view == "top" else 1
    order = []
    for g in range(m.ngeom):
        name = m.geom(g).name
        if m.geom_group[g] not in groups or name in skip or m.geom_rgba[g][3] == 0:
            continue
        pos, R = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)
        key = pos[depth] if view == "top" else -pos[depth]
        order.append((key, g, pos, R))
    for _, g, pos, R in sorted(order, key=lambda t: t[0]):
        kind, size, rgba = m.geom_type[g], m.geom_size[g], m.geom_rgba[g].copy()
        if kind == 6:  # box
            pts = _box_corners(pos, R, size)[:, [i, j]]
            ax.add_patch(Polygon(_hull(pts), closed=True, fc=rgba, ec="k", lw=0.3))
        elif kind in (3, 5):  # capsule, cylinder: a thick segment along the local z axis
            a, b = pos - R[:, 2] * size[1], pos + R[:, 2] * size[1]
            r = size[0]
            axis = np.array([b[i] - a[i], b[j] - a[j]])
            n = np.linalg.norm(axis)
            if n < 1e-9:
                ax.add_patch(Circle((pos[i], pos[j]), r, fc=rgba, ec="k", lw=0.3))
                continue
            perp = np.array([-axis[1], axis[0]]) / n * r
            quad = [[a[i], a[j]] + perp, [b[i], b[j]] + perp, [b[i], b[j]] - perp, [a[i], a[j]] - perp]
            ax.add_patch(Polygon(quad, closed=True, fc=rgba, ec="k", lw=0.3))
            if kind == 3:
                for e in (a, b):
                    ax.add_patch(Circle((e[i], e[j]), r, fc=rgba, ec="none"))
        elif kind == 2:  # sphere
            ax.add_patch(Circle((pos[i], pos[j]), size[0], fc=rgba, ec="k", lw=0.3))
    ax.set_aspect("equal")
    ax.autoscale_view()


def layout(sim, params=None, figsize=(12, 5.5)):
    """Top and side views of the cell with its points, Baxter, the worker and the gripper site.

    ``sim``: an :class:`hrc.cell.sim.CellSim` (its ``physics``, ``ee_pos()``, ``arm`` and ``params``);
    ``params`` defaults to ``sim.params``."""
    _args.has(sim, "sim", ("physics", "ee_pos", "arm", "params"), "a cell simulation (hrc.cell.sim.CellSim)")
    params = sim.params if params is None else _checks.params(params)
    c = params.cell
    fig, (top, side) = plt.subplots(1, 2, figsize=figsize, gridspec_kw={"width_ratios": [1.1, 1]})
    for ax, view in ((top, "top"), (side, "side")):
        draw_model(ax, sim, view)
        i, j = _AX[view]
        for name, label in _LABELS.items():
            p = np.array(getattr(c, name))
            ax.plot(p[i], p[j], marker="*", ms=11, color="gold", mec="k", zorder=5)
            if view == "top":
                ax.annotate(label, (p[i], p[j]), xytext=(8, 6), textcoords="offset points", fontsize=8,
                            bbox=dict(boxstyle="round,pad=0.2", fc="white", alpha=0.8), zorder=6)
        ee = sim.ee_pos()
        ax.plot(ee[i], ee[j], "o", color="limegreen", mec="k", ms=6, zorder=5)
        ax.set_xlabel("x (m, ahead of Baxter)")
        ax.set_ylabel("y (m, Baxter's left)" if view == "top" else "z (m, up)")
        ax.grid(alpha=0.3)
    top.annotate("Baxter", (0.0, 0.0), xytext=(-0.25, -0.55), fontsize=9, arrowprops=dict(arrowstyle="->"))
    top.annotate("worker", (c.worker_x, c.human_ws[1]), xytext=(c.worker_x - 0.1, c.human_ws[1] - 0.5),
                 fontsize=9, arrowprops=dict(arrowstyle="->"))
    top.annotate(f"gripper ({sim.arm}_gripper)", tuple(sim.ee_pos()[:2]), xytext=(0.1, 1.05), fontsize=8,
                 arrowprops=dict(arrowstyle="->"))
    top.set_xlim(-0.45, c.worker_x + 0.3)
    top.set_ylim(-0.75, 1.2)
    top.set_title("top view (base frame)")
    m, d = sim.physics.model, sim.physics.data
    for body, label, offset in (("display", "head screen (the face)", (0.25, 0.28)),
                                ("sonar_ring", "sonar ring", (-0.3, 0.12))):
        try:
            pos = d.xpos[m.body(body).id]
        except KeyError:                       # a model without Baxter's head
            continue
        side.annotate(label, (pos[0], pos[2]), xytext=(pos[0] + offset[0], pos[2] + offset[1]), fontsize=8,
                      arrowprops=dict(arrowstyle="->", lw=0.8), zorder=6)
    side.set_xlim(-0.45, c.worker_x + 0.3)
    side.set_ylim(c.floor_z - 0.02, 1.05)
    side.set_title("side view, from Baxter's right (-y)")
    fig.tight_layout()
    return fig


def step_response(t, qdot, cmd, joint_names, tol=0.05, figsize=(9, 4)):
    """Measured joint velocities after a step in the command, with the ±tol band around it.

    ``t``: (K,) times (s), ``qdot``: (K, >= n) velocities, ``cmd``: (>= n,) commands of the n
    ``joint_names``; ``tol`` >= 0, the relative band."""
    t = _args.array(t, "t", 1, what="a 1-D array of times (s)")
    if len(t) == 0:
        raise ValueError("t is empty: must hold at least one time")
    if isinstance(joint_names, str) or not hasattr(joint_names, "__len__"):
        raise ValueError(f"joint_names = {joint_names!r} is invalid: must be a sequence of joint names")
    n = len(joint_names)
    qdot = _args.array(qdot, "qdot", 2, rows=len(t), min_cols=n)
    cmd = _args.array(cmd, "cmd", 1)
    if len(cmd) < n:
        raise ValueError(f"cmd has {len(cmd)} values: must have one per joint name ({n})")
    tol = _checks.nonnegative(tol, "tol")
    fig, ax = plt.subplots(figsize=figsize)
    for k, name in enumerate(joint_names):
        line, = ax.plot(t * 1e3, qdot[:, k], label=name)
        ax.axhline(cmd[k], color=line.get_color(), ls=":", lw=0.8)
        ax.fill_between([0.05e3, t[-1] * 1e3], cmd[k] * (1 - tol), cmd[k] * (1 + tol),
                        color=line.get_color(), alpha=0.15)
    ax.axvline(50, color="k", lw=0.8, ls="--")
    ax.text(51, ax.get_ylim()[1] * 0.9, "50 ms", fontsize=8)
    ax.set_xlabel("time after the step (ms)")
    ax.set_ylabel("joint velocity (rad/s)")
    ax.legend(ncol=4, fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
