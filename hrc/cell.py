"""The hybrid cell of Fig. 1(b) / Fig. 3 in MuJoCo: Baxter, a table, two bins, the shared
workspace, the parts of the center console (Section V-D) and the worker's hand.

One source of truth: Baxter's MuJoCo model is *generated* from example-robot-data's URDF
(``hrc.baxter.urdf_path()``), the file placo loads. MuJoCo cannot read the URDF's DAE meshes, so
they are dropped and the links are drawn with primitives placed from the URDF's own frames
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
import os
import tempfile
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from . import baxter
from .params import DEFAULT, Params

PARTS = ("face_plate", "i_drive", "switch_row")
"""The three parts of the center console (Section V-D): the worker fetches the face plate,
the robot the I-drive and the switch row. The cell holds ``N_p`` copies of each, named
``"<kind>_<i>"`` (``"i_drive_0"`` ...)."""

HAND = "hand"
"""Name of the mocap body of the worker's hand."""

_OTHER = {"left": "right", "right": "left"}
_HOLD_KP = 500.0  # stiffness of the position actuators that hold the idle arm (N m / rad)


# --------------------------------------------------------------------------- URDF -> MJCF

def _urdf_radii(root: ET.Element) -> dict[str, float]:
    """Radius of each link's first collision cylinder in the URDF (the link's own thickness)."""
    out = {}
    for link in root.findall("link"):
        for col in link.findall("collision"):
            cyl = col.find("geometry/cylinder")
            if cyl is not None:
                out[link.get("name")] = float(cyl.get("radius"))
                break
    return out


@functools.lru_cache(maxsize=1)
def _baxter_urdf_xml() -> tuple[str, tuple, tuple]:
    """MuJoCo's own import of the Baxter URDF, meshes stripped, as an MJCF string (cached).

    Also returns the URDF link radii and every body's (pos, quat) at full double precision:
    ``mj_saveLastXML`` prints 6 significant digits, which would cost ~1e-6 rad of FK accuracy."""
    tree = ET.parse(baxter.urdf_path())
    root = tree.getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                if el.find("geometry/mesh") is not None:
                    link.remove(el)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="false")
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "baxter.urdf")
        tree.write(src)
        model = mujoco.MjModel.from_xml_path(src)
        out = os.path.join(tmp, "baxter.xml")
        mujoco.mj_saveLastXML(out, model)
        with open(out) as fh:
            xml = fh.read()
    frames = tuple((model.body(i).name, tuple(model.body_pos[i]), tuple(model.body_quat[i]))
                   for i in range(1, model.nbody))
    return xml, tuple(sorted(_urdf_radii(root).items())), frames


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
    # table: top at table_top_z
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
    # the worker (visual only) and the hand (mocap, moved by hrc.human)
    wx = cp.worker_x
    worker = world.add("body", name="worker", pos=[wx, cp.human_ws[1], cp.floor_z])
    worker.add("geom", name="worker_body", type="capsule", fromto=[0, 0, 0.2, 0, 0, 1.35], size=[0.18],
               rgba=[0.3, 0.35, 0.55, 0.5], contype=0, conaffinity=0, group=1)
    worker.add("geom", name="worker_head", type="sphere", pos=[0, 0, 1.62], size=[0.11],
               rgba=[0.9, 0.75, 0.62, 0.6], contype=0, conaffinity=0, group=1)
    hand = world.add("body", name=HAND, mocap="true", pos=list(cp.human_ws))
    hand.add("geom", name="hand_geom", type="sphere", size=[cp.hand_radius], rgba=[0.95, 0.72, 0.6, 1],
             contype=0, conaffinity=0)
    # parts: free bodies in their bins, each with a weld to the gripper and one to the hand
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
    # cameras
    mid = np.array([cp.table_center[0], cp.table_center[1], cp.table_top_z])
    world.add("camera", name="top", pos=list(mid + [0, 0, 2.2]), quat=[0.7071068, 0, 0, 0.7071068], fovy=55)
    world.add("camera", name="side", pos=[0.55, -2.2, 0.35], xyaxes=[1, 0, 0, 0, 0.2, 1], fovy=50)
    world.add("camera", name="worker_view", pos=[wx, cp.human_ws[1], cp.floor_z + 1.6],
              xyaxes=[0, -1, 0, 0.5, 0, 1], fovy=70)
    world.add("camera", name="overview", pos=[2.4, -1.6, 1.3], xyaxes=[0.55, 0.83, 0, -0.35, 0.23, 0.9], fovy=45)


