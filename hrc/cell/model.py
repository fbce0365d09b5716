"""The model of the hybrid cell of Fig. 1(b) / Fig. 3 in MuJoCo (MJCF through ``dm_control.mjcf``):
Baxter, a table, two bins, the shared workspace, the parts of the center console (Section V-D) and
the worker's hand; and the joint-velocity command the cell accepts (:func:`safe_qdot`).
:class:`hrc.cell.sim.CellSim` steps this model; :mod:`hrc.cell.env` wraps it as a composer task.

One source of truth: Baxter's MuJoCo model is *generated* from example-robot-data's URDF
(``hrc.baxter.urdf_path()``), the file placo loads, as :func:`hrc.baxter.mujoco_urdf` gives it.
MuJoCo cannot read the URDF's DAE meshes, so they are dropped and the links are drawn with primitives placed from the URDF's own frames
(a capsule from each link's origin to its child joint, radius = the URDF collision cylinder's).
A ``<mujoco><compiler fusestatic="false"/></mujoco>`` block keeps the fixed links (``base``,
``left_gripper`` ...) as bodies, so the XML that ``mujoco.mj_saveLastXML`` writes parses in
``dm_control.mjcf``. The build is cached in memory; nothing is written into the package.

Modelling choices (see chapter 01):

- the world frame *is* Baxter's ``base`` frame (x ahead, y left, z up), the frame of
  ``CellParams`` and of ``hrc.baxter.fk``;
- the working arm (``hrc.baxter.ARM``) has MuJoCo ``velocity`` actuators (Baxter's joint
  velocity mode) with gain ``ControlParams.kv_servo``; the other arm has stiff ``position``
  actuators holding ``NEUTRAL``; every robot body has ``gravcomp="1"`` (Baxter compensates
  gravity itself), the head pan and gripper fingers are frozen at 0 (their joints are removed);
- the URDF's joint efforts are not imposed: a clamped servo torque defeats the implicit
  integration of the stiff velocity servo (it rings); Baxter's own servo is not torque-bound
  at these light loads either;
- MuJoCo's island sleeping is on: parts at rest in a bin cost nothing per step;
- the robot's geoms do not collide (the velocity servo plays back kinematics, as on Baxter);
  parts collide with the table, bins and pad but not with each other;
- a part is attached by teleporting it into the gripper (or under the hand) and switching on a
  weld equality; while held it is weightless (``body_gravcomp``), so it does not load the servo;
  release switches the weld off and the part drops onto whatever is below.
"""
from __future__ import annotations

import functools
import math
import os
import tempfile

import mujoco
import numpy as np

from .. import _checks, baxter
from ..params import DEFAULT, Params

PARTS = ("face_plate", "i_drive", "switch_row")
"""The three parts of the center console (Section V-D): the worker fetches the face plate,
the robot the I-drive and the switch row. The cell holds ``N_p`` copies of each, named
``"<kind>_<i>"`` (``"i_drive_0"`` ...)."""

HAND = "hand"
"""Name of the mocap body of the worker's hand."""

_OTHER = {"left": "right", "right": "left"}
_HOLD_KP = 500.0  # stiffness of the position actuators that hold the idle arm (N m / rad)
LIMIT_MARGIN = 0.01
"""rad: joints are kept this far inside their URDF position limits; covers the servo lag
(``|qdot| tau < 5e-3`` rad) when braking at a limit."""


# --------------------------------------------------------------------------- URDF -> MJCF

@functools.cache
def _baxter_urdf_xml() -> tuple[str, tuple, tuple]:
    """MuJoCo's own import of the Baxter URDF (:func:`hrc.baxter.mujoco_urdf`, meshes stripped), as
    an MJCF string (cached).

    Also returns the URDF link radii (:func:`hrc.baxter.collision_radii`) and every body's
    (pos, quat) at full double precision: ``mj_saveLastXML`` prints 6 significant digits, which
    would cost ~1e-6 rad of FK accuracy."""
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "baxter.urdf")
        with open(src, "wb") as fh:
            fh.write(baxter.mujoco_urdf())
        model = mujoco.MjModel.from_xml_path(src)
        out = os.path.join(tmp, "baxter.xml")
        mujoco.mj_saveLastXML(out, model)
        with open(out) as fh:
            xml = fh.read()
    frames = tuple((model.body(i).name, tuple(model.body_pos[i]), tuple(model.body_quat[i]))
                   for i in range(1, model.nbody))
    return xml, baxter.collision_radii(), frames


