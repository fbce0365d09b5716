"""hrc.cell.sim: MuJoCo FK against placo and the URDF chain, the velocity servo, joint limits,
reachability of the cell's points (placo IK), parts, the hand, the composer env, bad input."""
import dataclasses

import mujoco
import numpy as np
import placo
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from test_baxter import rot_err, urdf_chain_fk

from hrc import baxter
from hrc.cell import sim as cell
from hrc.params import DEFAULT

LIM = baxter.limits()


@pytest.fixture(scope="module")
def sim():
    return cell.CellSim()


def _mujoco_site_in_base(sim, q):
    """Site <arm>_gripper relative to body ``base``, computed from MuJoCo's world poses."""
    m, d = sim.physics.model.ptr, sim.physics.data.ptr
    d.qpos[sim._qadr] = q
    mujoco.mj_kinematics(m, d)
    site, base = m.site("left_gripper").id, m.body("base").id
    Rb, pb = d.xmat[base].reshape(3, 3), d.xpos[base]
    T = np.eye(4)
    T[:3, :3] = Rb.T @ d.site_xmat[site].reshape(3, 3)
    T[:3, 3] = Rb.T @ (d.site_xpos[site] - pb)
    return T


def test_names_kept_from_urdf(sim):
    m = sim.physics.model
    for name in baxter.JOINTS + baxter.joints("right"):
        assert m.name2id(name, "joint") >= 0
    assert m.name2id("base", "body") >= 0
    assert m.name2id("left_gripper", "site") >= 0 and m.name2id("right_gripper", "site") >= 0
    assert m.name2id(cell.HAND, "body") >= 0 and m.body_mocapid[m.name2id(cell.HAND, "body")] >= 0


def test_mujoco_fk_matches_placo_and_urdf(sim):
    rng = np.random.default_rng(11)
    for _ in range(60):
        q = baxter.random_q(rng, 0.0)
        Tm = _mujoco_site_in_base(sim, q)
        Tp = baxter.fk(q)
        Tu = urdf_chain_fk(q)
        for A, B in ((Tm, Tp), (Tm, Tu), (Tp, Tu)):
            assert np.linalg.norm(A[:3, 3] - B[:3, 3]) <= 1e-6
            assert rot_err(A[:3, :3], B[:3, :3]) <= 1e-6
    sim.reset()


def test_ee_pose_equals_fk_at_reset(sim):
    q = baxter.random_q(np.random.default_rng(2), 0.2)
    sim.reset(q)
    assert np.allclose(sim.ee_pose(), baxter.fk(q), atol=1e-9)
    assert np.allclose(sim.ee_pos(), baxter.fk(q)[:3, 3], atol=1e-9)
    assert np.allclose(sim.arm_q(), q)
    sim.reset()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_velocity_step_tracked_within_50ms(sim, seed):
    rng = np.random.default_rng(seed)
    q0 = baxter.NEUTRAL if seed == 0 else baxter.random_q(rng, 0.3)
    sim.reset(q0)
    cmd = rng.uniform(0.2, 0.8, 7) * rng.choice([-1, 1], 7) * LIM["velocity"]
    for _ in range(5):  # 5 CLIK ticks of 10 ms
        sent = sim.step(cmd)
    assert np.allclose(sent, cmd)  # far from the limits: nothing clipped
    assert np.all(np.abs(sim.arm_qdot() - cmd) <= 0.05 * np.abs(cmd))
    # the integral agrees too: q moved by about cmd * 50 ms
    assert np.allclose(sim.arm_q() - q0, cmd * 0.05, atol=0.02)
    sim.reset()


def test_joints_never_leave_limits(sim):
    sim.reset()
    for sign in (1.0, -1.0):
        for _ in range(300):  # 3 s at full speed toward one end of every joint
            sim.step(sign * LIM["velocity"])
            q = sim.arm_q()
            assert np.all(q >= LIM["lower"]) and np.all(q <= LIM["upper"])
    sim.reset()


def test_idle_arm_holds_neutral(sim):
    sim.reset()
    for _ in range(100):
        sim.step(0.5 * LIM["velocity"])
    d = sim.physics.data.ptr
    assert np.abs(d.qpos[sim._oadr] - baxter.NEUTRAL).max() < 1e-3
    sim.reset()


# ---------------------------------------------------------------- reachability (placo IK)

_IK = {}


