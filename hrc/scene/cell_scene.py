"""A meshcat scene of the hybrid cell (Figs. 2 and 9) and the recording of a trial as a 3D animation.

What is drawn, all in Baxter's ``base`` frame (x ahead, y left, z up, metres):

* Baxter from example-robot-data's URDF: each link's visuals (:func:`hrc.baxter.visuals`: COLLADA
  meshes, boxes, cylinders) placed by placo/pinocchio forward kinematics of the link frame times the
  visual's origin;
* the table, the robot bin, the human bin and the shared workspace of ``params.cell``;
* the worker's hand (a sphere), parts (small boxes), candidate paths (polylines);
* the face (:mod:`hrc.faces`) as a texture on a thin box at Baxter's head display, one box per
  expression so that an animation switches faces with visibility tracks, and the two pupils as
  their own small discs so that they can follow the hand.

Two ways to show it:

* **offline** (default, no server): every meshcat command is recorded by an
  :class:`hrc.scene.viewer.OfflineWindow`; :meth:`CellScene.static_html` writes one self-contained HTML
  page (:meth:`hrc.scene.viewer.OfflineWindow.html`). Book builds and tests need no server.
* **live**: :func:`hrc.scene.viewer.start_server` runs meshcat's ZMQ/websocket bridge bound to 127.0.0.1
  only; pass its ``zmq_url`` to :class:`CellScene`. The offline record is kept too, so the live
  scene exports the same way.

Meshes: the COLLADA files of the URDF total ~25 MB of text. By default (``mesh="decimated"``) they
are read into triangle lists and simplified by vertex clustering on a ``decimate`` grid (8 mm,
:func:`hrc.scene.meshes.mesh_parts`),
which keeps Baxter recognisable and the exported page a few MB. ``mesh="dae"`` sends the original
files to meshcat's COLLADA loader (``DaeMeshGeometry``), full detail, large pages.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .. import _checks, baxter, emotion, faces
from ..emotion import EXPRESSIONS
from ..params import DEFAULT, Params
from .meshes import mesh_parts
from .viewer import LocalServer, OfflineWindow, hex_color, start_server

__all__ = ["CellScene", "record_trial", "export_trial_html", "synthetic_log", "check_log", "decimate_log",
           "Q_COLUMNS", "OfflineWindow", "LocalServer", "start_server"]
"""``OfflineWindow``, ``LocalServer`` and ``start_server`` live in :mod:`hrc.scene.viewer`; they are
re-exported here for a transition only (import them from :mod:`hrc.scene.viewer`)."""


# ----------------------------------------------------------------------------- the scene

FLOOR_Z = -0.924
"""Height (m) of the floor in ``base``: the bottom of Baxter's pedestal mesh."""
PART_SIZE = (0.08, 0.05, 0.02)
"""Drawn size (m) of a part box: a stand-in for the face plate, I-drive and switch row (Fig. 9a)."""
HAND_RADIUS = 0.045
FACE_WIDTH = 0.218
"""Width (m) of the face texture: the URDF's display box is 0.218 m wide."""
MAX_FPS = 1000.0
"""Upper bound (1/s) of a replay's frame rate and of :func:`synthetic_log`'s row rate: the trial
log has 100 rows a second, a finer grid only repeats rows."""
PATH_COLORS = {"fwd_efficient": 0xE6550D, "fwd_safe": 0x31A354, "bwd_efficient": 0xFD8D3C, "bwd_safe": 0x74C476}


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


