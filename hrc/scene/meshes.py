"""Baxter's COLLADA meshes as triangle lists, and their simplification for the meshcat scene.

The URDF's visuals (:func:`hrc.baxter.visuals`) point at ``.DAE`` files, about 25 MB of text in
all. :func:`read_dae` reads one file into triangles (``<triangles>`` and ``<polylist>``, node
transforms, the unit), :func:`cluster_decimate` simplifies a triangle mesh by vertex clustering,
and :func:`mesh_parts` groups a file's triangles by colour and simplifies them: what
:class:`hrc.scene.cell_scene.CellScene` draws by default (an 8 mm grid keeps Baxter recognisable and a page
a few MB).
"""
from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .. import _checks

_NS = {"c": "http://www.collada.org/2005/11/COLLADASchema"}
_GREY = (0.5, 0.5, 0.5)


def _node_matrix(node) -> np.ndarray:
    """The 4x4 transform of a ``<node>``: its ``matrix``/``translate``/``rotate``/``scale`` in order."""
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


def _materials(root) -> dict[str, tuple]:
    """Material id -> diffuse RGB, through the materials' effects (grey when a colour is missing)."""
    effects = {}
    for eff in root.findall(".//c:library_effects/c:effect", _NS):
        col = eff.find(".//c:diffuse/c:color", _NS)
        effects[eff.get("id")] = tuple(float(v) for v in col.text.split()[:3]) if col is not None else _GREY
    materials = {}
    for m in root.findall(".//c:library_materials/c:material", _NS):
        ie = m.find("c:instance_effect", _NS)
        materials[m.get("id")] = effects.get(ie.get("url", "#")[1:], _GREY) if ie is not None else _GREY
    return materials


def _faces(prim, tag: str) -> np.ndarray | None:
    """Vertex indices (m, 3) of a ``<triangles>`` or ``<polylist>`` (polygons fan-triangulated)."""
    inputs = prim.findall("c:input", _NS)
    stride = max(int(i.get("offset", 0)) for i in inputs) + 1
    voff = int(next(i for i in inputs if i.get("semantic") == "VERTEX").get("offset", 0))
    p = prim.find("c:p", _NS)
    if p is None or not p.text:
        return None
    idx = np.array(p.text.split(), dtype=np.int64).reshape(-1, stride)[:, voff]
    if tag == "triangles":
        return idx.reshape(-1, 3)
    vcount = np.array(prim.find("c:vcount", _NS).text.split(), dtype=np.int64)
    if np.all(vcount == 3):
        return idx.reshape(-1, 3)
    tris, k = [], 0
    for n in vcount:
        poly = idx[k:k + n]
        tris.extend((poly[0], poly[j], poly[j + 1]) for j in range(1, n - 1))
        k += n
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _geometries(root) -> dict[str, tuple]:
    """Geometry id -> (positions (n, 3), [(material symbol, faces (m, 3))])."""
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
        positions = sources[verts_el.find("c:input[@semantic='POSITION']", _NS).get("source")[1:]]
        prims = []
        for prim in mesh:
            tag = prim.tag.split("}")[-1]
            faces = _faces(prim, tag) if tag in ("triangles", "polylist") else None
            if faces is not None:
                prims.append((prim.get("material"), faces))
        geoms[g.get("id")] = (positions, prims)
    return geoms


@functools.lru_cache(maxsize=64)
def read_dae(path: str) -> tuple:
    """Triangles of a COLLADA file: a tuple of ``(vertices (n,3) float, faces (m,3) int, rgb)``.

    Handles ``<triangles>`` and ``<polylist>`` (fan-triangulated), node transforms and the unit.
    Enough for the Baxter meshes. A missing file raises FileNotFoundError naming ``path``.
    """
    if not isinstance(path, str) or not Path(path).is_file():
        raise FileNotFoundError(f"path = {path!r} is invalid: must name an existing COLLADA (.dae) file")
    root = ET.parse(path).getroot()
    unit = root.find(".//c:asset/c:unit", _NS)
    scale = float(unit.get("meter")) if unit is not None and unit.get("meter") else 1.0
    # The up_axis tag is ignored on purpose: Baxter's base_link.DAE says Y_UP but its vertices are
    # already z-up in the link frame (its height runs along z), as ROS's own loaders treat it.
    materials, geoms = _materials(root), _geometries(root)
    out = []

    def walk(node, T):
        T = T @ _node_matrix(node)
        for ig in node.findall("c:instance_geometry", _NS):
            gid = ig.get("url", "#")[1:]
            if gid not in geoms:
                continue
            binds = {im.get("symbol"): im.get("target", "#")[1:] for im in ig.findall(".//c:instance_material", _NS)}
            positions, prims = geoms[gid]
            V = (positions * scale) @ T[:3, :3].T + T[:3, 3] * scale
            for sym, faces in prims:
                out.append((V, faces, materials.get(binds.get(sym, sym), _GREY)))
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
    cell = _checks.number(cell, "cell", "the grid size must be > 0 (m)", lambda x: x > 0)
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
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
    """``read_dae`` grouped by colour and optionally decimated (``decimate``: grid size in m, or
    None/0 for the full mesh): tuple of ``(V float32, F uint32, rgb)``."""
    if decimate:
        _checks.number(decimate, "decimate", "must be None, 0 or a grid size > 0 (m)", lambda x: x > 0)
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