def _placo_ik(target, R, starts):
    """placo KinematicsSolver: a frame task on the gripper, joint limits on; best of ``starts``."""
    if not _IK:
        robot = baxter.load_robot()
        solver = placo.KinematicsSolver(robot)
        solver.mask_fbase(True)
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(False)
        task = solver.add_frame_task(baxter.EE_FRAME, np.eye(4))
        task.configure("gripper", "soft", 1.0, 1.0)
        joints = solver.add_joints_task()
        joints.set_joints({n: float(v) for n, v in zip(baxter.joints("right"), baxter.NEUTRAL)})
        joints.configure("right_arm", "hard")
        _IK.update(robot=robot, solver=solver, task=task)
    robot, solver, task = _IK["robot"], _IK["solver"], _IK["task"]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, target
    task.T_world_frame = T
    best = None
    for q0 in starts:
        baxter.set_arm(robot, q0)
        for it in range(300):
            solver.solve(True)
            robot.update_kinematics()
            if it % 25 == 24:
                Tq = robot.get_T_world_frame(baxter.EE_FRAME)
                if np.linalg.norm(Tq[:3, 3] - target) < 1e-5 and rot_err(Tq[:3, :3], R) < 1e-5:
                    break
        q = np.array([robot.get_joint(n) for n in baxter.JOINTS])
        Tq = baxter.fk(q)  # checked on the shared model, not the solver's
        err = np.linalg.norm(Tq[:3, 3] - target), rot_err(Tq[:3, :3], R)
        if best is None or err[0] < best[1][0]:
            best = (q, err)
        if err[0] < 1e-4 and err[1] < 1e-3:
            break
    return best


@pytest.mark.parametrize("point", ["shared_ws", "robot_bin", "human_bin", "human_ws"])
def test_cell_points_reachable_with_downward_gripper(point):
    R = baxter.fk(baxter.NEUTRAL)[:3, :3]  # the neutral, downward orientation is held fixed
    rng = np.random.default_rng(5)
    starts = [baxter.NEUTRAL] + [baxter.random_q(rng, 0.4) for _ in range(6)]
    p = np.array(getattr(DEFAULT.cell, point))
    # the point and 5 cm either side of it along each axis (margin for the paths)
    for d in [np.zeros(3), *(0.05 * np.vstack([np.eye(3), -np.eye(3)]))]:
        q, (e_pos, e_rot) = _placo_ik(p + d, R, starts)
        assert e_pos <= 1e-3, f"{point}{d}: {e_pos:.4f} m"
        assert e_rot <= 1e-2
        assert np.all(q >= LIM["lower"] - 1e-9) and np.all(q <= LIM["upper"] + 1e-9)
        starts = [q] + starts  # warm start the neighbours
    # and MuJoCo agrees the gripper is there
    sim = cell.CellSim()
    q, _ = _placo_ik(p, R, starts)
    sim.reset(q)
    assert np.linalg.norm(sim.ee_pos() - p) <= 1e-3


# ---------------------------------------------------------------- layout, parts, hand

def test_layout_worker_faces_robot():
    c = DEFAULT.cell
    # the worker's points are on the far side of the shared workspace from Baxter (+x)
    assert c.human_ws[0] > c.shared_ws[0] and c.worker_x > max(c.human_ws[0], c.human_bin[0])
    # the robot bin is nearer to Baxter than the worker's points
    assert c.robot_bin[0] < c.shared_ws[0]


def test_parts_start_in_their_bins(sim):
    sim.reset()
    c = DEFAULT.cell
    assert len(sim.parts) == 3 * DEFAULT.task.N_p
    for part in sim.parts:
        kind = part.rsplit("_", 1)[0]
        assert kind in cell.PARTS
        centre = c.human_bin if kind == "face_plate" else c.robot_bin
        p = sim.part_pos(part)
        assert abs(p[0] - centre[0]) < c.bin_size[0] / 2 and abs(p[1] - centre[1]) < c.bin_size[1] / 2
        assert c.table_top_z < p[2] < c.table_top_z + c.bin_size[2]


