"""Baxter, from example-robot-data's ``baxter_description`` URDF (BSD): one source of truth.

placo (pinocchio) loads the URDF as it is; ``hrc.cell`` builds the MuJoCo model from the same
file. The experiment uses one arm, ``ARM``; the other stays at ``NEUTRAL``.

``ARM = "left"``: in our cell (Fig. 3) the robot bin sits on Baxter's left and the worker
stands across the table; either arm would do (they mirror each other), the left one keeps the
robot bin out of the worker's reach.
"""
from __future__ import annotations

import functools
import os
import site
from pathlib import Path

import numpy as np

from . import _checks

ARM = "left"
"""The working arm of the experiment."""

JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
NEUTRAL = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
"""Baxter's neutral arm pose (s0..w2), the rest pose of both arms."""


def _check_arm(arm: str) -> None:
    if arm not in ("left", "right"):
        raise ValueError(f"arm = {arm!r} is invalid: must be 'left' or 'right'")


def joints(arm: str = ARM) -> tuple[str, ...]:
    """The seven joint names of ``arm`` in order s0..w2, as in the URDF (``left_s0`` ...)."""
    _check_arm(arm)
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


@functools.lru_cache(maxsize=1)
def _shared_robot():
    return load_robot()


@functools.lru_cache(maxsize=2)
def limits(arm: str = ARM) -> dict[str, np.ndarray]:
    """Joint limits of ``arm`` from the URDF: ``lower``, ``upper`` (rad), ``velocity`` (rad/s).

    Read from the URDF's ``<limit>`` tags (no placo load, so ``hrc.cell`` builds fast); the
    tests check they equal the limits placo/pinocchio read from the same file."""
    import xml.etree.ElementTree as ET

    _check_arm(arm)
    root = ET.parse(urdf_path()).getroot()
    tags = {j.get("name"): j.find("limit") for j in root.findall("joint")}
    out = {k: np.array([float(tags[n].get(k)) for n in joints(arm)]) for k in ("lower", "upper", "velocity")}
    for v in out.values():
        v.setflags(write=False)
    return out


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
    lim = limits(arm)
    return rng.uniform(lim["lower"] + margin, lim["upper"] - margin)
