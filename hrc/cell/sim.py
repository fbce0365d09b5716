"""The hybrid cell of Fig. 1(b) / Fig. 3 in MuJoCo, as the trial loop and the chapters use it.

Three modules, one model:

* :mod:`hrc.cell.model` builds the MJCF (Baxter generated from the URDF that ``hrc.baxter`` reads,
  the table, the bins, the shared workspace, the parts of the center console and the worker's
  mocap hand) and owns the modelling choices (see its docstring and chapter 01); its public names
  are re-exported here: :data:`PARTS`, :data:`HAND`, :func:`part_names`, :func:`cell_xml`,
  :func:`cell_mjcf`, :func:`safe_qdot`;
* :class:`CellSim` (here) is the lean physics wrapper the trial loop ticks at 100 Hz;
* :func:`make_env` (here, built by :mod:`hrc.cell.env`) is the same cell as a
  ``dm_control.composer.Environment``.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .. import _checks, baxter
from ..params import DEFAULT, Params
from .model import (  # noqa: F401 (re-exported; _baxter_urdf_xml and _cell_root for chapter 01's timing cell)
    _OTHER,
    HAND,
    LIMIT_MARGIN,
    PARTS,
    _baxter_urdf_xml,
    _cell_root,
    _finite_f64,
    cell_mjcf,
    cell_xml,
    part_names,
    safe_qdot,
)

__all__ = ["PARTS", "HAND", "part_names", "cell_xml", "cell_mjcf", "safe_qdot", "CellSim", "make_env"]


# --------------------------------------------------------------------------- CellSim

class CellSim:
    """Lean physics wrapper of the cell, ticked by the trial loop at 100 Hz.

    ``step(qdot_cmd)`` sends a joint velocity command of the working arm (rad/s, joints s0..w2)
    for ``duration`` seconds (default ``ControlParams.Ts_clik``) and returns the command actually
    sent: clipped to the URDF velocity limits and so that no joint is driven past its position
    limit (shrunk by ``limit_margin`` rad). Poses are in Baxter's ``base`` frame (= world).
    ``seed`` is kept for interface symmetry: the cell itself draws no random numbers.
    """

    limit_margin = LIMIT_MARGIN  # rad: covers the servo lag (|qdot| tau < 5e-3 rad) when braking at a limit

    def __init__(self, params: Params = DEFAULT, seed: int = 0, arm: str = baxter.ARM):
        from dm_control import mjcf

        baxter.check_arm(arm)
        self.params, self.seed, self.arm = _checks.params(params), _checks.seed(seed), arm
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
        self._views()
        self.reset()

    def _views(self) -> None:
        """Resolve once what every tick reads and writes (issue 20): views into MjData's arrays
        (MuJoCo never reallocates them; ``mj_resetData`` writes in place), the default tick's
        duration and substep count, and buffers for the command's clipping. The per-tick methods
        compute exactly what they computed through the named indices (same numpy operations, in
        the same order, on the same memory), so every result is bit-for-bit unchanged."""
        d = self._d

        def vec(arr, adr):  # a view when the 7 addresses are consecutive (they are), else None
            a0 = int(adr[0])
            return arr[a0:a0 + len(adr)] if np.array_equal(adr, np.arange(a0, a0 + len(adr))) else None

        self._qpos_arm, self._qvel_arm = vec(d.qpos, self._qadr), vec(d.qvel, self._vadr)
        self._ctrl_arm = vec(d.ctrl, self._act)
        self._hand_xyz = d.mocap_pos[self._mocap]                  # (3,) view
        self._site_xyz = d.site_xpos[self._site]                   # (3,) view
        self._base_xyz = d.xpos[self._base]                        # (3,) view
        self._base_RT = d.xmat[self._base].reshape(3, 3).T         # (3, 3) view, as ee_pos built it
        self._bounds = np.vstack([self._lower, self._upper])       # (2, 7): lower, upper
        self._room = np.empty_like(self._bounds)                   # (bounds - q) / duration
        self._room_lo, self._room_hi = self._room[0], self._room[1]
        self._neg_vmax = -self._vmax
        self._tick = (float(self.params.control.Ts_clik), self.n_substeps(self.params.control.Ts_clik))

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
        v = self._qpos_arm
        return v.copy() if v is not None else self._d.qpos[self._qadr]

    def arm_qdot(self) -> np.ndarray:
        """Joint velocities of the working arm, s0..w2 (rad/s)."""
        v = self._qvel_arm
        return v.copy() if v is not None else self._d.qvel[self._vadr]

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
        return self._base_RT @ (self._site_xyz - self._base_xyz)

    def set_hand(self, p) -> None:
        """Move the worker's hand (mocap body) to ``p`` (base frame, m); takes effect at once."""
        if not _finite_f64(p, 3):  # anything but a finite float64 3-vector: the full check (and its message)
            p = baxter.check_vector(p, 3, "p", "a 3-vector (x, y, z) in metres")
        self._hand_xyz[:] = p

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
        d = self._d
        if duration.__class__ is float and duration == self._tick[0] and self._qpos_arm is not None:
            n = self._tick[1]                        # validated once in _views
            qd = self._clip(qdot_cmd)
            self._ctrl_arm[:] = qd
        else:
            n = self.n_substeps(duration)
            qd = safe_qdot(qdot_cmd, d.qpos[self._qadr], self._lower, self._upper, self._vmax, duration)
            d.ctrl[self._act] = qd
        mujoco.mj_step(self._m, d, n)
        mujoco.mj_kinematics(self._m, d)  # poses consistent with the new qpos
        return qd

    def _clip(self, qdot_cmd) -> np.ndarray:
        """:func:`hrc.cell.model.safe_qdot` over the default tick, with the same operations in the
        same order (bounds - q, / duration, max, min, max -vmax, min vmax) into a fresh array."""
        if not _finite_f64(qdot_cmd, 7):  # the full check raises the named error (or passes huge values)
            qdot_cmd = baxter.check_q(qdot_cmd, "qdot_cmd")
        room = np.subtract(self._bounds, self._qpos_arm, out=self._room)
        np.divide(room, self._tick[0], out=room)
        qd = np.maximum(qdot_cmd, self._room_lo)
        np.minimum(qd, self._room_hi, out=qd)
        np.maximum(qd, self._neg_vmax, out=qd)
        return np.minimum(qd, self._vmax, out=qd)