def test_attach_carries_part_and_release_drops_it():
    sim = cell.CellSim()
    c = DEFAULT.cell
    for _ in range(50):
        sim.step(np.zeros(7))
    sim.attach("i_drive_1")
    cmd = np.array([0.2, 0.2, -0.2, 0.2, 0.0, 0.0, 0.0])
    for _ in range(50):
        sim.step(cmd)
        T = sim.ee_pose()
        # centre held grasp_offset back along the gripper's approach axis (z)
        expect = T[:3, 3] - c.grasp_offset * T[:3, 2]
        assert np.linalg.norm(sim.part_pos("i_drive_1") - expect) < 2e-3
    for _ in range(20):
        sim.step(np.zeros(7))
    held = sim.part_pos("i_drive_1")
    sim.release("i_drive_1")
    assert sim.attached == {}
    for _ in range(150):
        sim.step(np.zeros(7))
    p = sim.part_pos("i_drive_1")
    assert p[2] < held[2] - 0.05  # it fell
    assert p[2] > c.table_top_z  # and rests on something, not through the table
    assert np.linalg.norm(p[:2] - held[:2]) < 0.15  # a box dropped ~20 cm may tumble a little
    va = sim._part["i_drive_1"]["vadr"]
    assert np.abs(sim.physics.data.qvel[va:va + 6]).max() < 0.01  # at rest


def test_hand_mocap_and_carry():
    sim = cell.CellSim()
    c = DEFAULT.cell
    assert np.allclose(sim.hand_pos(), c.human_ws)
    sim.set_hand(c.human_bin)
    sim.step(np.zeros(7))
    assert np.allclose(sim.hand_pos(), c.human_bin)
    sim.attach("face_plate_0", to="hand")
    a, b = np.array(c.human_bin), np.array(c.human_ws)
    for k in range(60):
        sim.set_hand(a + min(k / 40, 1.0) * (b - a))
        sim.step(np.zeros(7))
    assert np.linalg.norm(sim.part_pos("face_plate_0") - b) < 3e-3
    sim.release("face_plate_0")


# ---------------------------------------------------------------- bad input

