"""A meshcat scene of the hybrid cell (Figs. 2 and 9) and the recording of a trial as a 3D animation.

What is drawn, all in Baxter's ``base`` frame (x ahead, y left, z up, metres):

* Baxter from example-robot-data's URDF: each link's visuals (COLLADA meshes, boxes, cylinders)
  placed by placo/pinocchio forward kinematics of the link frame times the visual's origin;
* the table, the robot bin, the human bin and the shared workspace of ``params.cell``;
* the worker's hand (a sphere), parts (small boxes), candidate paths (polylines);
* the face (:mod:`hrc.faces`) as a texture on a thin box at Baxter's head display, one box per
  expression so that an animation switches faces with visibility tracks, and the two pupils as
  their own small discs so that they can follow the hand.

Two ways to show it:

* **offline** (default, no server): every meshcat command is recorded; :meth:`CellScene.static_html`
  writes one self-contained HTML page (meshcat's bundled ``main.min.js`` inlined, the commands
  embedded as base64 msgpack and replayed synchronously). Book builds and tests need no server.
* **live**: :func:`start_server` runs meshcat's ZMQ/websocket bridge bound to 127.0.0.1 only
  (meshcat's own server binds its HTTP port on all interfaces); pass its ``zmq_url`` to
  :class:`CellScene`. The offline record is kept too, so the live scene exports the same way.

Meshes: the COLLADA files of the URDF total ~25 MB of text. By default (``mesh="decimated"``) they
are read into triangle lists and simplified by vertex clustering on a ``decimate`` grid (8 mm),
which keeps Baxter recognisable and the exported page a few MB. ``mesh="dae"`` sends the original
files to meshcat's COLLADA loader (``DaeMeshGeometry``), full detail, large pages.
"""
from __future__ import annotations

import base64
import functools
import math
import os
import re
import socket
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import baxter
from .params import DEFAULT, Params

# ----------------------------------------------------------------------------- URDF visuals


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _origin(el) -> np.ndarray:
    T = np.eye(4)
    if el is not None:
        xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
        T[:3, :3] = _rpy(*rpy)
        T[:3, 3] = xyz
    return T


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of the URDF: the link it hangs on, its origin in the link frame, its shape."""

    link: str
    index: int
    origin: np.ndarray
    kind: str  # "mesh" | "box" | "cylinder" | "sphere"
    size: tuple
    filename: Path | None
    rgba: tuple


@functools.lru_cache(maxsize=1)
def urdf_visuals() -> tuple[Visual, ...]:
    """All visuals of Baxter's URDF, ``package://`` mesh paths resolved against ``baxter.share_dir()``."""
    root = ET.parse(baxter.urdf_path()).getroot()
    colors = {}
    for m in root.findall("material"):
        c = m.find("color")
        if c is not None:
            colors[m.get("name")] = tuple(float(v) for v in c.get("rgba").split())
    share = baxter.share_dir()
    out = []
    for link in root.findall("link"):
        for i, vis in enumerate(link.findall("visual")):
            geom = vis.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            g = geom[0]
            mat = vis.find("material")
            rgba = (0.6, 0.6, 0.6, 1.0)
            if mat is not None:
                c = mat.find("color")
                rgba = tuple(float(v) for v in c.get("rgba").split()) if c is not None else colors.get(mat.get("name"), rgba)
            fname, size = None, ()
            if g.tag == "mesh":
                uri = g.get("filename")
                fname = share / uri.replace("package://", "") if uri.startswith("package://") else Path(uri)
                size = tuple(float(v) for v in g.get("scale", "1 1 1").split())
            elif g.tag == "box":
                size = tuple(float(v) for v in g.get("size").split())
            elif g.tag == "cylinder":
                size = (float(g.get("radius")), float(g.get("length")))
            elif g.tag == "sphere":
                size = (float(g.get("radius")),)
            else:
                continue
            origin = _origin(vis.find("origin"))
            origin.setflags(write=False)
            out.append(Visual(link.get("name"), i, origin, g.tag, size, fname, rgba))
    return tuple(out)


# ----------------------------------------------------------------------------- COLLADA reading

_NS = {"c": "http://www.collada.org/2005/11/COLLADASchema"}


def _node_matrix(node) -> np.ndarray:
    T = np.eye(4)
    for child in node:
        tag = child.tag.split("}")[-1]
        vals = [float(v) for v in (child.text or "").split()]
        if tag == "matrix":
            T = T @ np.array(vals).reshape(4, 4)
        elif tag == "translate":
            M = np.eye(4)
            M[:3, 3] = vals
            T = T @ M
        elif tag == "rotate":
            ax, ang = np.array(vals[:3]), math.radians(vals[3])
            ax = ax / (np.linalg.norm(ax) or 1.0)
            K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
            M = np.eye(4)
            M[:3, :3] = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K
            T = T @ M
        elif tag == "scale":
            T = T @ np.diag([*vals, 1.0])
    return T