class CellScene:
    """The cell in meshcat. ``zmq_url=None`` records offline; otherwise also drives that server.

    ``mesh``: ``"decimated"`` (default) or ``"dae"`` (meshcat's COLLADA loader, full detail);
    ``decimate``: clustering grid (m) for ``"decimated"``.
    """

    ROOT = "hrc"

    def __init__(self, zmq_url: str | None = None, params: Params = DEFAULT, paths: dict | None = None,
                 mesh: str = "decimated", decimate: float = 0.008, camera=(2.3, -0.9, 0.9), target=(0.55, 0.25, -0.05)):
        import meshcat

        if mesh not in ("decimated", "dae"):
            raise ValueError(f"mesh = {mesh!r} is invalid: must be 'decimated' or 'dae'")
        params = _checks.params(params)
        if not params.emotion.L_S > 0:
            raise ValueError("params.emotion.L_S must be > 0")
        self.params = params
        self.live = None
        if zmq_url is not None:
            if not zmq_url.startswith("tcp://127.0.0.1:"):
                raise ValueError(f"zmq_url = {zmq_url!r} is invalid: the scene only talks to a server on 127.0.0.1")
            self.live = meshcat.Visualizer(zmq_url=zmq_url).window
        self.window = OfflineWindow(forward=self.live)
        self.vis = meshcat.Visualizer(window=self.window)
        self.mesh, self.decimate = mesh, decimate
        self.robot = baxter.load_robot()
        self._q = baxter.NEUTRAL.copy()
        self.link_names = sorted({v.link for v in baxter.visuals()})
        self._build_robot()
        self._build_cell()
        self._build_face()
        self.set_camera(camera, target)
        self.vis["/Grid"].set_transform(_translation([0.0, 0.0, FLOOR_Z]))
        self.vis["/Axes"].set_property("visible", False)
        if paths:
            self.draw_paths(paths)
        self.set_arm(baxter.NEUTRAL)

    # -- construction
    def _root(self, *names):
        v = self.vis[self.ROOT]
        for n in names:
            v = v[n]
        return v

    def _build_robot(self):
        import meshcat.geometry as g

        for vis in baxter.visuals():
            node = self._root("robot", vis.link, f"v{vis.index}")
            if vis.kind == "mesh":
                if self.mesh == "dae":
                    node.set_object(g.DaeMeshGeometry.from_file(str(vis.filename)),
                                    g.MeshLambertMaterial(color=hex_color(vis.rgba)))
                else:
                    for j, (V, F, rgb) in enumerate(mesh_parts(str(vis.filename), self.decimate)):
                        node[f"p{j}"].set_object(g.TriangularMeshGeometry(V * np.array(vis.size, dtype=np.float32), F),
                                                 g.MeshLambertMaterial(color=hex_color(rgb)))
            elif vis.kind == "box":
                node.set_object(g.Box(list(vis.size)), g.MeshLambertMaterial(color=hex_color(vis.rgba)))
            elif vis.kind == "cylinder":
                # three.js cylinders run along y, URDF cylinders along z
                node["c"].set_object(g.Cylinder(vis.size[1], vis.size[0]), g.MeshLambertMaterial(color=hex_color(vis.rgba)))
                Rx = np.eye(4)
                Rx[:3, :3] = baxter.rpy_matrix(math.pi / 2, 0, 0)
                node["c"].set_transform(Rx)
            elif vis.kind == "sphere":
                node.set_object(g.Sphere(vis.size[0]), g.MeshLambertMaterial(color=hex_color(vis.rgba)))
            node.set_transform(np.array(vis.origin))

    def _build_cell(self):
        import meshcat.geometry as g

        c = self.params.cell
        z = c.table_top_z
        table = self._root("cell", "table")
        table.set_object(g.Box([0.9, 1.6, 0.04]), g.MeshLambertMaterial(color=0xC8A46E))
        table.set_transform(_translation([0.95, 0.35, z - 0.02]))
        for name, pos, col in (("robot_bin", c.robot_bin, 0x3182BD), ("human_bin", c.human_bin, 0x9E9AC8)):
            b = self._root("cell", name)
            b.set_object(g.Box([0.25, 0.3, 0.06]), g.MeshLambertMaterial(color=col, opacity=0.85))
            b.set_transform(_translation([pos[0], pos[1], z + 0.03]))
        ws = self._root("cell", "shared_ws")
        ws.set_object(g.Box([0.3, 0.3, 0.004]), g.MeshLambertMaterial(color=0xFFD92F))
        ws.set_transform(_translation([c.shared_ws[0], c.shared_ws[1], z + 0.002]))
        self._root("hand").set_object(g.Sphere(HAND_RADIUS), g.MeshLambertMaterial(color=0xF1B48F))
        self.set_hand(c.human_ws)

    def _build_face(self):
        import meshcat.geometry as g

        W, H = faces.SIZE
        h = FACE_WIDTH * H / W
        self._face_pose = np.array(faces.display_pose())
        face = self._root("face")
        face.set_transform(self._face_pose)
        for expr in EXPRESSIONS:
            tex = g.ImageTexture(image=g.PngImage(faces.face_png(expr, pupils=False)))
            node = face[expr]
            node.set_object(g.Box([FACE_WIDTH, h, 0.002]), g.MeshBasicMaterial(map=tex))
            node.set_transform(_translation([0.0, 0.0, 0.004]))
        self.pupil_radius_m = faces.PUPIL_RADIUS * FACE_WIDTH / W
        for i in range(2):
            p = face[f"pupil{i}"]
            p.set_object(g.Cylinder(0.002, self.pupil_radius_m), g.MeshBasicMaterial(color=hex_color([c / 255 for c in faces.PUPIL_COLOR])))
        self.set_face("happy")

    # -- state setters
    def set_camera(self, position, target):
        """Orbit camera at ``position`` looking at ``target`` (both in ``base``)."""
        position = _checks.vector(position, 3, "position", "a 3-D point (m)")
        target = _checks.vector(target, 3, "target", "a 3-D point (m)")
        d = position - target
        self.vis["/Cameras/default"].set_transform(_translation(target))
        # the camera's own frame is y-up: (x, y, z) of base -> (x, z, -y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [float(d[0]), float(d[2]), float(-d[1])])

    def link_poses(self, q) -> dict[str, np.ndarray]:
        """Pose in ``base`` of every link with a visual, for working-arm angles ``q``."""
        baxter.set_arm(self.robot, q)
        return {n: np.array(self.robot.get_T_world_frame(n)) for n in self.link_names}

    def set_arm(self, q):
        self._q = baxter.check_q(q).copy()
        for n, T in self.link_poses(q).items():
            self._root("robot", n).set_transform(T)

    def set_hand(self, p):
        """Show the hand at ``p`` (base frame, m); ``None`` or a non-finite ``p`` (tracking lost) hides it."""
        if p is not None and np.shape(p) != (3,):
            raise ValueError(f"p has shape {np.shape(p)}: expected a 3-D point (m), or None to hide the hand")
        if p is None or not np.isfinite(np.asarray(p, float)).all():
            self._root("hand").set_property("visible", False)
            return
        self._root("hand").set_property("visible", True)
        self._root("hand").set_transform(_translation(np.asarray(p, float)))

    def set_part(self, name: str, p):
        import meshcat.geometry as g

        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"name = {name!r} is invalid: must be a non-empty part name without '/'")
        p = _checks.vector(p, 3, "p", "a 3-D point (m)")
        node = self._root("parts", name)
        if ("set_object", f"/meshcat/{self.ROOT}/parts/{name}", "") not in self.window.commands:
            node.set_object(g.Box(list(PART_SIZE)), g.MeshLambertMaterial(color=0x636363))
        node.set_transform(_translation(np.asarray(p, float)))

    def pupil_transforms(self, look) -> list[np.ndarray]:
        """Poses of the two pupil discs in the face frame for a pupil offset ``look``."""
        out = []
        R = np.eye(4)
        R[:3, :3] = baxter.rpy_matrix(math.pi / 2, 0, 0)  # cylinder axis (y) -> panel normal (z)
        for (u, v) in faces.pupil_centers(look):
            x, y = faces.pixel_to_panel(u, v, FACE_WIDTH)
            T = _translation([x, y, 0.007]) @ R
            out.append(T)
        return out

    def set_face(self, expression: str, hand=None):
        """Show ``expression`` on the head display, pupils toward ``hand`` (base frame) if given."""
        if expression not in EXPRESSIONS:
            raise ValueError(f"expression = {expression!r} is invalid: must be one of {EXPRESSIONS}")
        for e in EXPRESSIONS:
            self._root("face", e).set_property("visible", e == expression)
        look = faces.pupil_offset(hand, self._face_pose)
        for i, T in enumerate(self.pupil_transforms(look)):
            self._root("face", f"pupil{i}").set_transform(T)

    def draw_paths(self, paths: dict, n: int = 60):
        """Draw candidate paths: a dict name -> (N,3) polyline, or an object with ``position(s)``/``length``."""
        import meshcat.geometry as g

        n = _checks.integer(n, "n", 2)
        for name, path in paths.items():
            pts = _polyline(path, n)
            geom = g.PointsGeometry(pts.T.astype(np.float32))
            self._root("paths", name).set_object(g.Line(geom, g.LineBasicMaterial(color=PATH_COLORS.get(name, 0x444444), linewidth=3)))

    # -- export
    def static_html(self) -> str:
        """The scene (and its animation, if recorded) as one self-contained HTML page."""
        return self.window.html()

    def save_html(self, path) -> int:
        """Write :meth:`static_html` to ``path``; return its size in bytes."""
        if not isinstance(path, (str, Path)) or not str(path):
            raise ValueError(f"path = {path!r} is invalid: must be a file name (str or Path)")
        html = self.static_html()
        Path(path).write_text(html, encoding="utf-8")
        return len(html.encode("utf-8"))

    def close(self):
        if self.live is not None:
            self.live.zmq_socket.close(linger=0)