def _capsules_from_frames(body, radii: dict[str, float]) -> None:
    """Draw each robot link as capsules from its origin to its child joints (URDF frames)."""
    for child in body.body:
        pos = np.zeros(3) if child.pos is None else np.asarray(child.pos, float)
        if np.linalg.norm(pos) > 0.02:
            r = radii.get(body.name, 0.03)
            body.add("geom", name=f"{body.name}__to__{child.name}", type="capsule",
                     fromto=np.r_[np.zeros(3), pos], size=[r], rgba=_robot_rgba(body.name),
                     contype=0, conaffinity=0, group=1)
        _capsules_from_frames(child, radii)


def _robot_rgba(name: str):
    if "gripper" in name or "finger" in name:
        return [0.15, 0.15, 0.15, 1.0]
    if "wrist" in name or "hand" in name:
        return [0.25, 0.25, 0.25, 1.0]
    return [0.75, 0.12, 0.12, 1.0]  # Baxter red


def _add_robot(root, params: Params, arm: str) -> None:
    """Turn the imported URDF into the controlled robot (in place)."""
    _, radii, frames = _baxter_urdf_xml()
    radii = dict(radii)
    base = root.find("body", "base")
    for name, pos, quat in frames:  # restore the URDF frames at full precision
        body = root.find("body", name)
        body.pos, body.quat = list(pos), list(quat)
    # freeze the head and the gripper fingers: placo keeps them at 0 too (and drop the
    # finger mimic constraint the importer made)
    for eq in list(root.equality.all_children()):
        eq.remove()
    for j in list(root.find_all("joint")):
        if j.name == "head_pan" or "finger" in j.name:
            j.remove()
        else:
            # the URDF efforts clamp the servo torque; a clamped force breaks the implicit
            # treatment of the velocity servo (it then rings), so the clamp is dropped
            j.actuatorfrcrange = None
    for g in list(root.find_all("geom")):
        size = np.atleast_1d(g.size) if g.size is not None else np.zeros(1)
        if g.type in (None, "sphere") and (size[0] <= 0.001 or size[0] >= 0.2):
            g.remove()  # inertia placeholders and the head's coarse collision spheres
        else:
            g.contype, g.conaffinity, g.group = 0, 0, 1
            if g.type == "cylinder":
                g.rgba = [0.75, 0.12, 0.12, 1.0] if g.rgba is None else g.rgba
    for arm_name in ("left", "right"):
        _capsules_from_frames(root.find("body", f"{arm_name}_arm_mount"), radii)
    # torso and pedestal: the URDF gives them only meshes; boxes sized from the arm mounts
    torso = root.find("body", "torso")
    mount_y = abs(float(root.find("body", "left_arm_mount").pos[1]))  # URDF left_torso_arm_mount
    head_z = float(root.find("body", "head").pos[2])  # URDF head_pan origin
    torso.add("geom", name="torso_box", type="box", pos=[-0.06, 0, head_z / 2 - 0.05],
              size=[0.14, mount_y - 0.05, head_z / 2 + 0.05], rgba=[0.35, 0.35, 0.38, 1],
              contype=0, conaffinity=0, group=1)
    ped = root.find("body", "pedestal")
    top = params.cell.floor_z
    ped.add("geom", name="pedestal_column", type="cylinder", pos=[-0.06, 0, top / 2 - 0.05],
            size=[0.09, abs(top) / 2 - 0.05], rgba=[0.2, 0.2, 0.2, 1], contype=0, conaffinity=0, group=1)
    for body in [base, *base.find_all("body")]:
        body.gravcomp = 1
    for a in ("left", "right"):
        root.find("body", f"{a}_gripper").add("site", name=f"{a}_gripper", size=[0.01],
                                              rgba=[0.1, 0.9, 0.1, 1], group=2)
    # actuators: Baxter's joint velocity mode on the working arm, the other arm held
    lim = baxter.limits(arm)
    kv = params.control.kv_servo
    for name, vmax in zip(baxter.joints(arm), lim["velocity"]):
        root.actuator.add("velocity", name=f"{name}_vel", joint=name, kv=kv,
                          ctrlrange=[-vmax, vmax], ctrllimited="true")
    for name in baxter.joints(_OTHER[arm]):
        root.actuator.add("position", name=f"{name}_hold", joint=name, kp=_HOLD_KP, dampratio=1.0)


