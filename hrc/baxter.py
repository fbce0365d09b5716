"""Baxter, from example-robot-data's ``baxter_description`` URDF (BSD): one source of truth.

placo (pinocchio) loads the URDF as it is. This module is the one reader of the file's XML: it is
parsed once (:func:`urdf_root`, cached) and what the other modules need is read from that tree here:
the joint :func:`limits`, the link :func:`visuals` the meshcat scene draws (``hrc.scene.cell_scene``), the
collision radii and the mesh-free URDF text MuJoCo compiles (:func:`collision_radii`,
:func:`mujoco_urdf`, for ``hrc.cell.model.cell_mjcf``). The experiment uses one arm, ``ARM``; the other stays
at ``NEUTRAL``.

``ARM = "left"``: in our cell (Fig. 3) the robot bin sits on Baxter's left and the worker
stands across the table; either arm would do (they mirror each other), the left one keeps the
robot bin out of the worker's reach.
"""
from __future__ import annotations

import copy
import functools
import math
import os
import site
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _checks

ARM = "left"
"""The working arm of the experiment."""

JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
NEUTRAL = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
"""Baxter's neutral arm pose (s0..w2), the rest pose of both arms."""


def check_arm(arm: str) -> None:
    """``arm`` must be one of Baxter's two arms, "left" or "right"."""
    if arm not in ("left", "right"):
        raise ValueError(f"arm = {arm!r} is invalid: must be 'left' or 'right'")


def joints(arm: str = ARM) -> tuple[str, ...]:
    """The seven joint names of ``arm`` in order s0..w2, as in the URDF (``left_s0`` ...)."""
    check_arm(arm)
    return tuple(f"{arm}_{j}" for j in JOINT_SUFFIXES)


JOINTS = joints(ARM)
EE_FRAME = f"{ARM}_gripper"
"""The URDF frame at the gripper's end point: the controlled point x of eq. (1)."""


def share_dir() -> Path:
    """example-robot-data's ``share`` folder (``package://`` URIs resolve against it)."""
    for root in [*site.getsitepackages(), site.getusersitepackages()]:
        cand = Path(root) / "cmeel.prefix" / "share"
        if (cand / "example-robot-data").is_dir():
            return cand
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)")


def urdf_path() -> Path:
    """Path of the Baxter URDF shipped by example-robot-data."""
    return share_dir() / "example-robot-data" / "robots" / "baxter_description" / "urdf" / "baxter.urdf"


def _ros_package_path() -> None:
    share = str(share_dir())
    paths = os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)
    if share not in paths:
        os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join([share, *[p for p in paths if p]])


def load_robot():
    """A fresh placo ``RobotWrapper`` of Baxter (base frame = world), both arms at ``NEUTRAL``."""
    import placo

    _ros_package_path()
    robot = placo.RobotWrapper(str(urdf_path()), placo.Flags.ignore_collisions)
    for arm in ("left", "right"):
        for name, val in zip(joints(arm), NEUTRAL):
            robot.set_joint(name, float(val))
    robot.update_kinematics()
    return robot


@functools.cache
def _shared_robot():
    return load_robot()


@functools.cache
def urdf_root() -> ET.Element:
    """The parsed Baxter URDF (``<robot>`` element), read once. Shared: do not mutate it."""
    return ET.parse(urdf_path()).getroot()


@functools.cache
def limits(arm: str = ARM) -> dict[str, np.ndarray]:
    """Joint limits of ``arm`` from the URDF: ``lower``, ``upper`` (rad), ``velocity`` (rad/s).

    Read from the URDF's ``<limit>`` tags (no placo load, so ``hrc.cell.sim`` builds fast); the
    tests check they equal the limits placo/pinocchio read from the same file."""
    check_arm(arm)
    tags = {j.get("name"): j.find("limit") for j in urdf_root().findall("joint")}
    out = {k: np.array([float(tags[n].get(k)) for n in joints(arm)]) for k in ("lower", "upper", "velocity")}
    for v in out.values():
        v.setflags(write=False)
    return out


@functools.cache
def collision_radii() -> tuple[tuple[str, float], ...]:
    """``(link, radius)`` of each link's first collision cylinder in the URDF (the link's own
    thickness), sorted by link name."""
    out = {}
    for link in urdf_root().findall("link"):
        for col in link.findall("collision"):
            cyl = col.find("geometry/cylinder")
            if cyl is not None:
                out[link.get("name")] = float(cyl.get("radius"))
                break
    return tuple(sorted(out.items()))


@functools.cache
def mujoco_urdf() -> bytes:
    """The URDF as MuJoCo's importer should read it (bytes, us-ascii): the ``<visual>`` and
    ``<collision>`` elements that point at COLLADA meshes removed (MuJoCo cannot read them) and a
    ``<mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>`` block added, so that
    the fixed links (``base``, ``left_gripper`` ...) stay bodies."""
    root = copy.deepcopy(urdf_root())
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                if el.find("geometry/mesh") is not None:
                    link.remove(el)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="false")
    return ET.tostring(root)


# ----------------------------------------------------------------------------- visuals