@functools.lru_cache(maxsize=64)
def read_dae(path: str) -> tuple:
    """Triangles of a COLLADA file: a tuple of ``(vertices (n,3) float, faces (m,3) int, rgb)``.

    Handles ``<triangles>`` and ``<polylist>`` (fan-triangulated), node transforms and the unit.
    Enough for the Baxter meshes.
    """
    root = ET.parse(path).getroot()
    unit = root.find(".//c:asset/c:unit", _NS)
    scale = float(unit.get("meter")) if unit is not None and unit.get("meter") else 1.0
    # The up_axis tag is ignored on purpose: Baxter's base_link.DAE says Y_UP but its vertices are
    # already z-up in the link frame (its height runs along z), as ROS's own loaders treat it.
    fix = np.eye(4)
    effects = {}
    for eff in root.findall(".//c:library_effects/c:effect", _NS):
        col = eff.find(".//c:diffuse/c:color", _NS)
        effects[eff.get("id")] = tuple(float(v) for v in col.text.split()[:3]) if col is not None else (0.5, 0.5, 0.5)
    materials = {}
    for m in root.findall(".//c:library_materials/c:material", _NS):
        ie = m.find("c:instance_effect", _NS)
        materials[m.get("id")] = effects.get(ie.get("url", "#")[1:], (0.5, 0.5, 0.5)) if ie is not None else (0.5, 0.5, 0.5)
    geoms = {}
    for g in root.findall(".//c:library_geometries/c:geometry", _NS):
        mesh = g.find("c:mesh", _NS)
        if mesh is None:
            continue
        sources = {}
        for s in mesh.findall("c:source", _NS):
            fa = s.find("c:float_array", _NS)
            acc = s.find(".//c:accessor", _NS)
            stride = int(acc.get("stride", 3)) if acc is not None else 3
            sources[s.get("id")] = np.array(fa.text.split(), dtype=float).reshape(-1, stride)[:, :3]
        verts_el = mesh.find("c:vertices", _NS)
        pos_src = verts_el.find("c:input[@semantic='POSITION']", _NS).get("source")[1:]
        positions = sources[pos_src]
        prims = []
        for prim in mesh:
            tag = prim.tag.split("}")[-1]
            if tag not in ("triangles", "polylist"):
                continue
            inputs = prim.findall("c:input", _NS)
            stride = max(int(i.get("offset", 0)) for i in inputs) + 1
            voff = int(next(i for i in inputs if i.get("semantic") == "VERTEX").get("offset", 0))
            p = prim.find("c:p", _NS)
            if p is None or not p.text:
                continue
            idx = np.array(p.text.split(), dtype=np.int64).reshape(-1, stride)[:, voff]
            if tag == "triangles":
                faces = idx.reshape(-1, 3)
            else:
                vcount = np.array(prim.find("c:vcount", _NS).text.split(), dtype=np.int64)
                if np.all(vcount == 3):
                    faces = idx.reshape(-1, 3)
                else:
                    tris, k = [], 0
                    for n in vcount:
                        poly = idx[k:k + n]
                        tris.extend((poly[0], poly[j], poly[j + 1]) for j in range(1, n - 1))
                        k += n
                    faces = np.array(tris, dtype=np.int64).reshape(-1, 3)
            prims.append((prim.get("material"), faces))
        geoms[g.get("id")] = (positions, prims)

    out = []

    def walk(node, T):
        T = T @ _node_matrix(node)
        for ig in node.findall("c:instance_geometry", _NS):
            gid = ig.get("url", "#")[1:]
            if gid not in geoms:
                continue
            binds = {im.get("symbol"): im.get("target", "#")[1:] for im in ig.findall(".//c:instance_material", _NS)}
            positions, prims = geoms[gid]
            M = fix @ T
            V = (positions * scale) @ M[:3, :3].T + M[:3, 3] * scale
            for sym, faces in prims:
                rgb = materials.get(binds.get(sym, sym), (0.5, 0.5, 0.5))
                out.append((V, faces, rgb))
        for child in node.findall("c:node", _NS):
            walk(child, T)

    for vs in root.findall(".//c:library_visual_scenes/c:visual_scene", _NS):
        for node in vs.findall("c:node", _NS):
            walk(node, np.eye(4))
    return tuple(out)