def _box_geom(body, name, pos, half, rgba, kind="static"):
    ct, ca = (1, 1) if kind == "static" else (2, 1)
    return body.add("geom", name=name, type="box", pos=pos, size=half, rgba=rgba,
                    contype=ct, conaffinity=ca, friction=[1.0, 0.005, 0.0001])


def _add_bin(world, name, xy, cp, rgba):
    """An open tote centred under ``xy``, bottom on the table."""
    sx, sy, sz = cp.bin_size
    w = cp.bin_wall
    b = world.add("body", name=name, pos=[xy[0], xy[1], cp.table_top_z])
    _box_geom(b, f"{name}_floor", [0, 0, w / 2], [sx / 2, sy / 2, w / 2], rgba)
    for k, (px, py, hx, hy) in enumerate([(sx / 2 - w / 2, 0, w / 2, sy / 2), (-sx / 2 + w / 2, 0, w / 2, sy / 2),
                                          (0, sy / 2 - w / 2, sx / 2, w / 2), (0, -sy / 2 + w / 2, sx / 2, w / 2)]):
        _box_geom(b, f"{name}_wall{k}", [px, py, sz / 2], [hx, hy, sz / 2], rgba)
    return b


def part_names(params: Params = DEFAULT) -> tuple[str, ...]:
    """All part instances of a trial: ``N_p`` copies of each of ``PARTS``."""
    params = _checks.params(params)
    return tuple(f"{k}_{i}" for k in PARTS for i in range(params.task.N_p))


def _part_size(cp, kind):
    return {"face_plate": cp.face_plate_size, "i_drive": cp.i_drive_size, "switch_row": cp.switch_row_size}[kind]


def _initial_part_positions(params: Params) -> dict[str, np.ndarray]:
    """Parts lie in their bins: robot parts in two columns, face plates stacked."""
    cp, n = params.cell, params.task.N_p
    out = {}
    floor = cp.table_top_z + cp.bin_wall
    inner_y = cp.bin_size[1] - 2 * cp.bin_wall
    per_layer = 3
    for kind in PARTS:
        sx, sy, sz = _part_size(cp, kind)
        for i in range(n):
            if kind == "face_plate":  # side by side across the bin, then in layers
                layer, slot = divmod(i, per_layer)
                x = cp.human_bin[0]
                y = cp.human_bin[1] + (slot - (per_layer - 1) / 2) * inner_y / per_layer
                z = floor + sz * (layer + 0.5) + 0.001 * layer
            else:
                bx, by = cp.robot_bin[:2]
                col = -1 if kind == "i_drive" else 1
                x = bx + col * cp.bin_size[0] / 4
                layer, slot = divmod(i, per_layer)
                y = by + (slot - (per_layer - 1) / 2) * inner_y / per_layer
                z = floor + sz * (layer + 0.5) + 0.001 * layer
            out[f"{kind}_{i}"] = np.array([x, y, z + 0.0005])
    return out


def _add_cell(root, params: Params, arm: str) -> None:
    """Everything but the robot, in this order (the order of the MJCF elements): options and floor,
    table, bins, pad and points, the worker and the hand, the parts and their welds, cameras."""
    _add_world(root, params)
    _add_table(root.worldbody, params.cell)
    _add_worker_and_hand(root.worldbody, params.cell)
    _add_parts(root, params, arm)
    _add_cameras(root.worldbody, params.cell)


