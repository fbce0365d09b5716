"""hrc.baxter: placo's forward kinematics against an independent product of the URDF's joint
transforms (parsed here with xml + numpy), the limits against pinocchio's, and bad input."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hrc import baxter

# ---------------------------------------------------------------- an independent URDF chain

def _rpy(r, p, y):
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _axis_angle(axis, q):
    """Rodrigues' formula."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(q) * K + (1 - np.cos(q)) * K @ K


def _floats(s, default):
    return np.array([float(v) for v in s.split()]) if s else np.array(default, float)


def urdf_chain_fk(q, frame=None, arm=baxter.ARM, path=None):
    """Pose of ``frame`` in link ``base``: the product of the URDF joint origins and rotations."""
    frame = frame or f"{arm}_gripper"
    root = ET.parse(path or baxter.urdf_path()).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    values = dict(zip(baxter.joints(arm), np.asarray(q, float)))
    chain, link = [], frame
    while link != "base":
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
    T = np.eye(4)
    for j in reversed(chain):
        o = j.find("origin")
        A = np.eye(4)
        A[:3, :3] = _rpy(*_floats(o.get("rpy"), [0, 0, 0]))
        A[:3, 3] = _floats(o.get("xyz"), [0, 0, 0])
        if j.get("type") in ("revolute", "continuous"):
            ax = j.find("axis")
            R = np.eye(4)
            R[:3, :3] = _axis_angle(_floats(None if ax is None else ax.get("xyz"), [1, 0, 0]),
                                    values.get(j.get("name"), 0.0))
            A = A @ R
        T = T @ A
    return T


def rot_err(R1, R2):
    """Angle of R1^T R2 (rad)."""
    c = (np.trace(R1.T @ R2) - 1) / 2
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


# ---------------------------------------------------------------- tests