# --------------------------------------------------------------------------- composer env

def make_env(seed: int = 0, params: Params = DEFAULT, arm: str = baxter.ARM):
    """A ``dm_control.composer.Environment`` of the same cell (:func:`hrc.cell.env.make_env`).

    Action: 7 joint velocities of the working arm (rad/s), bounded by the URDF velocity limits;
    finite out-of-spec actions are clipped (also against the position limits), a wrong shape or
    NaN raises ValueError. Control step ``ControlParams.Ts_clik``, physics step ``dt_physics``.
    Observables: ``joint_pos``, ``joint_vel`` (7), ``gripper_pos`` (3), ``gripper_xmat`` (9),
    ``hand_pos`` (3), ``part_poses`` (n_parts x 7: position, quaternion w x y z). Reward 0.
    ``dm_control.composer`` is imported on first use, so importing ``hrc.cell.sim`` stays light.
    """
    from . import env as cell_env

    return cell_env.make_env(seed, params, arm)


def __getattr__(name: str):
    """``hrc.cell.sim.Cell`` and ``hrc.cell.sim.CellTask``: the composer classes of :mod:`hrc.cell.env`,
    imported on first use (PEP 562) so that ``import hrc.cell.sim`` does not load composer."""
    if name in ("Cell", "CellTask"):
        from . import env as cell_env

        return getattr(cell_env, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