def _polyline(path, n: int) -> np.ndarray:
    if hasattr(path, "position") and hasattr(path, "length"):
        s = np.linspace(0.0, float(path.length), n)
        pts = np.array([path.position(si) for si in s], dtype=float)
    else:
        pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.isfinite(pts).all():
        raise ValueError("a path must be an (N, 3) finite polyline with N >= 2 (or a CubicPath)")
    return pts


# ----------------------------------------------------------------------------- recording a trial

Q_COLUMNS = tuple(f"q_{j}" for j in baxter.JOINT_SUFFIXES)
"""Log columns of the working arm's joint angles (rad), ``q_s0 .. q_w2``."""


def _log_parts(log) -> list[str]:
    return sorted({m.group(1) for c in log.columns if (m := re.match(r"^part_(.+)_x$", c))})


def check_log(log) -> None:
    """ValueError unless ``log`` has ``t``, ``q_s0..q_w2``, ``hand_x/y/z`` and ``emotion`` columns."""
    need = ["t", *Q_COLUMNS, "hand_x", "hand_y", "hand_z", "emotion"]
    if not hasattr(log, "columns") or not hasattr(log, "iloc"):
        raise ValueError(f"log = {log!r:.60} is invalid: must be a pandas DataFrame with the columns {need}")
    missing = [c for c in need if c not in log.columns]
    if missing:
        raise ValueError(f"log is missing columns {missing}: a trial log needs {need}")
    if len(log) == 0:
        raise ValueError("log is empty: nothing to record")
    t = log["t"].to_numpy(float)
    if not np.isfinite(t).all() or np.any(np.diff(t) < 0):
        raise ValueError("log['t'] must be finite and non-decreasing")