def cluster_decimate(V: np.ndarray, F: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering simplification: merge vertices in the same ``cell``-sized grid box.

    Returns the used cluster means (float32) and the surviving, non-degenerate, unique faces.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if cell <= 0:
        raise ValueError(f"cell = {cell!r} is invalid: the grid size must be > 0")
    used = np.unique(F)
    key = np.floor(V[used] / cell).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    n = int(inv.max()) + 1
    sums = np.zeros((n, 3))
    np.add.at(sums, inv, V[used])
    counts = np.bincount(inv, minlength=n)[:, None]
    means = sums / counts
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = inv
    G = remap[F]
    ok = (G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2])
    G = G[ok]
    _, first = np.unique(np.sort(G, axis=1), axis=0, return_index=True)
    G = G[np.sort(first)]
    keep = np.unique(G)
    re2 = np.full(n, -1, dtype=np.int64)
    re2[keep] = np.arange(len(keep))
    return means[keep].astype(np.float32), re2[G].astype(np.uint32)


@functools.lru_cache(maxsize=64)
def mesh_parts(path: str, decimate: float | None) -> tuple:
    """``read_dae`` grouped by colour and optionally decimated: tuple of ``(V float32, F uint32, rgb)``."""
    parts = {}
    for V, F, rgb in read_dae(path):
        base = 0
        if rgb in parts:
            Vs, Fs = parts[rgb]
            base = sum(len(v) for v in Vs)
            Vs.append(V)
            Fs.append(F + base)
        else:
            parts[rgb] = ([V], [F])
    out = []
    for rgb, (Vs, Fs) in parts.items():
        V, F = np.vstack(Vs), np.vstack(Fs)
        if decimate:
            V, F = cluster_decimate(V, F, decimate)
        else:
            V, F = V.astype(np.float32), F.astype(np.uint32)
        if len(F):
            out.append((V, F, rgb))
    return tuple(out)


# ----------------------------------------------------------------------------- meshcat plumbing


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


class OfflineWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that records commands instead of sending them.

    Like meshcat's server tree, a later ``set_object``/``set_transform``/``set_property`` on the same
    path replaces the earlier one, so the export holds the final scene plus its animation.
    """

    def __init__(self, forward=None):
        self.commands: dict[tuple, bytes] = {}
        self.forward = forward

    def send(self, command):
        import umsgpack

        data = command.lower()
        kind = data["type"]
        if kind == "delete":
            prefix = data["path"]
            self.commands = {k: v for k, v in self.commands.items() if not k[1].startswith(prefix)}
        else:
            key = (kind, data.get("path", ""), data.get("property", ""))
            self.commands.pop(key, None)  # re-insert at the end: order of last change
            self.commands[key] = umsgpack.packb(data)
        if self.forward is not None:
            self.forward.send(command)

    def close(self):
        pass

    def html(self, title: str = "hrc cell") -> str:
        """One self-contained HTML page: meshcat's viewer inlined, the commands replayed in order."""
        import meshcat

        js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
        js = js.replace("</script", "<\\/script")
        order = {"set_object": 0, "set_property": 1, "set_transform": 1, "set_animation": 2}
        keys = sorted(self.commands, key=lambda k: order.get(k[0], 1))  # stable: keeps insertion order
        blobs = ",\n".join('"' + base64.b64encode(self.commands[k]).decode("ascii") + '"' for k in keys)
        return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var hrcCommands = [
{blobs}
];
function hrcDecode(s) {{ var b = atob(s); var a = new Uint8Array(b.length);
  for (var i = 0; i < b.length; i++) a[i] = b.charCodeAt(i); return a; }}
for (var i = 0; i < hrcCommands.length; i++) viewer.handle_command_bytearray(hrcDecode(hrcCommands[i]));
</script>
</body>
</html>
"""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_SERVE = r"""
import sys, tornado.web
_listen = tornado.web.Application.listen
def listen(self, port, address="127.0.0.1", **kw):
    return _listen(self, port, address="127.0.0.1", **kw)