def test_bad_inputs(sim):
    with pytest.raises(ValueError, match="arm"):
        cell.CellSim(arm="middle")
    with pytest.raises(ValueError, match="qdot_cmd"):
        sim.step(np.zeros(6))
    with pytest.raises(ValueError, match="qdot_cmd"):
        sim.step([0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="duration"):
        sim.step(np.zeros(7), 0.003)
    with pytest.raises(ValueError, match="q"):
        sim.reset(np.zeros(5))
    with pytest.raises(ValueError, match="joint limits"):
        sim.reset(np.full(7, 3.0))
    with pytest.raises(ValueError, match="p"):
        sim.set_hand([0, 0, np.nan])
    with pytest.raises(ValueError, match="part"):
        sim.attach("steering_wheel")
    with pytest.raises(ValueError, match="to"):
        sim.attach("i_drive_0", to="foot")
    sim.reset()


def test_out_of_range_command_is_clipped(sim):
    sim.reset()
    sent = sim.step(np.array([10.0, -10.0, 2.0, -2.0, 9.0, -9.0, 1.0]))
    assert np.allclose(sent, [1.5, -1.5, 1.5, -1.5, 4.0, -4.0, 1.0])
    # at a limit, a command pushing outward is cut to what reaches the limit in one tick
    q = sim.arm_q()
    lo, hi = LIM["lower"] + sim.limit_margin, LIM["upper"] - sim.limit_margin
    q[0] = hi[0] - 0.002
    sim.reset(q)
    sent = sim.step(np.r_[1.5, np.zeros(6)])
    assert sent[0] == pytest.approx(0.002 / DEFAULT.control.Ts_clik, rel=1e-6)
    assert lo[0] < hi[0]
    sim.reset()


# ---------------------------------------------------------------- the per-tick fast paths (issue 20)

def test_fast_paths_step_like_the_full_checks():
    # sim A is fed what the trial feeds (float64 arrays, the default tick: views, substeps resolved
    # once, clipping into buffers); twin B is fed lists and an explicit np.float64 duration, which
    # takes the full checks, the named indices and safe_qdot. Same physics to the last bit, and the
    # command sent is the clip worked out here with np.clip.
    a, b = cell.CellSim(), cell.CellSim()
    rng = np.random.default_rng(8)
    dt = DEFAULT.control.Ts_clik
    lo, hi, vmax = LIM["lower"] + a.limit_margin, LIM["upper"] - a.limit_margin, LIM["velocity"]
    for k in range(60):
        cmd = rng.normal(0.0, 0.5 if k < 20 else 4.0, 7)       # from k = 20 on, mostly clipped
        hand = DEFAULT.cell.human_ws + rng.normal(0.0, 0.05, 3)
        if k == 5:
            a.attach("i_drive_0"), b.attach("i_drive_0")
        if k == 30:
            a.release("i_drive_0"), b.release("i_drive_0")
        a.set_hand(hand), b.set_hand(list(hand))
        q = a.arm_q()
        expected = np.clip(np.clip(cmd, (lo - q) / dt, (hi - q) / dt), -vmax, vmax)
        sa, sb = a.step(cmd), b.step(list(cmd), np.float64(dt))
        assert np.array_equal(sa, expected) and np.array_equal(sa, sb)
        assert np.array_equal(a._d.qpos, b._d.qpos) and np.array_equal(a._d.qvel, b._d.qvel)
        assert np.array_equal(a.arm_q(), b._d.qpos[b._qadr]) and np.array_equal(a.arm_qdot(), b._d.qvel[b._vadr])
        assert np.array_equal(a.ee_pos(), b.ee_pose()[:3, 3]) and np.array_equal(a.hand_pos(), hand)
    assert np.any(sa != cmd)                                    # the last ticks were clipped
    # arrays that are not float64 take the full check and give the same command
    assert np.array_equal(a.step(np.zeros(7, dtype=np.float32)), b.step([0] * 7, np.float64(dt)))


def test_fast_checks_refuse_what_the_full_checks_refuse(sim):
    sim.reset()
    for bad in (np.full(7, np.inf), np.r_[np.zeros(6), np.nan], np.r_[np.inf, -np.inf, np.zeros(5)]):
        with pytest.raises(ValueError, match="qdot_cmd"):
            sim.step(bad)
        with pytest.raises(ValueError, match="qdot_cmd"):
            cell.safe_qdot(bad, baxter.NEUTRAL, LIM["lower"], LIM["upper"], LIM["velocity"], 0.01)
    with pytest.raises(ValueError, match="p"):
        sim.set_hand(np.array([0.5, np.nan, 0.0]))
    with pytest.raises(ValueError, match="duration"):
        cell.safe_qdot(np.zeros(7), baxter.NEUTRAL, LIM["lower"], LIM["upper"], LIM["velocity"], float("inf"))
    with pytest.raises(ValueError, match="duration"):
        cell.safe_qdot(np.zeros(7), baxter.NEUTRAL, LIM["lower"], LIM["upper"], LIM["velocity"], -0.01)
    # finite values whose sum overflows fail the fast check and pass the full one: clipped to vmax
    up, down = sim.step(np.full(7, 1e308)), sim.step(np.full(7, -1e308))
    assert np.all(up > 0) and np.all(down < 0)
    assert np.all(np.abs(up) <= LIM["velocity"]) and np.all(np.abs(down) <= LIM["velocity"])
    assert np.array_equal(cell.safe_qdot(np.full(7, 1e308), baxter.NEUTRAL, LIM["lower"], LIM["upper"],
                                         LIM["velocity"], 0.01), LIM["velocity"])
    assert np.all(np.isfinite(sim.arm_q()))
    sim.reset()


def test_views_follow_reset_and_set_hand(sim):
    q = baxter.random_q(np.random.default_rng(4), 0.2)
    for _ in range(3):
        sim.step(np.full(7, 0.3))
    sim.set_hand([0.1, 0.2, 0.3])
    sim.reset(q)
    assert np.array_equal(sim.arm_q(), q) and np.array_equal(sim.arm_qdot(), np.zeros(7))
    assert np.array_equal(sim.hand_pos(), DEFAULT.cell.human_ws)
    assert np.array_equal(sim.ee_pos(), sim.ee_pose()[:3, 3])
    out = sim.arm_q()
    sim.step(np.full(7, 0.3))
    assert np.array_equal(out, q)            # arm_q returns a copy, not the live view
    sim.reset()


# ---------------------------------------------------------------- composer env

def test_make_env_spec_and_observables():
    env = cell.make_env(seed=0)
    spec = env.action_spec()
    assert spec.shape == (7,)
    assert np.allclose(spec.maximum, LIM["velocity"]) and np.allclose(spec.minimum, -LIM["velocity"])
    ts = env.reset()
    obs = ts.observation
    assert np.allclose(obs["joint_pos"], baxter.NEUTRAL)
    assert np.allclose(obs["gripper_pos"], baxter.fk(baxter.NEUTRAL)[:3, 3], atol=1e-9)
    assert np.allclose(obs["hand_pos"], DEFAULT.cell.human_ws)
    assert obs["part_poses"].shape == (3 * DEFAULT.task.N_p, 7)
    cmd = np.array([0.3, -0.3, 0.3, 0.3, -0.5, 0.5, -0.5])
    for _ in range(10):
        ts = env.step(cmd)
    assert np.allclose(ts.observation["joint_vel"], cmd, rtol=0.05)
    q = ts.observation["joint_pos"]
    assert np.allclose(ts.observation["gripper_pos"], baxter.fk(q)[:3, 3], atol=1e-6)
    # out of spec: clipped to the limits, NaN raises
    for _ in range(5):
        ts = env.step(np.full(7, 50.0))
    assert np.all(np.abs(ts.observation["joint_vel"]) <= LIM["velocity"] * 1.02)
    with pytest.raises(ValueError):
        env.step(np.full(7, np.nan))



def test_make_env_steps_cellsim_bit_for_bit():
    # the composer task is a thin adaptor over the same MJCF: from the same start, the same actions
    # give the same joint angles and gripper position as CellSim's, to the last bit
    from hrc.cell import env as cell_env

    env = cell.make_env(seed=0)
    assert type(env.task) is cell_env.CellTask and type(env.task.root_entity) is cell_env.Cell
    assert env.task.root_entity.mjcf_model.to_xml_string(precision=17) == cell.cell_xml()
    sim = cell.CellSim()
    ts = env.reset()
    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.uniform(-2.0, 2.0, 7)       # partly out of spec: both clip it the same way
        ts = env.step(a)
        sent = sim.step(a)
        assert np.array_equal(ts.observation["joint_pos"], sim.arm_q())
        assert np.array_equal(ts.observation["gripper_pos"], sim._d.site_xpos[sim._site])
    assert np.all(np.abs(sent) <= LIM["velocity"])
    # composer compiles a new physics at each reset: the task's cached indices follow it
    ts, _ = env.reset(), sim.reset()
    for _ in range(10):
        a = rng.uniform(-2.0, 2.0, 7)
        ts = env.step(a)
        sim.step(a)
        assert np.array_equal(ts.observation["joint_pos"], sim.arm_q())
        assert np.array_equal(ts.observation["part_poses"][:, :3],
                              np.array([sim.part_pos(n) for n in sim.parts]))
    assert list(ts.observation) == ["joint_pos", "joint_vel", "gripper_pos", "gripper_xmat", "hand_pos",
                                    "part_poses"]


def test_make_env_refuses_a_wrong_arm():
    with pytest.raises(ValueError, match="arm"):
        cell.make_env(arm="middle")

def test_params_change_the_model():
    c = dataclasses.replace(DEFAULT.cell, table_top_z=-0.25)
    p = dataclasses.replace(DEFAULT, cell=c)
    sim = cell.CellSim(p)
    m = sim.physics.model
    top = m.geom("table_top")
    assert m.body_pos[int(top.bodyid[0])][2] + top.size[2] == pytest.approx(-0.25)
    assert cell.cell_xml(p) is cell.cell_xml(p)  # cached


# ---------------------------------------------------------------- invariant of the clipping

@settings(max_examples=200, deadline=None)
@given(frac=arrays(float, 7, elements=st.floats(0.0, 1.0)),
       cmd=arrays(float, 7, elements=st.floats(-1e3, 1e3)))
def test_safe_qdot_respects_both_limits(frac, cmd):
    lo, hi, vmax = LIM["lower"], LIM["upper"], LIM["velocity"]
    q = lo + frac * (hi - lo)
    dt = DEFAULT.control.Ts_clik
    qd = cell.safe_qdot(cmd, q, lo, hi, vmax, dt)
    assert np.all(np.abs(qd) <= vmax + 1e-12)
    assert np.all(q + qd * dt <= hi + 1e-12) and np.all(q + qd * dt >= lo - 1e-12)
    # a command that already satisfies both limits is sent unchanged
    inside = (np.abs(cmd) <= vmax) & (q + cmd * dt <= hi - 1e-9) & (q + cmd * dt >= lo + 1e-9)
    assert np.array_equal(qd[inside], cmd[inside])


def test_bad_params_and_seeds_are_named():
    with pytest.raises(ValueError, match="params"):
        cell.part_names({})
    with pytest.raises(ValueError, match="params"):
        cell.cell_mjcf({})
    with pytest.raises(ValueError, match="seed"):
        cell.CellSim(seed=True)
    with pytest.raises(ValueError, match="params"):
        cell.CellSim({})
    with pytest.raises(ValueError, match="seed"):
        cell.make_env(-1)
    with pytest.raises(ValueError, match="params"):
        cell.CellTask({})                 # hrc.cell.env.CellTask, through hrc.cell.sim on first use