def decimate_log(log, fps: float):
    """The rows of ``log`` nearest to a ``fps`` grid of times (first and last row kept)."""
    _checks.number(fps, "fps", f"must be > 0 and <= {MAX_FPS} (frames per second)", lambda x: 0 < x <= MAX_FPS)
    t = log["t"].to_numpy(float)
    grid = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    idx = np.unique(np.clip(np.searchsorted(t, grid), 0, len(t) - 1))
    idx = np.unique(np.r_[idx, len(t) - 1])
    return log.iloc[idx].reset_index(drop=True)


def _check_record(log, max_frames) -> None:
    """After :func:`check_log`: the emotions and ``max_frames``."""
    bad = set(log["emotion"]) - set(EXPRESSIONS) - {""}
    if bad:
        raise ValueError(f"log['emotion'] has values {sorted(map(str, bad))[:5]}: must be in {EXPRESSIONS} "
                         "('' in every row: a condition without faces, C1-C3)")
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise ValueError(f"max_frames = {max_frames!r} is invalid: must be an integer >= 2")


def record_trial(log, params: Params = DEFAULT, paths: dict | None = None, fps: float = 10.0,
                 scene: CellScene | None = None, max_frames: int = 600, **scene_kw) -> CellScene:
    """A whole trial log as a meshcat animation (arm links, hand, parts, face switches, pupils).

    ``log``: DataFrame with ``t`` (s), ``q_s0..q_w2`` (rad), ``hand_x/y/z`` (m, base frame, NaN
    when tracking is lost), ``emotion``, and optionally ``part_<name>_x/y/z``. The log is
    decimated to ``fps`` frames per second of trial time, lowered so that there are at most
    ``max_frames`` frames (about 2.4 kB each in the page); the animation plays in real time.
    """
    from meshcat.animation import Animation

    check_log(log)
    log = log.assign(emotion=log["emotion"].fillna(""))   # a C1-C3 log read from CSV: its '' came back as NaN
    _check_record(log, max_frames)
    span = float(log["t"].iloc[-1] - log["t"].iloc[0])
    if span * fps > max_frames - 1:
        fps = (max_frames - 1) / span
    frames = decimate_log(log, fps)
    sc = scene or CellScene(params=params, paths=paths, **scene_kw)
    first = frames.iloc[0]
    for p in _log_parts(frames):
        sc.set_part(p, [first[f"part_{p}_{a}"] for a in "xyz"])
    sc.set_arm(first[list(Q_COLUMNS)].to_numpy(float))
    anim = Animation(default_framerate=fps)
    _Recorder(sc, frames).record(anim, fps)
    P0 = frames[["hand_x", "hand_y", "hand_z"]].to_numpy(float)[0]
    if (frames["emotion"] == "").all():           # C1-C3 show no face: the display stays dark
        sc.vis[sc.ROOT]["face"].set_property("visible", False)
    else:
        sc.set_face(str(first["emotion"]), P0 if np.isfinite(P0).all() else None)
    sc.vis.set_animation(anim, play=True, repetitions=1)
    return sc