def _add_world(root, params: Params) -> None:
    """Physics options (step, integrator, sleeping), light, the floor."""
    cp = params.cell
    world = root.worldbody
    root.option.timestep = params.control.dt_physics
    root.option.integrator = "implicitfast"
    root.option.cone = "pyramidal"
    root.option.flag.sleep = "enable"  # parts at rest in a bin cost nothing (MuJoCo island sleeping)
    root.visual.headlight.ambient = [0.4, 0.4, 0.4]
    root.asset.add("texture", name="grid", type="2d", builtin="checker", width=256, height=256,
                   rgb1=[0.82, 0.82, 0.8], rgb2=[0.7, 0.7, 0.68])
    root.asset.add("material", name="grid", texture="grid", texrepeat=[8, 8])
    world.add("geom", name="floor", type="plane", pos=[0, 0, cp.floor_z], size=[3, 3, 0.1],
              material="grid", contype=1, conaffinity=1)
    world.add("light", name="sun", pos=[0.6, 0.2, 2.0], dir=[0, 0, -1], directional="true")


def _add_table(world, cp) -> None:
    """The table (top at ``table_top_z``), the two bins, the shared workspace pad, the named points."""
    tx, ty, tz = cp.table_size
    cx, cy = cp.table_center
    table = world.add("body", name="table", pos=[cx, cy, cp.table_top_z - tz / 2])
    _box_geom(table, "table_top", [0, 0, 0], [tx / 2, ty / 2, tz / 2], [0.62, 0.5, 0.36, 1])
    leg_h = (cp.table_top_z - tz) - cp.floor_z
    for k, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        table.add("geom", name=f"table_leg{k}", type="box", size=[0.025, 0.025, leg_h / 2],
                  pos=[sx * (tx / 2 - 0.04), sy * (ty / 2 - 0.04), -tz / 2 - leg_h / 2],
                  rgba=[0.4, 0.32, 0.24, 1], contype=0, conaffinity=0)
    _add_bin(world, "robot_bin", cp.robot_bin[:2], cp, [0.2, 0.45, 0.75, 1])
    _add_bin(world, "human_bin", cp.human_bin[:2], cp, [0.85, 0.55, 0.15, 1])
    pad = world.add("body", name="shared_ws", pos=[cp.shared_ws[0], cp.shared_ws[1], cp.table_top_z])
    _box_geom(pad, "shared_ws_pad", [0, 0, 0.0025], [cp.shared_ws_size[0] / 2, cp.shared_ws_size[1] / 2, 0.0025],
              [0.3, 0.7, 0.3, 1])
    for name in ("shared_ws", "robot_bin", "human_bin", "human_ws"):
        world.add("site", name=f"{name}_point", pos=list(getattr(cp, name)), size=[0.012],
                  rgba=[1, 1, 0, 0.6], group=3)


def _add_worker_and_hand(world, cp) -> None:
    """The worker (visual only) and the hand (mocap, moved by ``hrc.human``)."""
    wx = cp.worker_x
    worker = world.add("body", name="worker", pos=[wx, cp.human_ws[1], cp.floor_z])
    worker.add("geom", name="worker_body", type="capsule", fromto=[0, 0, 0.2, 0, 0, 1.35], size=[0.18],
               rgba=[0.3, 0.35, 0.55, 0.5], contype=0, conaffinity=0, group=1)
    worker.add("geom", name="worker_head", type="sphere", pos=[0, 0, 1.62], size=[0.11],
               rgba=[0.9, 0.75, 0.62, 0.6], contype=0, conaffinity=0, group=1)
    hand = world.add("body", name=HAND, mocap="true", pos=list(cp.human_ws))
    hand.add("geom", name="hand_geom", type="sphere", size=[cp.hand_radius], rgba=[0.95, 0.72, 0.6, 1],
             contype=0, conaffinity=0)