def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF roll-pitch-yaw (rad) as a rotation matrix: ``Rz(y) @ Ry(p) @ Rx(r)``."""
    r, p, y = (_checks.number(v, n, "must be a finite angle (rad)") for v, n in ((r, "r"), (p, "p"), (y, "y")))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _origin(el) -> np.ndarray:
    """4x4 transform of a URDF ``<origin xyz rpy>`` element (identity if absent), read-only."""
    T = np.eye(4)
    if el is not None:
        xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
        T[:3, :3] = rpy_matrix(*rpy)
        T[:3, 3] = xyz
    T.setflags(write=False)
    return T


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of the URDF: the link it hangs on, its origin in the link frame, its shape.

    ``kind`` is ``"mesh"`` (``filename``, ``size`` = the mesh scale), ``"box"`` (``size`` = edge
    lengths), ``"cylinder"`` (``size`` = (radius, length)) or ``"sphere"`` (``size`` = (radius,))."""

    link: str
    index: int
    origin: np.ndarray
    kind: str
    size: tuple
    filename: Path | None
    rgba: tuple

    def __post_init__(self):
        _checks.choice(self.kind, "Visual.kind", VISUAL_KINDS)
        if np.shape(self.origin) != (4, 4):
            raise ValueError(f"Visual.origin has shape {np.shape(self.origin)}: expected a 4x4 transform")


VISUAL_KINDS = ("mesh", "box", "cylinder", "sphere")
"""The URDF geometry kinds the scene draws."""


def _rgba(text: str) -> tuple:
    return tuple(float(v) for v in text.split())


def _shape(g: ET.Element, share: Path) -> tuple[Path | None, tuple] | None:
    """``(filename, size)`` of a ``<geometry>`` child, or None for a shape the scene cannot draw."""
    if g.tag == "mesh":
        uri = g.get("filename")
        fname = share / uri.replace("package://", "") if uri.startswith("package://") else Path(uri)
        return fname, tuple(float(v) for v in g.get("scale", "1 1 1").split())
    if g.tag == "box":
        return None, tuple(float(v) for v in g.get("size").split())
    if g.tag == "cylinder":
        return None, (float(g.get("radius")), float(g.get("length")))
    if g.tag == "sphere":
        return None, (float(g.get("radius")),)
    return None


@functools.cache
def visuals() -> tuple[Visual, ...]:
    """All visuals of the URDF, ``package://`` mesh paths resolved against :func:`share_dir`;
    colours from the visual's own ``<material><color>`` or the URDF's named materials (grey if none)."""
    root = urdf_root()
    colors = {m.get("name"): _rgba(m.find("color").get("rgba"))
              for m in root.findall("material") if m.find("color") is not None}
    share = share_dir()
    out = []
    for link in root.findall("link"):
        for i, vis in enumerate(link.findall("visual")):
            geom = vis.find("geometry")
            shape = None if geom is None or len(geom) == 0 else _shape(geom[0], share)
            if shape is None:
                continue
            mat = vis.find("material")
            rgba = (0.6, 0.6, 0.6, 1.0)
            if mat is not None:
                c = mat.find("color")
                rgba = _rgba(c.get("rgba")) if c is not None else colors.get(mat.get("name"), rgba)
            out.append(Visual(link.get("name"), i, _origin(vis.find("origin")), geom[0].tag, shape[1], shape[0], rgba))
    return tuple(out)


def check_vector(x, size: int, name: str, what: str) -> np.ndarray:
    """``x`` as a finite float vector of ``size`` values; ValueError naming ``name`` and ``what`` otherwise
    (strings and bools refused; :func:`hrc._checks.vector`)."""
    return _checks.vector(x, size, name, what)


def check_number(value, name: str, rule: str = "must be finite", ok=lambda x: True) -> float:
    """``value`` as a float if it is a finite real number (not a bool, not a string) for which ``ok``
    holds; otherwise ValueError "``name`` = value is invalid: ``rule``" (:func:`hrc._checks.number`)."""
    return _checks.number(value, name, rule, ok)


def check_q(q, name: str = "q") -> np.ndarray:
    """``q`` as a float array of the working arm's 7 joints; ValueError if wrong length or not finite."""
    return check_vector(q, 7, name, "7 joint values (s0..w2)")


def set_arm(robot, q, arm: str = ARM) -> None:
    """Write the 7 joint values ``q`` of ``arm`` into a placo robot and update its kinematics."""
    q = check_q(q)
    for name, val in zip(joints(arm), q):
        robot.set_joint(name, float(val))
    robot.update_kinematics()


def fk(q, frame: str | None = None, arm: str = ARM) -> np.ndarray:
    """Forward kinematics, eq. (1): the 4x4 pose of ``frame`` in Baxter's ``base`` frame."""
    robot = _shared_robot()
    set_arm(robot, q, arm)
    frame = frame or f"{arm}_gripper"
    try:
        return np.array(robot.get_T_world_frame(frame))
    except Exception as exc:  # placo raises a bare RuntimeError for unknown frames
        raise ValueError(f"frame = {frame!r} is not a frame of the Baxter URDF") from exc


def random_q(rng: np.random.Generator, margin: float = 0.05, arm: str = ARM) -> np.ndarray:
    """A configuration drawn uniformly inside the joint limits (shrunk by ``margin`` rad)."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r} is invalid: must be a numpy Generator (np.random.default_rng(seed))")
    lim = limits(arm)
    half = float(np.min(lim["upper"] - lim["lower"])) / 2
    margin = _checks.number(margin, "margin", f"must be >= 0 and < {half:.4f} rad (half the narrowest joint range)",
                            lambda x: 0 <= x < half)
    return rng.uniform(lim["lower"] + margin, lim["upper"] - margin)