@functools.lru_cache(maxsize=8)
def _cell_root(params: Params, arm: str):
    """The cell as a ``dm_control.mjcf`` root element (cached: do not mutate, copy it)."""
    baxter._check_arm(arm)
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

    return copy.deepcopy(_cell_root(params, arm))


# --------------------------------------------------------------------------- velocity safety

def safe_qdot(qdot_cmd, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray,
              duration: float) -> np.ndarray:
    """The joint velocity actually sent: ``qdot_cmd`` clipped so that ``q + qdot * duration`` stays
    inside ``[lower, upper]``, then to ``|qdot| <= vmax`` (the URDF velocity limits)."""
    qd = baxter.check_q(qdot_cmd, "qdot_cmd")
    baxter.check_number(duration, "duration", "must be finite and > 0 (s)", lambda x: x > 0)
    qd = np.minimum(np.maximum(qd, (lower - q) / duration), (upper - q) / duration)
    return np.minimum(np.maximum(qd, -vmax), vmax)


# --------------------------------------------------------------------------- CellSim

class CellSim:
    """Lean physics wrapper of the cell, ticked by the trial loop at 100 Hz.

    ``step(qdot_cmd)`` sends a joint velocity command of the working arm (rad/s, joints s0..w2)
    for ``duration`` seconds (default ``ControlParams.Ts_clik``) and returns the command actually
    sent: clipped to the URDF velocity limits and so that no joint is driven past its position
    limit (shrunk by ``limit_margin`` rad). Poses are in Baxter's ``base`` frame (= world).
    ``seed`` is kept for interface symmetry: the cell itself draws no random numbers.
    """

    limit_margin = 0.01  # rad: covers the servo lag (|qdot| tau < 5e-3 rad) when braking at a limit

    def __init__(self, params: Params = DEFAULT, seed: int = 0, arm: str = baxter.ARM):
        from dm_control import mjcf

        baxter._check_arm(arm)
        self.params, self.seed, self.arm = params, seed, arm
        self.physics = mjcf.Physics.from_xml_string(cell_xml(params, arm))
        m, d = self.physics.model, self.physics.data
        self._m, self._d = m.ptr, d.ptr
        jid = [m.name2id(n, "joint") for n in baxter.joints(arm)]
        oid = [m.name2id(n, "joint") for n in baxter.joints(_OTHER[arm])]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jid])
        self._oadr = np.array([m.jnt_qposadr[j] for j in oid])
        self._act = np.array([m.name2id(f"{n}_vel", "actuator") for n in baxter.joints(arm)])
        self._hold = np.array([m.name2id(f"{n}_hold", "actuator") for n in baxter.joints(_OTHER[arm])])
        self._site = m.name2id(f"{arm}_gripper", "site")
        self._grip_body = m.name2id(f"{arm}_gripper", "body")
        self._base = m.name2id("base", "body")
        self._hand_body = m.name2id(HAND, "body")
        self._mocap = m.body_mocapid[self._hand_body]
        lim = baxter.limits(arm)
        self._lower = lim["lower"] + self.limit_margin
        self._upper = lim["upper"] - self.limit_margin
        self._vmax = lim["velocity"]
        self.dt = float(m.opt.timestep)
        self.parts = part_names(params)
        self._part = {}
        for name in self.parts:
            bid = m.name2id(name, "body")
            jnt = m.body_jntadr[bid]
            self._part[name] = dict(body=bid,
                                    qadr=m.jnt_qposadr[jnt], vadr=m.jnt_dofadr[jnt],
                                    grip=m.name2id(f"grip_{name}", "equality"),
                                    hand=m.name2id(f"hand_{name}", "equality"))
        self.attached: dict[str, str] = {}
        """Parts currently held: ``{part: "gripper" | "hand"}``."""
        self.reset()

    # -- state -----------------------------------------------------------------------------
    def reset(self, q=baxter.NEUTRAL) -> None:
        """Back to the start of a trial: parts in their bins, hand at ``human_ws``, arm at ``q``."""
        q = baxter.check_q(q)
        if np.any(q < self._lower - self.limit_margin) or np.any(q > self._upper + self.limit_margin):
            raise ValueError(f"q = {q} is invalid: must lie within the joint limits of {self.arm}")
        m, d = self._m, self._d
        mujoco.mj_resetData(m, d)
        d.qpos[self._qadr] = q
        d.qpos[self._oadr] = baxter.NEUTRAL
        d.ctrl[self._hold] = baxter.NEUTRAL
        d.mocap_pos[self._mocap] = self.params.cell.human_ws
        for info in self._part.values():
            m.body_gravcomp[info["body"]] = 0.0
        self.attached = {}
        mujoco.mj_forward(m, d)

    @property
    def time(self) -> float:
        """Simulated time since ``reset`` (s)."""
        return float(self._d.time)

    def arm_q(self) -> np.ndarray:
        """Joint positions of the working arm, s0..w2 (rad)."""
        return self._d.qpos[self._qadr].copy()

    def arm_qdot(self) -> np.ndarray:
        """Joint velocities of the working arm, s0..w2 (rad/s)."""
        return self._d.qvel[self._vadr].copy()

    def ee_pose(self) -> np.ndarray:
        """4x4 pose of site ``<arm>_gripper`` in the ``base`` frame: x = f_t(q) of eq. (1)."""
        d = self._d
        Rb = d.xmat[self._base].reshape(3, 3)
        T = np.eye(4)
        T[:3, :3] = Rb.T @ d.site_xmat[self._site].reshape(3, 3)
        T[:3, 3] = Rb.T @ (d.site_xpos[self._site] - d.xpos[self._base])
        return T

    def ee_pos(self) -> np.ndarray:
        """Position of the gripper end point (site ``<arm>_gripper``) in the ``base`` frame (m)."""
        d = self._d
        return d.xmat[self._base].reshape(3, 3).T @ (d.site_xpos[self._site] - d.xpos[self._base])

    def set_hand(self, p) -> None:
        """Move the worker's hand (mocap body) to ``p`` (base frame, m); takes effect at once."""
        self._d.mocap_pos[self._mocap] = baxter.check_vector(p, 3, "p", "a 3-vector (x, y, z) in metres")

    def hand_pos(self) -> np.ndarray:
        """Position of the worker's hand (m)."""
        return self._d.mocap_pos[self._mocap].copy()

    def part_pos(self, part: str) -> np.ndarray:
        """Centre of ``part`` (m)."""
        return self._d.xpos[self._part_info(part)["body"]].copy()

    def part_pose(self, part: str) -> np.ndarray:
        """4x4 pose of ``part``."""
        b = self._part_info(part)["body"]
        T = np.eye(4)
        T[:3, :3] = self._d.xmat[b].reshape(3, 3)
        T[:3, 3] = self._d.xpos[b]
        return T

    # -- parts -----------------------------------------------------------------------------
    def _part_info(self, part: str) -> dict:
        try:
            return self._part[part]
        except (KeyError, TypeError):
            raise ValueError(f"part = {part!r} is not a part of this cell: one of {self.parts}") from None

    def attach(self, part: str, to: str = "gripper") -> None:
        """Grasp ``part``: it jumps into the gripper (or into the hand, ``to="hand"``) and is
        welded there, weightless, until ``release``."""
        if to not in ("gripper", "hand"):
            raise ValueError(f"to = {to!r} is invalid: must be 'gripper' or 'hand'")
        info = self._part_info(part)
        m, d = self._m, self._d
        self.release(part)
        eq = info["grip" if to == "gripper" else "hand"]
        b1 = self._grip_body if to == "gripper" else self._hand_body
        mujoco.mj_kinematics(m, d)
        # pose of the part from body1's pose and the weld's relpose (relpos, relquat)
        rel = m.eq_data[eq]
        R1 = d.xmat[b1].reshape(3, 3)
        pos = d.xpos[b1] + R1 @ rel[3:6]
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, d.xquat[b1], rel[6:10])
        qa, va = info["qadr"], info["vadr"]
        d.qpos[qa:qa + 3] = pos
        d.qpos[qa + 3:qa + 7] = quat
        d.qvel[va:va + 6] = 0.0
        d.eq_active[eq] = 1
        m.body_gravcomp[info["body"]] = 1.0
        self.attached[part] = to
        self._wake_all()

    def _wake_all(self) -> None:
        """Wake every sleeping body (MuJoCo island sleeping has no per-body wake call in Python):
        a forward pass with sleeping switched off marks all trees awake; they doze off again
        once at rest."""
        m, d = self._m, self._d
        flag = int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        if m.opt.enableflags & flag:
            m.opt.enableflags &= ~flag
            mujoco.mj_forward(m, d)
            m.opt.enableflags |= flag

    def release(self, part: str) -> None:
        """Let go of ``part`` (no-op if it is not held): the weld switches off, gravity returns."""
        info = self._part_info(part)
        d, m = self._d, self._m
        d.eq_active[info["grip"]] = 0
        d.eq_active[info["hand"]] = 0
        m.body_gravcomp[info["body"]] = 0.0
        self._wake_all()
        self.attached.pop(part, None)

    # -- stepping --------------------------------------------------------------------------
    def n_substeps(self, duration: float) -> int:
        n = int(round(duration / self.dt))
        if not np.isfinite(duration) or n < 1 or abs(n * self.dt - duration) > 1e-9:
            raise ValueError(f"duration = {duration!r} is invalid: must be a positive multiple of "
                             f"the physics step {self.dt} s")
        return n

    def step(self, qdot_cmd, duration: float | None = None) -> np.ndarray:
        """Send ``qdot_cmd`` (7 joint velocities, rad/s) for ``duration`` s; return what was sent.

        Raises ValueError for a wrong length or NaN; finite out-of-range commands are clipped
        (velocity limits, and position limits over ``duration``)."""
        duration = self.params.control.Ts_clik if duration is None else duration
        n = self.n_substeps(duration)
        d = self._d
        qd = safe_qdot(qdot_cmd, d.qpos[self._qadr], self._lower, self._upper, self._vmax, duration)
        d.ctrl[self._act] = qd
        mujoco.mj_step(self._m, d, n)
        mujoco.mj_kinematics(self._m, d)  # poses consistent with the new qpos
        return qd