def _add_parts(root, params: Params, arm: str) -> None:
    """The parts: free bodies in their bins, each with a weld to the gripper and one to the hand."""
    cp, world = params.cell, root.worldbody
    start = _initial_part_positions(params)
    colours = {"face_plate": [0.15, 0.15, 0.17, 1], "i_drive": [0.7, 0.7, 0.72, 1], "switch_row": [0.9, 0.85, 0.2, 1]}
    grip = f"{arm}_gripper"
    for name, pos in start.items():
        kind = name.rsplit("_", 1)[0]
        half = np.asarray(_part_size(cp, kind)) / 2
        body = world.add("body", name=name, pos=pos)
        body.add("freejoint", name=f"{name}_free")
        g = _box_geom(body, f"{name}_geom", [0, 0, 0], half, colours[kind], kind="part")
        g.mass = cp.part_mass
        # held part: centre grasp_offset inside the finger tips, upright when the gripper points down
        root.equality.add("weld", name=f"grip_{name}", body1=grip, body2=name, active="false",
                          relpose=[0, 0, -cp.grasp_offset, 0, 1, 0, 0], solref=[0.004, 1.0])
        root.equality.add("weld", name=f"hand_{name}", body1=HAND, body2=name, active="false",
                          relpose=[0, 0, 0, 1, 0, 0, 0], solref=[0.004, 1.0])


def _add_cameras(world, cp) -> None:
    wx = cp.worker_x
    mid = np.array([cp.table_center[0], cp.table_center[1], cp.table_top_z])
    world.add("camera", name="top", pos=list(mid + [0, 0, 2.2]), quat=[0.7071068, 0, 0, 0.7071068], fovy=55)
    world.add("camera", name="side", pos=[0.55, -2.2, 0.35], xyaxes=[1, 0, 0, 0, 0.2, 1], fovy=50)
    world.add("camera", name="worker_view", pos=[wx, cp.human_ws[1], cp.floor_z + 1.6],
              xyaxes=[0, -1, 0, 0.5, 0, 1], fovy=70)
    world.add("camera", name="overview", pos=[2.4, -1.6, 1.3], xyaxes=[0.55, 0.83, 0, -0.35, 0.23, 0.9], fovy=45)


@functools.lru_cache(maxsize=8)
def _cell_root(params: Params, arm: str):
    """The cell as a ``dm_control.mjcf`` root element (cached: do not mutate, copy it)."""
    baxter.check_arm(arm)
    from dm_control import mjcf

    root = mjcf.from_xml_string(_baxter_urdf_xml()[0])
    root.model = "hybrid_cell"
    _add_robot(root, params, arm)
    _add_cell(root, params, arm)
    return root


@functools.lru_cache(maxsize=8)
def cell_xml(params: Params = DEFAULT, arm: str = baxter.ARM) -> str:
    """The MJCF text of the whole cell for ``params`` (cached: built once per parameter set)."""
    return _cell_root(params, arm).to_xml_string(precision=17)


def cell_mjcf(params: Params = DEFAULT, arm: str = baxter.ARM):
    """A fresh ``dm_control.mjcf`` root element of the cell (a copy of the cached build)."""
    import copy

    return copy.deepcopy(_cell_root(_checks.params(params), arm))


# --------------------------------------------------------------------------- velocity safety

_F64 = np.dtype(np.float64)


def _finite_f64(x, size: int) -> bool:
    """Whether ``x`` is a plain float64 ndarray of shape ``(size,)`` with finite entries: the
    per-tick fast path of the input checks (it passes what the full check passes unchanged).
    ``math.isfinite`` of the sum is False for any NaN or inf entry; it is also False when finite
    entries overflow the sum, and then the caller runs the full check, which accepts them."""
    return (x.__class__ is np.ndarray and x.dtype is _F64 and x.shape == (size,)
            and math.isfinite(sum(x.tolist())))


def safe_qdot(qdot_cmd, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray,
              duration: float) -> np.ndarray:
    """The joint velocity actually sent: ``qdot_cmd`` clipped so that ``q + qdot * duration`` stays
    inside ``[lower, upper]``, then to ``|qdot| <= vmax`` (the URDF velocity limits)."""
    qd = qdot_cmd if _finite_f64(qdot_cmd, 7) else baxter.check_q(qdot_cmd, "qdot_cmd")
    if not (duration.__class__ is float and 0.0 < duration < math.inf):  # else: the full check and its message
        baxter.check_number(duration, "duration", "must be finite and > 0 (s)", lambda x: x > 0)
    qd = np.minimum(np.maximum(qd, (lower - q) / duration), (upper - q) / duration)
    return np.minimum(np.maximum(qd, -vmax), vmax)