class _Recorder:
    """Writes the frames of a decimated log into a meshcat animation; only what changes is keyed
    (the moving links, the hand and its visibility, a face switch, the pupils, the parts)."""

    def __init__(self, sc: CellScene, frames):
        self.sc, self.frames = sc, frames
        self.parts = _log_parts(frames)
        self.moving = _moving_links(sc)
        self.Q = frames[list(Q_COLUMNS)].to_numpy(float)
        self.P = frames[["hand_x", "hand_y", "hand_z"]].to_numpy(float)
        self.prev_face = None
        self.prev_hand_ok = None

    def record(self, anim, fps: float) -> None:
        sc, t = self.sc, self.frames["t"]
        t0 = float(t.iloc[0])
        for k in range(len(self.frames)):
            with anim.at_frame(sc.vis, int(round((float(t.iloc[k]) - t0) * fps))) as fr:
                self.frame(fr[sc.ROOT], k)

    def frame(self, fr, k: int) -> None:
        sc, P = self.sc, self.P
        poses = sc.link_poses(self.Q[k])
        for n in self.moving:
            fr["robot"][n].set_transform(poses[n])
        hand_ok = bool(np.isfinite(P[k]).all())
        if hand_ok:
            fr["hand"].set_transform(_translation(P[k]))
        if hand_ok != self.prev_hand_ok:
            fr["hand"].set_property("visible", "boolean", hand_ok)
            self.prev_hand_ok = hand_ok
        face = self.frames["emotion"].iloc[k]
        if face != self.prev_face:
            for e in EXPRESSIONS:
                fr["face"][e].set_property("visible", "boolean", e == face)
            self.prev_face = face
        look = faces.pupil_offset(P[k] if hand_ok else None, sc._face_pose)
        for i, T in enumerate(sc.pupil_transforms(look)):
            fr["face"][f"pupil{i}"].set_transform(T)
        for p in self.parts:
            xyz = [float(self.frames[f"part_{p}_{a}"].iloc[k]) for a in "xyz"]
            if np.isfinite(xyz).all():
                fr["parts"][p].set_transform(_translation(xyz))


