"""The hybrid cell as a ``dm_control.composer`` task: a documented thin adaptor.

:func:`make_env` returns a ``composer.Environment`` whose physics is built from exactly the MJCF
that :class:`hrc.cell.sim.CellSim` steps (:func:`hrc.cell.model.cell_mjcf`, a copy of the cached
build). That is why the whole cell is ONE entity, :class:`Cell`, rather than a composition of an
arm entity, bin and part props and a mocap hand entity attached to an arena: composer's ``attach``
prefixes every attached name with its entity's namespace (``baxter/left_s0``) and reorders bodies,
so the environment's model would no longer be CellSim's, bit for bit. What a composition would
give is kept at module level instead:

* :class:`Cell` (a ``composer.Entity``) hands out its parts by role: the working arm's joints and
  velocity actuators, the idle arm's joints and hold actuators, the gripper site, the mocap hand,
  the part bodies; nothing else looks elements up by name;
* :class:`CellTask` (a ``composer.Task``) sets the control and physics steps, declares the
  observables (``joint_pos``, ``joint_vel``, ``gripper_pos``, ``gripper_xmat``, ``hand_pos``,
  ``part_poses``), the action spec (7 joint velocities, rad/s, within the URDF velocity limits),
  the episode start (both arms at ``NEUTRAL``, hand at ``human_ws``) and applies each action
  through :func:`hrc.cell.model.safe_qdot`, as CellSim does. Reward 0: the cell is a simulator,
  not a learning task.

This module imports ``dm_control.composer`` at import time; ``hrc.cell.sim.make_env`` imports it on
first use, so ``import hrc.cell.sim`` (the trial loop's path) stays light.
"""
from __future__ import annotations

import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable
from dm_env import specs

from .. import _checks, baxter
from ..params import DEFAULT, Params
from .model import _OTHER, HAND, LIMIT_MARGIN, cell_mjcf, part_names, safe_qdot


class Cell(composer.Entity):
    """The whole cell as one composer entity; its MJCF is a copy of :func:`hrc.cell.model.cell_mjcf`."""

    def _build(self, params: Params = DEFAULT, arm: str = baxter.ARM):
        baxter.check_arm(arm)
        self._mjcf_root = root = cell_mjcf(params, arm)
        # the working arm: joints s0..w2 and their velocity actuators (Baxter's joint velocity mode)
        self.arm_joints = [root.find("joint", n) for n in baxter.joints(arm)]
        self.arm_actuators = [root.find("actuator", f"{n}_vel") for n in baxter.joints(arm)]
        # the idle arm: joints and the position actuators that hold it at NEUTRAL
        self.idle_joints = [root.find("joint", n) for n in baxter.joints(_OTHER[arm])]
        self.hold_actuators = [root.find("actuator", f"{n}_hold") for n in baxter.joints(_OTHER[arm])]
        self.gripper_site = root.find("site", f"{arm}_gripper")
        self.hand = root.find("body", HAND)  # the worker's hand, a mocap body
        self.parts = [root.find("body", n) for n in part_names(params)]

    @property
    def mjcf_model(self):
        return self._mjcf_root


def _check_physics(physics) -> None:
    """Composer hands the task hooks an ``mjcf.Physics`` (or a weak proxy of one); anything else
    (None, a dict) is named here instead of failing inside ``physics.bind``."""
    if not isinstance(physics, mjcf.Physics):
        raise ValueError(f"physics = {physics!r:.80} is invalid: must be a dm_control mjcf.Physics "
                         f"(the environment's physics), not {_checks.kind(physics)}")


class CellTask(composer.Task):
    """Joint velocity actions on the working arm, the cell's observables, reward 0."""

    def __init__(self, params: Params = DEFAULT, arm: str = baxter.ARM):
        baxter.check_arm(arm)
        self.params, self.arm = _checks.params(params), arm
        self._cell = Cell(params, arm)
        lim = baxter.limits(arm)
        self._lower = lim["lower"] + LIMIT_MARGIN
        self._upper = lim["upper"] - LIMIT_MARGIN
        self._vmax = lim["velocity"]
        self.set_timesteps(control_timestep=params.control.Ts_clik,
                           physics_timestep=params.control.dt_physics)
        c = self._cell
        self._obs = {
            "joint_pos": observable.MJCFFeature("qpos", c.arm_joints),
            "joint_vel": observable.MJCFFeature("qvel", c.arm_joints),
            "gripper_pos": observable.MJCFFeature("xpos", c.gripper_site),
            "gripper_xmat": observable.MJCFFeature("xmat", c.gripper_site),
            "hand_pos": observable.MJCFFeature("mocap_pos", c.hand),
            "part_poses": observable.Generic(self._part_poses),
        }
        for o in self._obs.values():
            o.enabled = True
        self._ids_cache = None

    def _ids(self, physics) -> tuple:
        """Integer indices of the working arm's qpos and velocity actuators and of the part bodies,
        resolved through ``physics.bind`` once per physics (composer compiles a new one at each
        reset) instead of at every step (issue 20; the values read and written are the same)."""
        ids = self._ids_cache
        if ids is None or ids[0] is not physics:
            c = self._cell
            ids = self._ids_cache = (physics, np.asarray(physics.bind(c.arm_joints).qposadr),
                                     np.asarray(physics.bind(c.arm_actuators).element_id),
                                     np.asarray(physics.bind(c.parts).element_id))
        return ids

    def _part_poses(self, physics) -> np.ndarray:
        """(n_parts, 7): each part's position and quaternion (w x y z)."""
        d, bodies = physics.data, self._ids(physics)[3]
        return np.hstack([d.xpos[bodies], d.xquat[bodies]])

    @property
    def root_entity(self) -> Cell:
        return self._cell

    @property
    def task_observables(self):
        return self._obs

    def action_spec(self, physics):
        _check_physics(physics)
        return specs.BoundedArray(shape=(7,), dtype=np.float64, minimum=-self._vmax, maximum=self._vmax,
                                  name="\t".join(baxter.joints(self.arm)))

    def initialize_episode(self, physics, random_state):
        _check_physics(physics)
        c = self._cell
        physics.bind(c.arm_joints).qpos = baxter.NEUTRAL
        physics.bind(c.idle_joints).qpos = baxter.NEUTRAL
        physics.bind(c.hold_actuators).ctrl = baxter.NEUTRAL
        physics.bind(c.hand).mocap_pos = self.params.cell.human_ws

    def before_step(self, physics, action, random_state):
        _check_physics(physics)
        _, qadr, act, _ = self._ids(physics)
        d = physics.data
        d.ctrl[act] = safe_qdot(action, d.qpos[qadr], self._lower, self._upper, self._vmax, self.control_timestep)

    def get_reward(self, physics):
        _check_physics(physics)
        return 0.0


def make_env(seed: int = 0, params: Params = DEFAULT, arm: str = baxter.ARM) -> composer.Environment:
    """A ``composer.Environment`` of :class:`CellTask`; see :func:`hrc.cell.sim.make_env`."""
    seed = _checks.seed(seed)
    return composer.Environment(CellTask(params, arm), random_state=np.random.RandomState(seed),
                                strip_singleton_obs_buffer_dim=True)