# --------------------------------------------------------------------------- composer env

def make_env(seed: int = 0, params: Params = DEFAULT, arm: str = baxter.ARM):
    """A ``dm_control.composer.Environment`` of the same cell.

    Action: 7 joint velocities of the working arm (rad/s), bounded by the URDF velocity limits;
    finite out-of-spec actions are clipped (also against the position limits), a wrong shape or
    NaN raises ValueError. Control step ``ControlParams.Ts_clik``, physics step ``dt_physics``.
    Observables: ``joint_pos``, ``joint_vel`` (7), ``gripper_pos`` (3), ``gripper_xmat`` (9),
    ``hand_pos`` (3), ``part_poses`` (n_parts x 7: position, quaternion w x y z). Reward 0.
    """
    from dm_control import composer

    task = CellTask(params, arm)
    return composer.Environment(task, random_state=np.random.RandomState(seed),
                                strip_singleton_obs_buffer_dim=True)


def _entity_class():
    from dm_control import composer

    class Cell(composer.Entity):
        """The whole cell as one composer entity (its MJCF is ``cell_xml``)."""

        def _build(self, params: Params, arm: str):
            self._mjcf_root = cell_mjcf(params, arm)

        @property
        def mjcf_model(self):
            return self._mjcf_root

    return Cell


