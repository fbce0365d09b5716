"""meshcat scene (hrc.scene.cell_scene, hrc.scene.viewer, hrc.scene.meshes): localhost-only server, self-contained export,
recording, COLLADA reading by hand, browser screenshot."""
import re

import numpy as np
import psutil
import pytest
import umsgpack

from hrc import baxter
from hrc.book import browser
from hrc.scene import cell_scene as scene
from hrc.scene import meshes, viewer


@pytest.fixture(scope="module")
def log():
    return scene.synthetic_log(duration=6.0, rate=10.0)


@pytest.fixture(scope="module")
def trial_html(tmp_path_factory, log):
    path = tmp_path_factory.mktemp("scene") / "trial.html"
    size = scene.export_trial_html(log, path)
    return path, size


def test_server_binds_localhost_only():
    with viewer.start_server() as srv:
        assert srv.zmq_url.startswith("tcp://127.0.0.1:")
        conns = [c for c in psutil.Process(srv.proc.pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert len(conns) >= 2  # ZMQ and HTTP/websocket
        assert {c.laddr.ip for c in conns} == {"127.0.0.1"}
        sc = scene.CellScene(zmq_url=srv.zmq_url)  # the whole scene goes through the live server
        sc.set_arm(baxter.NEUTRAL + 0.1)
        sc.close()


def test_scene_refuses_non_local_server():
    with pytest.raises(ValueError, match="127.0.0.1"):
        scene.CellScene(zmq_url="tcp://0.0.0.0:6000")


def test_export_has_no_external_url(trial_html):
    path, size = trial_html
    html = path.read_text()
    assert size == len(html.encode())
    assert size < 5e6, f"exported page is {size / 1e6:.1f} MB"
    refs = re.findall(r"""(?:src|href)\s*=\s*["']?([^"'\s>]+)""", html, flags=re.I)
    assert not [r for r in refs if re.match(r"(https?:)?//", r)], refs
    assert not re.search(r"<script[^>]*\ssrc=", html, flags=re.I)
    assert not re.search(r"<link[^>]*href=", html, flags=re.I)
    assert "MeshCat.Viewer" in html


def _commands(sc):
    return {k: umsgpack.unpackb(v) for k, v in sc.window.commands.items()}


def test_recording_switches_faces_when_the_log_does(log):
    sc = scene.record_trial(log, fps=10.0)
    anim = [v for k, v in _commands(sc).items() if k[0] == "set_animation"][0]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    em = log["emotion"].to_numpy()
    t = log["t"].to_numpy()
    change_t = [t[0]] + [t[i] for i in range(1, len(t)) if em[i] != em[i - 1]]
    for expr in ("happy", "worried", "bored"):
        track = [tr for tr in clips[f"/meshcat/hrc/face/{expr}"]["tracks"] if tr["name"] == ".visible"][0]
        times = [k["time"] / 10.0 for k in track["keys"]]
        assert np.allclose(times, np.array(change_t) - t[0])
        vis = [k["value"] for k in track["keys"]]
        want = [em[np.searchsorted(t, ct)] == expr for ct in change_t]
        assert vis == want
    # the gripper's own link is animated; the right arm is not
    assert "/meshcat/hrc/robot/left_gripper_base_link" in clips
    assert "/meshcat/hrc/robot/right_lower_elbow" not in clips


def test_cluster_decimate_by_hand():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    V1, F1 = meshes.cluster_decimate(V, F, 0.1)
    assert len(V1) == 4 and len(F1) == 2
    V2, F2 = meshes.cluster_decimate(V, F, 10.0)  # everything in one cell: nothing left
    assert len(F2) == 0
    # a fan of three faces; vertices 0 and 1 (10 cm apart) share a 0.5 m cell and merge at their mean
    V = np.array([[0, 0, 0], [0.1, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    F = np.array([[0, 2, 3], [1, 2, 3], [0, 1, 2]])
    V3, F3 = meshes.cluster_decimate(V, F, 0.5)
    # [1, 2, 3] becomes a copy of [0, 2, 3] and [0, 1, 2] collapses to a segment: one face is left
    assert len(F3) == 1
    want = {(0.05, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)}
    assert {tuple(np.round(v.astype(float), 6).tolist()) for v in V3} == want
    assert {tuple(np.round(v.astype(float), 6).tolist()) for v in V3[F3[0]]} == want


def test_bad_logs_raise(log):
    with pytest.raises(ValueError, match="missing columns"):
        scene.record_trial(log.drop(columns=["q_e1"]))
    bad = log.copy()
    bad.loc[0, "emotion"] = "angry"
    with pytest.raises(ValueError, match="emotion"):
        scene.record_trial(bad)


def test_a_faceless_log_read_back_from_csv_replays(log, tmp_path):
    """A C1-C3 log has emotion '' in every row; written to CSV and read back, pandas gives NaN there.
    The replay reads it as the faceless log it was (a page of the same size), and a bad value is named once."""
    import pandas as pd

    faceless = log.assign(emotion="")
    faceless.to_csv(tmp_path / "log.csv", index=False)
    back = pd.read_csv(tmp_path / "log.csv")
    assert back["emotion"].isna().all()
    a, b = tmp_path / "a.html", tmp_path / "b.html"
    assert scene.export_trial_html(back, b) == scene.export_trial_html(faceless, a)   # a page's ids differ, not its size
    bad = back.assign(emotion="angry")
    with pytest.raises(ValueError, match=r"has values \['angry'\]: must be in"):
        scene.record_trial(bad)


def _shot(html_path, png):
    import PIL.Image

    browser.screenshot(html_path, png, width=800, height=600)
    return np.asarray(PIL.Image.open(png).convert("RGB")).astype(int)


@pytest.mark.skipif(not browser.available(), reason="Debian's chromium is not installed at /usr/bin/chromium")
def test_browser_shows_the_robot(tmp_path):
    sc = scene.CellScene()
    sc.save_html(tmp_path / "cell.html")
    empty = viewer.OfflineWindow()
    # same camera and floor grid, no robot: the background the viewer draws by itself
    import meshcat

    v = meshcat.Visualizer(window=empty)
    for k, cmd in sc.window.commands.items():
        if not k[1].startswith("/meshcat"):
            empty.commands[k] = cmd
    (tmp_path / "empty.html").write_text(empty.html())
    a = _shot(tmp_path / "cell.html", tmp_path / "cell.png")
    b = _shot(tmp_path / "empty.html", tmp_path / "empty.png")
    diff = np.abs(a - b).sum(axis=2) > 30
    # the default camera looks at Baxter's torso, which stands near the middle of the picture
    H, W = diff.shape
    centre = diff[int(0.25 * H):int(0.6 * H), int(0.4 * W):int(0.6 * W)]
    assert centre.mean() > 0.3, f"only {centre.mean():.0%} of the centre differs from the empty scene"
    assert diff.mean() < 0.6  # and not the whole picture: the background is still there
    del v


def test_paths_drawn_as_lines():
    pts = np.array([[0.85, 0.2, -0.1], [0.7, 0.5, 0.1], [0.55, 0.8, -0.1]])
    sc = scene.CellScene(paths={"fwd_safe": pts})
    cmds = _commands(sc)
    obj = cmds[("set_object", "/meshcat/hrc/paths/fwd_safe", "")]["object"]
    assert obj["object"]["type"] == "Line"
    with pytest.raises(ValueError, match="polyline"):
        sc.draw_paths({"bad": np.zeros((1, 3))})


_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.001" name="millimeter"/><up_axis>Z_UP</up_axis></asset>
  <library_effects>
    <effect id="red-fx"><profile_COMMON><technique sid="t"><phong>
      <diffuse><color>1 0 0 1</color></diffuse></phong></technique></profile_COMMON></effect>
  </library_effects>
  <library_materials><material id="red"><instance_effect url="#red-fx"/></material></library_materials>
  <library_geometries>
    <geometry id="quad"><mesh>
      <source id="pos"><float_array id="pos-a" count="15">0 0 0 1000 0 0 1000 1000 0 0 1000 0 500 1500 0</float_array>
        <technique_common><accessor source="#pos-a" count="5" stride="3"/></technique_common></source>
      <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
      <polylist material="m" count="1"><input semantic="VERTEX" source="#v" offset="0"/>
        <vcount>5</vcount><p>0 1 2 4 3</p></polylist>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s">
    <node id="n"><translate>0 0 2000</translate><rotate>0 0 1 90</rotate>
      <instance_geometry url="#quad"><bind_material><technique_common>
        <instance_material symbol="m" target="#red"/></technique_common></bind_material></instance_geometry>
    </node>
  </visual_scene></library_visual_scenes>
</COLLADA>
"""


def test_read_dae_by_hand(tmp_path):
    # one pentagon (a polylist of 5 vertices) in millimetres, in a node translated 2 m up and
    # turned 90 degrees about z: a fan of 3 triangles from vertex 0, vertices (x, y) -> (-y, x) in metres
    path = tmp_path / "pentagon.dae"
    path.write_text(_DAE)
    (V, F, rgb), = meshes.read_dae(str(path))
    assert rgb == (1.0, 0.0, 0.0)
    assert F.tolist() == [[0, 1, 2], [0, 2, 4], [0, 4, 3]]
    want = [[0, 0, 2], [0, 1, 2], [-1, 1, 2], [-1, 0, 2], [-1.5, 0.5, 2]]
    assert np.allclose(V, want, atol=1e-12)
    (V2, F2, rgb2), = meshes.mesh_parts(str(path), None)   # one colour: one part, same triangles
    assert rgb2 == rgb and F2.dtype == np.uint32 and F2.tolist() == F.tolist()
    assert np.allclose(V2, want, atol=1e-6)


def test_scene_reexports_the_viewer_for_a_transition():
    assert scene.OfflineWindow is viewer.OfflineWindow
    assert scene.LocalServer is viewer.LocalServer and scene.start_server is viewer.start_server


def test_hex_color_by_hand():
    assert viewer.hex_color((1.0, 0.5, 0.0)) == 0xFF8000        # round(127.5) = 128 = 0x80
    assert viewer.hex_color((2.0, -1.0, 0.2, 0.3)) == 0xFF0033  # clipped; alpha ignored; 51 = 0x33


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="forward"):
        viewer.OfflineWindow(forward=3)
    with pytest.raises(ValueError, match="command"):
        viewer.OfflineWindow().send(None)
    with pytest.raises(ValueError, match="title"):
        viewer.OfflineWindow().html(3)
    with pytest.raises(ValueError, match="zmq_port"):
        viewer.LocalServer(70000)                      # refused before any process starts
    with pytest.raises(ValueError, match="zmq_port"):
        viewer.start_server("6000")
    with pytest.raises(ValueError, match="params"):
        scene.CellScene(params={})
    with pytest.raises(ValueError, match="fps"):
        scene.decimate_log(scene.synthetic_log(duration=1.0), 1e9)
    with pytest.raises(ValueError, match="duration"):
        scene.synthetic_log(duration=1e9)
    with pytest.raises(ValueError, match="rate"):
        scene.synthetic_log(rate=0.0)
    with pytest.raises(ValueError, match="log"):
        scene.check_log([1, 2])


def test_scene_setters_refuse_bad_input():
    sc = scene.CellScene()
    with pytest.raises(ValueError, match="position"):
        sc.set_camera([np.nan, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match=r"\bp\b"):
        sc.set_hand([0.0, 0.0])
    with pytest.raises(ValueError, match=r"\bp\b"):
        sc.set_part("i_drive_0", [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="name"):
        sc.set_part("a/b", [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"\bn\b"):
        sc.draw_paths({"p": np.zeros((2, 3))}, n=0)
    with pytest.raises(ValueError, match="path"):
        sc.save_html("")
    sc.set_hand(None)                                  # tracking lost: hidden, not an error
    sc.set_hand([np.nan, 0.0, 0.0])
    key = ("set_property", "/meshcat/hrc/hand", "visible")
    assert umsgpack.unpackb(sc.window.commands[key])["value"] is False


def test_meshes_refuse_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError, match="path"):
        meshes.read_dae(str(tmp_path / "missing.dae"))
    with pytest.raises(ValueError, match="cell"):
        meshes.cluster_decimate(np.zeros((3, 3)), np.array([[0, 1, 2]]), 0.0)
    with pytest.raises(ValueError, match="decimate"):
        meshes.mesh_parts(str(tmp_path / "missing.dae"), -1.0)


def test_hex_color_refuses_bad_colours():
    for bad in ("red", (1, 0), (1, 0, np.nan)):
        with pytest.raises(ValueError, match="rgb"):
            viewer.hex_color(bad)