tornado.web.Application.listen = listen
from meshcat.servers import zmqserver
sys.argv = ["meshcat-server", "--zmq-url", sys.argv[1]]
zmqserver.main()
"""


class LocalServer:
    """meshcat's ZMQ/websocket bridge in a subprocess, both of its sockets bound to 127.0.0.1.

    meshcat's own ``meshcat-server`` binds ZMQ to 127.0.0.1 but its HTTP/websocket port on every
    interface; here tornado's ``listen`` is pinned to 127.0.0.1. Use as a context manager or call
    :meth:`close` (kills only this process).
    """

    def __init__(self, zmq_port: int | None = None, timeout: float = 20.0):
        self.zmq_url = f"tcp://127.0.0.1:{zmq_port or _free_port()}"
        self.proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVE, self.zmq_url],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        self.web_url = None
        import select
        import time

        t_end = time.monotonic() + timeout
        buf = b""
        while self.web_url is None:
            if self.proc.poll() is not None:
                raise RuntimeError(f"meshcat server exited: {self.proc.stderr.read().decode(errors='replace')[-2000:]}")
            if time.monotonic() > t_end:
                self.close()
                raise RuntimeError("meshcat server did not start in time")
            r, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            if r:
                buf += os.read(self.proc.stdout.fileno(), 4096)
                m = re.search(rb"web_url=(\S+)", buf)
                if m:
                    self.web_url = m.group(1).decode()

    def visualizer(self):
        import meshcat

        return meshcat.Visualizer(zmq_url=self.zmq_url)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for f in (self.proc.stdout, self.proc.stderr):
            if f:
                f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_server(zmq_port: int | None = None) -> LocalServer:
    """Start a meshcat server listening on 127.0.0.1 only; see :class:`LocalServer`."""
    return LocalServer(zmq_port)


# ----------------------------------------------------------------------------- the scene

FLOOR_Z = -0.924
"""Height (m) of the floor in ``base``: the bottom of Baxter's pedestal mesh."""
PART_SIZE = (0.08, 0.05, 0.02)
"""Drawn size (m) of a part box: a stand-in for the face plate, I-drive and switch row (Fig. 9a)."""
HAND_RADIUS = 0.045
FACE_WIDTH = 0.218
"""Width (m) of the face texture: the URDF's display box is 0.218 m wide."""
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
        self.link_names = sorted({v.link for v in urdf_visuals()})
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

        for vis in urdf_visuals():
            node = self._root("robot", vis.link, f"v{vis.index}")
            if vis.kind == "mesh":
                if self.mesh == "dae":
                    node.set_object(g.DaeMeshGeometry.from_file(str(vis.filename)),
                                    g.MeshLambertMaterial(color=_hex(vis.rgba)))
                else:
                    for j, (V, F, rgb) in enumerate(mesh_parts(str(vis.filename), self.decimate)):
                        node[f"p{j}"].set_object(g.TriangularMeshGeometry(V * np.array(vis.size, dtype=np.float32), F),
                                                 g.MeshLambertMaterial(color=_hex(rgb)))
            elif vis.kind == "box":
                node.set_object(g.Box(list(vis.size)), g.MeshLambertMaterial(color=_hex(vis.rgba)))
            elif vis.kind == "cylinder":
                # three.js cylinders run along y, URDF cylinders along z
                node["c"].set_object(g.Cylinder(vis.size[1], vis.size[0]), g.MeshLambertMaterial(color=_hex(vis.rgba)))
                Rx = np.eye(4)
                Rx[:3, :3] = _rpy(math.pi / 2, 0, 0)
                node["c"].set_transform(Rx)
            elif vis.kind == "sphere":
                node.set_object(g.Sphere(vis.size[0]), g.MeshLambertMaterial(color=_hex(vis.rgba)))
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

        from . import faces
        from .emotion import EXPRESSIONS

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
            p.set_object(g.Cylinder(0.002, self.pupil_radius_m), g.MeshBasicMaterial(color=_hex([c / 255 for c in faces.PUPIL_COLOR])))
        self.set_face("happy")

    # -- state setters
    def set_camera(self, position, target):
        """Orbit camera at ``position`` looking at ``target`` (both in ``base``)."""
        d = np.asarray(position, float) - np.asarray(target, float)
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
        if p is None or not np.isfinite(np.asarray(p, float)).all():
            self._root("hand").set_property("visible", False)
            return
        self._root("hand").set_property("visible", True)
        self._root("hand").set_transform(_translation(np.asarray(p, float)))

    def set_part(self, name: str, p):
        import meshcat.geometry as g

        node = self._root("parts", name)
        if ("set_object", f"/meshcat/{self.ROOT}/parts/{name}", "") not in self.window.commands:
            node.set_object(g.Box(list(PART_SIZE)), g.MeshLambertMaterial(color=0x636363))
        node.set_transform(_translation(np.asarray(p, float)))

    def pupil_transforms(self, look) -> list[np.ndarray]:
        """Poses of the two pupil discs in the face frame for a pupil offset ``look``."""
        from . import faces

        out = []
        R = np.eye(4)
        R[:3, :3] = _rpy(math.pi / 2, 0, 0)  # cylinder axis (y) -> panel normal (z)
        for (u, v) in faces.pupil_centers(look):
            x, y = faces.pixel_to_panel(u, v, FACE_WIDTH)
            T = _translation([x, y, 0.007]) @ R
            out.append(T)
        return out

    def set_face(self, expression: str, hand=None):
        """Show ``expression`` on the head display, pupils toward ``hand`` (base frame) if given."""
        from . import faces
        from .emotion import EXPRESSIONS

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
    if not fps > 0:
        raise ValueError(f"fps = {fps!r} is invalid: must be > 0")
    t = log["t"].to_numpy(float)
    grid = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    idx = np.unique(np.clip(np.searchsorted(t, grid), 0, len(t) - 1))
    idx = np.unique(np.r_[idx, len(t) - 1])
    return log.iloc[idx].reset_index(drop=True)