def _task_class():
    from dm_control import composer
    from dm_control.composer.observation import observable
    from dm_env import specs

    class _CellTask(composer.Task):
        """Composer task: joint velocity actions on the working arm, the cell's observables."""

        def __init__(self, params: Params = DEFAULT, arm: str = baxter.ARM):
            baxter._check_arm(arm)
            self.params, self.arm = params, arm
            self._cell = _entity_class()(params, arm)
            root = self._cell.mjcf_model
            self._joints = [root.find("joint", n) for n in baxter.joints(arm)]
            self._others = [root.find("joint", n) for n in baxter.joints(_OTHER[arm])]
            self._acts = [root.find("actuator", f"{n}_vel") for n in baxter.joints(arm)]
            self._holds = [root.find("actuator", f"{n}_hold") for n in baxter.joints(_OTHER[arm])]
            self._site = root.find("site", f"{arm}_gripper")
            self._hand = root.find("body", HAND)
            self._parts = [root.find("body", n) for n in part_names(params)]
            lim = baxter.limits(arm)
            self._lower = lim["lower"] + CellSim.limit_margin
            self._upper = lim["upper"] - CellSim.limit_margin
            self._vmax = lim["velocity"]
            self.set_timesteps(control_timestep=params.control.Ts_clik,
                               physics_timestep=params.control.dt_physics)
            obs = {
                "joint_pos": observable.MJCFFeature("qpos", self._joints),
                "joint_vel": observable.MJCFFeature("qvel", self._joints),
                "gripper_pos": observable.MJCFFeature("xpos", self._site),
                "gripper_xmat": observable.MJCFFeature("xmat", self._site),
                "hand_pos": observable.MJCFFeature("mocap_pos", self._hand),
                "part_poses": observable.Generic(
                    lambda physics: np.hstack([physics.bind(self._parts).xpos, physics.bind(self._parts).xquat])),
            }
            for o in obs.values():
                o.enabled = True
            self._obs = obs

        @property
        def root_entity(self):
            return self._cell

        @property
        def task_observables(self):
            return self._obs

        def action_spec(self, physics):
            return specs.BoundedArray(shape=(7,), dtype=np.float64, minimum=-self._vmax, maximum=self._vmax,
                                      name="\t".join(baxter.joints(self.arm)))

        def initialize_episode(self, physics, random_state):
            physics.bind(self._joints).qpos = baxter.NEUTRAL
            physics.bind(self._others).qpos = baxter.NEUTRAL
            physics.bind(self._holds).ctrl = baxter.NEUTRAL
            physics.bind(self._hand).mocap_pos = self.params.cell.human_ws

        def before_step(self, physics, action, random_state):
            q = physics.bind(self._joints).qpos
            physics.bind(self._acts).ctrl = safe_qdot(action, q, self._lower, self._upper, self._vmax,
                                                      self.control_timestep)

        def get_reward(self, physics):
            return 0.0

    return _CellTask


def CellTask(params: Params = DEFAULT, arm: str = baxter.ARM):  # noqa: N802 (a class factory)
    """The composer task of the cell (built lazily so importing hrc.cell stays light)."""
    global _CELL_TASK
    if _CELL_TASK is None:
        _CELL_TASK = _task_class()
    return _CELL_TASK(params, arm)


_CELL_TASK = None