def _moving_links(sc: CellScene) -> list[str]:
    """Links whose pose depends on the working arm's joints (found by moving every joint)."""
    a = sc.link_poses(baxter.NEUTRAL)
    b = sc.link_poses(baxter.NEUTRAL + 0.3)
    out = [n for n in sc.link_names if not np.allclose(a[n], b[n], atol=1e-9)]
    sc.set_arm(sc._q)
    return out


def export_trial_html(log, path, params: Params = DEFAULT, paths: dict | None = None, fps: float = 10.0,
                      max_frames: int = 600, **scene_kw) -> int:
    """Record ``log`` (see :func:`record_trial`) and write ONE self-contained HTML file; return its size (bytes).

    With the default 8 mm meshes the page is about 3.0 MB plus 2.4 kB per frame: 4.4 MB at most
    with the default ``max_frames = 600``.
    """
    sc = record_trial(log, params=params, paths=paths, fps=fps, max_frames=max_frames, **scene_kw)
    return sc.save_html(path)


def synthetic_log(duration: float = 12.0, rate: float = 20.0, params: Params = DEFAULT, seed: int = 0):
    """A small stand-in trial log built from kinematics alone (no controller, no human model).

    The arm sweeps between two poses (joint-space cosine blend), the hand reaches toward the
    shared workspace and back, and the emotion column follows :func:`hrc.emotion.expression` with
    S_R, S_H from simple ramps. For figures and tests until ``hrc.trial.loop.run_trial`` logs real trials.
    """
    import pandas as pd

    _checks.number(duration, "duration", "must be > 0 and <= 3600 (s)", lambda x: 0 < x <= 3600)
    params = _checks.params(params)
    _checks.number(rate, "rate", f"must be > 0 and <= {MAX_FPS} (rows per second)", lambda x: 0 < x <= MAX_FPS)
    seed = _checks.seed(seed)
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    qa = baxter.NEUTRAL.copy()
    qb = baxter.NEUTRAL + np.array([-0.6, 0.35, 0.0, -0.35, 0.0, 0.2, 0.0])
    w = 0.5 - 0.5 * np.cos(2 * np.pi * t / duration * 1.5)
    Q = qa + w[:, None] * (qb - qa)
    c = params.cell
    ws, hb = np.array(c.shared_ws), np.array(c.human_bin)
    u = 0.5 - 0.5 * np.cos(2 * np.pi * t / duration * 2.0)
    hand = hb + u[:, None] * (ws + np.array([0.0, 0.0, 0.08]) - hb) + rng.normal(0, 0.003, (len(t), 3))
    hand[(t > 0.55 * duration) & (t < 0.6 * duration)] = np.nan  # a short tracking loss
    X = np.array([baxter.fk(q)[:3, 3] for q in Q])
    S_R = (t / duration) % 1.0
    S_H = np.clip(S_R - 0.6 * np.sin(np.pi * t / duration) ** 8, 0, 1)
    I_S = np.array([emotion.safety_index(x, p) for x, p in zip(X, hand)])
    I_E = S_R - S_H
    emo = emotion.expressions(I_S, I_E, params.emotion.L_S, params.emotion.L_E)
    v = np.where(emo == "worried", 0.0, 0.5 + 0.3 * np.sin(2 * np.pi * t / duration))
    T = np.clip(0.8 - 0.3 * (I_E > params.emotion.L_E), 0, 1)
    df = pd.DataFrame({"t": t, **{col: Q[:, i] for i, col in enumerate(Q_COLUMNS)},
                       "hand_x": hand[:, 0], "hand_y": hand[:, 1], "hand_z": hand[:, 2],
                       "ee_x": X[:, 0], "ee_y": X[:, 1], "ee_z": X[:, 2],
                       "S_R": S_R, "S_H": S_H, "I_S": I_S, "I_E": I_E, "emotion": emo, "v": v, "T": T})
    half = t < 0.5 * duration
    df["part_current"] = np.where(half, "I-drive", "switch row")
    df["part_next"] = np.where(half, "switch row", "I-drive")
    part = np.where(t[:, None] < 0.5 * duration, np.array(c.robot_bin) + [0, 0, 0.05], X)
    for a, i in zip("xyz", range(3)):
        df[f"part_idrive_{a}"] = part[:, i]
    return df