def test_rpy_convention_by_hand():
    # a quarter turn of yaw maps x to y; roll of a quarter turn maps y to z
    assert np.allclose(_rpy(0, 0, np.pi / 2) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(_rpy(np.pi / 2, 0, 0) @ [0, 1, 0], [0, 0, 1])


def test_neutral_gripper_by_hand():
    # At q = 0 the left arm chain is a product of constant transforms; spot-check the shoulder:
    # left_s0 sits at the arm mount (0.024645, 0.219645, 0.118588) turned 45 deg, plus 0.055695
    # along the mount's x axis and 0.011038 up.
    T = urdf_chain_fk(np.zeros(7), "left_upper_shoulder")
    c = np.cos(0.7854)
    expect = [0.024645 + 0.055695 * c, 0.219645 + 0.055695 * np.sin(0.7854), 0.118588 + 0.011038]
    assert np.allclose(T[:3, 3], expect, atol=1e-9)
    assert np.allclose(baxter.fk(np.zeros(7), "left_upper_shoulder")[:3, 3], expect, atol=1e-9)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_placo_fk_matches_urdf_chain(arm):
    rng = np.random.default_rng(7)
    n = 50 if arm == baxter.ARM else 10
    for _ in range(n):
        q = baxter.random_q(rng, 0.0, arm=arm)
        Tp = baxter.fk(q, arm=arm)
        Tu = urdf_chain_fk(q, arm=arm)
        assert np.linalg.norm(Tp[:3, 3] - Tu[:3, 3]) <= 1e-6
        assert rot_err(Tp[:3, :3], Tu[:3, :3]) <= 1e-6


def test_limits_equal_pinocchio_model():
    robot = baxter.load_robot()
    model = robot.model
    lim = baxter.limits()
    for k, name in enumerate(baxter.JOINTS):
        jnt = model.joints[model.getJointId(name)]
        assert lim["lower"][k] == pytest.approx(model.lowerPositionLimit[jnt.idx_q])
        assert lim["upper"][k] == pytest.approx(model.upperPositionLimit[jnt.idx_q])
        assert lim["velocity"][k] == pytest.approx(model.velocityLimit[jnt.idx_v])
    # the URDF's values for Baxter: s0..e1 at 1.5 rad/s, the wrist at 4 rad/s
    assert np.allclose(lim["velocity"], [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])


def test_neutral_is_inside_limits_and_points_down():
    lim = baxter.limits()
    assert np.all(baxter.NEUTRAL > lim["lower"]) and np.all(baxter.NEUTRAL < lim["upper"])
    z = baxter.fk(baxter.NEUTRAL)[:3, 2]  # the gripper's approach axis
    assert z[2] < -0.99  # within ~8 degrees of straight down


def test_random_q_reproducible_and_inside():
    a = baxter.random_q(np.random.default_rng(3), 0.1)
    b = baxter.random_q(np.random.default_rng(3), 0.1)
    lim = baxter.limits()
    assert np.array_equal(a, b)
    assert np.all(a >= lim["lower"] + 0.1) and np.all(a <= lim["upper"] - 0.1)


@pytest.mark.parametrize("bad", [np.zeros(6), np.zeros(8), [0, 0, 0, np.nan, 0, 0, 0], [np.inf] * 7])
def test_bad_configuration_raises(bad):
    with pytest.raises(ValueError, match="q"):
        baxter.fk(bad)
    with pytest.raises(ValueError):
        baxter.check_q(bad)


def test_wrong_arm_and_frame_raise():
    with pytest.raises(ValueError, match="arm"):
        baxter.joints("middle")
    with pytest.raises(ValueError, match="arm"):
        baxter.limits("Left")
    with pytest.raises(ValueError, match="frame"):
        baxter.fk(baxter.NEUTRAL, "no_such_frame")


# ---------------------------------------------------------------- baxter.py is the one URDF reader

def test_rpy_matrix_matches_the_independent_one():
    rng = np.random.default_rng(11)
    for r, p, y in rng.uniform(-np.pi, np.pi, (20, 3)):
        assert np.allclose(baxter.rpy_matrix(r, p, y), _rpy(r, p, y), atol=1e-15)


def test_urdf_parsed_once_and_shared():
    assert baxter.urdf_root() is baxter.urdf_root()
    assert baxter.urdf_root().tag == "robot"


def test_visuals_by_an_independent_parse():
    root = ET.parse(baxter.urdf_path()).getroot()
    kinds = ("mesh", "box", "cylinder", "sphere")
    want = [(link.get("name"), i, vis.find("geometry")[0].tag) for link in root.findall("link")
            for i, vis in enumerate(link.findall("visual")) if vis.find("geometry")[0].tag in kinds]
    got = baxter.visuals()
    assert [(v.link, v.index, v.kind) for v in got] == want
    for v in got:
        assert v.origin.shape == (4, 4) and not v.origin.flags.writeable
        assert np.allclose(v.origin[:3, :3].T @ v.origin[:3, :3], np.eye(3), atol=1e-12)
        if v.kind == "mesh":
            assert v.filename.is_file() and v.filename.suffix.lower() == ".dae"
    # the head display is a 0.218 m x 0.16 m box (faces.py and scene.FACE_WIDTH rely on it)
    display, = [v for v in got if v.link == "display"]
    assert display.kind == "box" and display.size[:2] == pytest.approx((0.218, 0.16))


def test_collision_radii_and_mujoco_urdf():
    radii = dict(baxter.collision_radii())
    # every link whose first collision shape is a cylinder, radius read by hand from the file
    root = ET.parse(baxter.urdf_path()).getroot()
    want = {}
    for link in root.findall("link"):
        cyl = [c.find("geometry/cylinder") for c in link.findall("collision")]
        cyl = [c for c in cyl if c is not None]
        if cyl:
            want[link.get("name")] = float(cyl[0].get("radius"))
    assert radii == want and len(radii) > 5
    mj = ET.fromstring(baxter.mujoco_urdf())
    assert mj.findall(".//mesh") == []                           # no COLLADA left for MuJoCo
    assert mj.find("mujoco/compiler").get("fusestatic") == "false"
    assert len(mj.findall("joint")) == len(root.findall("joint"))
    assert baxter.urdf_root().find("mujoco") is None             # the shared tree is untouched
    assert baxter.urdf_root().findall(".//mesh")


def test_the_urdf_is_parsed_in_baxter_only():
    # hrc's modules read the URDF's XML only through baxter (kinematics hands its path to pinocchio)
    from pathlib import Path

    import hrc

    readers = []
    for f in sorted(Path(hrc.__file__).parent.rglob("*.py")):
        text = f.read_text(encoding="utf-8")
        if "ET.parse(" in text or "ElementTree" in text or "minidom" in text:
            readers.append(f.name)
    assert readers == ["baxter.py", "meshes.py"]    # meshes.py reads the COLLADA files


def test_importing_faces_does_not_import_the_scene():
    import subprocess
    import sys

    code = "import sys, hrc.faces; print(sorted(m for m in sys.modules if m.startswith('hrc')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert eval(out) == ["hrc", "hrc._checks", "hrc.baxter", "hrc.emotion", "hrc.faces"]


def test_random_q_refuses_a_bad_rng_or_margin():
    with pytest.raises(ValueError, match="rng"):
        baxter.random_q(3)
    narrowest = float(np.min(baxter.limits()["upper"] - baxter.limits()["lower"]))
    with pytest.raises(ValueError, match="margin"):
        baxter.random_q(np.random.default_rng(0), margin=narrowest / 2)   # no room left to draw from
    with pytest.raises(ValueError, match="margin"):
        baxter.random_q(np.random.default_rng(0), margin=-0.1)


def test_visual_and_rpy_refuse_bad_input():
    with pytest.raises(ValueError, match="kind"):
        baxter.Visual("l", 0, np.eye(4), "blob", (), None, (1, 1, 1, 1))
    with pytest.raises(ValueError, match="origin"):
        baxter.Visual("l", 0, np.eye(3), "box", (1, 1, 1), None, (1, 1, 1, 1))
    with pytest.raises(ValueError, match=r"\br\b"):
        baxter.rpy_matrix("0.1", 0, 0)
    with pytest.raises(ValueError, match=r"\by\b"):
        baxter.rpy_matrix(0, 0, np.nan)