def record_trial(log, params: Params = DEFAULT, paths: dict | None = None, fps: float = 10.0,
                 scene: CellScene | None = None, max_frames: int = 600, **scene_kw) -> CellScene:
    """A whole trial log as a meshcat animation (arm links, hand, parts, face switches, pupils).

    ``log``: DataFrame with ``t`` (s), ``q_s0..q_w2`` (rad), ``hand_x/y/z`` (m, base frame, NaN
    when tracking is lost), ``emotion``, and optionally ``part_<name>_x/y/z``. The log is
    decimated to ``fps`` frames per second of trial time, lowered so that there are at most
    ``max_frames`` frames (about 2.4 kB each in the page); the animation plays in real time.
    """
    from meshcat.animation import Animation

    from . import faces
    from .emotion import EXPRESSIONS

    check_log(log)
    bad = set(log["emotion"]) - set(EXPRESSIONS)
    if bad:
        raise ValueError(f"log['emotion'] has values {sorted(bad)}: must be in {EXPRESSIONS}")
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise ValueError(f"max_frames = {max_frames!r} is invalid: must be an integer >= 2")
    span = float(log["t"].iloc[-1] - log["t"].iloc[0])
    if span * fps > max_frames - 1:
        fps = (max_frames - 1) / span
    frames = decimate_log(log, fps)
    sc = scene or CellScene(params=params, paths=paths, **scene_kw)
    parts = _log_parts(frames)
    first = frames.iloc[0]
    for p in parts:
        sc.set_part(p, [first[f"part_{p}_{a}"] for a in "xyz"])
    sc.set_arm(first[list(Q_COLUMNS)].to_numpy(float))
    anim = Animation(default_framerate=fps)
    t0 = float(frames["t"].iloc[0])
    moving = _moving_links(sc)
    Q = frames[list(Q_COLUMNS)].to_numpy(float)
    P = frames[["hand_x", "hand_y", "hand_z"]].to_numpy(float)
    prev_face = None
    prev_hand_ok = None
    for k in range(len(frames)):
        fk_ = int(round((float(frames["t"].iloc[k]) - t0) * fps))
        with anim.at_frame(sc.vis, fk_) as fr:
            poses = sc.link_poses(Q[k])
            for n in moving:
                fr[sc.ROOT]["robot"][n].set_transform(poses[n])
            hand_ok = bool(np.isfinite(P[k]).all())
            if hand_ok:
                fr[sc.ROOT]["hand"].set_transform(_translation(P[k]))
            if hand_ok != prev_hand_ok:
                fr[sc.ROOT]["hand"].set_property("visible", "boolean", hand_ok)
                prev_hand_ok = hand_ok
            face = frames["emotion"].iloc[k]
            if face != prev_face:
                for e in EXPRESSIONS:
                    fr[sc.ROOT]["face"][e].set_property("visible", "boolean", e == face)
                prev_face = face
            look = faces.pupil_offset(P[k] if hand_ok else None, sc._face_pose)
            for i, T in enumerate(sc.pupil_transforms(look)):
                fr[sc.ROOT]["face"][f"pupil{i}"].set_transform(T)
            for p in parts:
                xyz = [float(frames[f"part_{p}_{a}"].iloc[k]) for a in "xyz"]
                if np.isfinite(xyz).all():
                    fr[sc.ROOT]["parts"][p].set_transform(_translation(xyz))
    sc.set_face(str(first["emotion"]), P[0] if np.isfinite(P[0]).all() else None)
    sc.vis.set_animation(anim, play=True, repetitions=1)
    return sc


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
    S_R, S_H from simple ramps. For figures and tests until ``hrc.trial.run_trial`` logs real trials.
    """
    import pandas as pd

    from . import emotion

    if not duration > 0 or not rate > 0:
        raise ValueError("duration and rate must be > 0")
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
