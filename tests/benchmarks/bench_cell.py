"""The physics side of a trial tick (issue 20), ``make bench``: the floor and CellSim's per-tick cost.

One C3 trial (participant 0 of ``population(3, 0)``, seed 11) is run once with a recording
CellSim: every call the trial loop makes (``reset``, ``arm_q``, ``ee_pos``, ``set_hand``, ``step``,
``attach``, ``release``), its arguments and, for ``step``, the command actually sent. The
recording is then replayed without any controller:

* **floor**: MuJoCo alone stepping the cell at the trial's rate (the recorded command in
  ``ctrl``, the recorded hand in ``mocap_pos``, ``Ts_clik / dt_physics`` substeps per tick), once
  through ``mujoco.mj_step`` on dm_control's data (what CellSim calls) and once through
  dm_control's ``Physics.step`` (its warnings context and ``check_invalid_state``);
* **dm_control named**: the same ticks through dm_control's named indexers
  (``physics.named.data.qpos[joint names]`` ...), the obvious way to write the tick;
* **CellSim**: the trial's own calls, all of them;

each as a real-time ratio (simulated s per wall s). Then the per-call cost of each CellSim
method mid-trial. Every replay ends in the trial's final ``qpos`` bit for bit (asserted: the
replays are the trial's physics, not an approximation); nothing is timed in an assert.
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hrc import baxter, human
from hrc.cell import sim as cell
from hrc.params import DEFAULT
from hrc.trial import loop as trial

N_SUB = int(round(DEFAULT.control.Ts_clik / DEFAULT.control.dt_physics))
SEED, CONDITION = 11, "C3"


@pytest.fixture(scope="module")
def recording():
    """The CellSim calls of one C3 trial, the commands sent, the final qpos and the simulated time."""
    calls: list[tuple] = []
    sims: list = []
    base = cell.CellSim

    class Recorder(base):
        """Records the calls made from outside (not attach's own call of release, nor __init__'s reset)."""

        depth = 0

        def __init__(self, *a, **k):
            self.depth += 1
            super().__init__(*a, **k)
            self.depth -= 1
            sims.append(self)

        def _call(self, name, args, *, keep_result=False):
            outer = self.depth == 0
            kept = tuple(np.array(a, dtype=float) if isinstance(a, (list, np.ndarray)) else a for a in args)
            self.depth += 1
            try:
                out = getattr(base, name)(self, *args)
            finally:
                self.depth -= 1
            if outer:
                calls.append((name, kept, out.copy() if keep_result else None))
            return out

        def reset(self, q=baxter.NEUTRAL):
            return self._call("reset", (q,))

        def step(self, qdot_cmd, duration=None):
            assert duration is None
            return self._call("step", (qdot_cmd,), keep_result=True)

        def set_hand(self, p):
            return self._call("set_hand", (p,))

        def ee_pos(self):
            return self._call("ee_pos", ())

        def arm_q(self):
            return self._call("arm_q", ())

        def attach(self, part, to="gripper"):
            return self._call("attach", (part, to))

        def release(self, part):
            return self._call("release", (part,))

    cell.CellSim = Recorder
    try:
        res = trial.run_trial(human.population(3, 0)[0], CONDITION, seed=SEED)
    finally:
        cell.CellSim = base
    assert len(sims) == 1 and res.measures["finished"]
    return {"calls": calls, "qpos": sims[0]._d.qpos.copy(), "sim_s": float(res.log["t"].iloc[-1]),
            "ticks": sum(c[0] == "step" for c in calls)}


def _replay_cellsim(calls):
    sim = cell.CellSim()
    for name, args, _ in calls:
        getattr(sim, name)(*args)
    return sim._d.qpos.copy()


def _replay_floor(calls, via: str):
    """Physics only: the recorded command and hand, stepped by MuJoCo; parts attached/released by
    CellSim at the recorded ticks (18 calls in a trial, outside the floor's own work)."""
    sim = cell.CellSim()
    m, d, physics = sim._m, sim._d, sim.physics
    act, mocap = sim._act, sim._mocap
    for name, args, sent in calls:
        if name == "step":
            d.ctrl[act] = sent
            if via == "mj_step":
                mujoco.mj_step(m, d, N_SUB)
            else:
                physics.step(N_SUB)
            mujoco.mj_kinematics(m, d)  # as CellSim: the poses of the new qpos (the trial reads them)
        elif name == "set_hand":
            d.mocap_pos[mocap] = args[0]
        elif name in ("reset", "attach", "release"):
            getattr(sim, name)(*args)
    return d.qpos.copy()


def _replay_named(calls):
    """The tick written with dm_control's named indexers (string lookups every tick) and
    ``Physics.step``, clipping with ``safe_qdot``: the reference the lean CellSim is measured against."""
    sim = cell.CellSim()
    physics = sim.physics
    nd = physics.named.data
    joints = list(baxter.joints(sim.arm))
    acts = [f"{n}_vel" for n in joints]
    site = f"{sim.arm}_gripper"
    dt = DEFAULT.control.Ts_clik
    for name, args, _ in calls:
        if name == "step":
            nd.ctrl[acts] = cell.safe_qdot(args[0], nd.qpos[joints], sim._lower, sim._upper, sim._vmax, dt)
            physics.step(N_SUB)
            mujoco.mj_kinematics(sim._m, sim._d)
        elif name == "set_hand":
            nd.mocap_pos[cell.HAND] = baxter.check_vector(args[0], 3, "p", "a 3-vector")
        elif name == "arm_q":
            nd.qpos[joints].copy()
        elif name == "ee_pos":
            nd.xmat["base"].reshape(3, 3).T @ (nd.site_xpos[site] - nd.xpos["base"])
        else:
            getattr(sim, name)(*args)
    return sim._d.qpos.copy()


REPLAYS = {
    "floor: mujoco.mj_step": lambda calls: _replay_floor(calls, "mj_step"),
    "floor: dm_control Physics.step": lambda calls: _replay_floor(calls, "physics.step"),
    "dm_control named tick": _replay_named,
    "CellSim (the trial's calls)": _replay_cellsim,
}


@pytest.mark.parametrize("what", list(REPLAYS))
def test_bench_cell_real_time(benchmark, bench_rows, recording, what):
    benchmark.group = f"cell physics of one {CONDITION} trial (replayed)"
    qpos = benchmark.pedantic(REPLAYS[what], args=(recording["calls"],), rounds=3, iterations=1, warmup_rounds=0)
    assert np.array_equal(qpos, recording["qpos"])  # the replay is the trial's physics, bit for bit
    wall = float(np.median(benchmark.stats.stats.data))
    bench_rows.append({"kind": f"cell physics of one {CONDITION} trial, replayed (median of 3)", "what": what,
                       "simulated_s": recording["sim_s"], "wall_s": wall,
                       "real_time_factor": recording["sim_s"] / wall,
                       "us_per_tick": wall / recording["ticks"] * 1e6})


@pytest.mark.parametrize("method", ["arm_q", "ee_pos", "set_hand", "step"])
def test_bench_cellsim_method(benchmark, bench_rows, recording, method):
    """One call of ``method`` mid-trial: the first half of the trial is replayed, then the method is
    timed on the recorded calls that follow (``step`` with the recorded commands, tick by tick)."""
    calls = recording["calls"]
    half = len(calls) // 2
    sim = cell.CellSim()
    for name, args, _ in calls[:half]:
        getattr(sim, name)(*args)
    rest = [c for c in calls[half:] if c[0] == method]
    it = iter(rest)
    if method == "step":
        # the other calls between two steps run untimed, so the physics follows the trial
        between = {}
        pending = []
        for c in calls[half:]:
            if c[0] == "step":
                between[id(c)] = pending
                pending = []
            elif c[0] in ("set_hand", "attach", "release"):
                pending.append(c)

        def setup():
            c = next(it)
            for name, args, _ in between[id(c)]:
                getattr(sim, name)(*args)
            return c[1], {}

        fn = sim.step
    else:
        def setup():
            return next(it)[1], {}

        fn = getattr(sim, method)
    rounds = min(400, len(rest) - 1)
    benchmark.group = "CellSim per-tick method (mid-trial)"
    benchmark.pedantic(fn, setup=setup, rounds=rounds, iterations=1, warmup_rounds=0)
    if method == "step":  # the steps are the trial's: the arm is where the trial had it
        assert np.all(np.isfinite(sim.arm_q()))
    data = np.asarray(benchmark.stats.stats.data) * 1e6
    bench_rows.append({"kind": "CellSim per-tick method, mid-trial (us per call)", "method": method,
                       "rounds": rounds, "median_us": float(np.median(data)), "p95_us": float(np.percentile(data, 95))})
