"""Faces of Fig. 7: display aspect ratio, pupils that look toward the hand (pixel centroids)."""
import io

import numpy as np
import pytest
from PIL import Image

from hrc import faces
from hrc.emotion import EXPRESSIONS


def _pupil_centroid(img):
    a = np.asarray(img)
    mask = np.all(a == np.array(faces.PUPIL_COLOR, dtype=np.uint8), axis=2)
    v, u = np.nonzero(mask)
    assert len(u) > 100, "no pupil pixels found"
    return u.mean(), v.mean()


@pytest.mark.parametrize("expr", EXPRESSIONS)
def test_aspect_ratio_is_the_head_screens(expr):
    img = faces.face_image(expr)
    assert img.size == (1024, 600)  # Baxter's head screen
    png = Image.open(io.BytesIO(faces.face_png(expr)))
    assert png.size[0] * 600 == png.size[1] * 1024


def test_faces_differ():
    arrs = [np.asarray(faces.face_image(e)).astype(int) for e in EXPRESSIONS]
    for i in range(3):
        for j in range(i + 1, 3):
            assert np.abs(arrs[i] - arrs[j]).sum(axis=2).astype(bool).mean() > 0.05


def test_display_frame_from_urdf():
    # display = head (z 0.686 above base) -> screen (0.1227 ahead) -> display; its panel faces forward
    T = faces.display_pose()
    assert T[2, 3] == pytest.approx(0.67, abs=0.03)
    assert T[0, 3] == pytest.approx(0.18, abs=0.03)
    n = T[:3, 2]
    assert n[0] > 0.8  # outward normal points ahead of Baxter (+x of base)
    assert abs(T[:3, 0] @ [0, 1, 0]) > 0.99  # panel x along base y


def test_pupil_offset_straight_ahead_is_zero():
    T = faces.display_pose()
    ahead = T[:3, 3] + 0.8 * T[:3, 2]
    assert np.allclose(faces.pupil_offset(ahead), 0.0, atol=1e-9)
    assert np.allclose(faces.pupil_offset(None), 0.0)
    assert np.allclose(faces.pupil_offset([np.nan, 0, 0]), 0.0)


@pytest.mark.parametrize("expr", EXPRESSIONS)
def test_pupils_move_toward_the_hand_side(expr):
    # a worker facing Baxter sees Baxter's left (+y of base) on her right: larger image u
    T = faces.display_pose()
    ahead = T[:3, 3] + 0.8 * T[:3, 2]
    left = ahead + [0, 0.6, 0]
    right = ahead + [0, -0.6, 0]
    low = ahead + [0, 0, -0.6]
    u_c, v_c = _pupil_centroid(faces.face_image(expr, faces.pupil_offset(ahead)))
    u_l, _ = _pupil_centroid(faces.face_image(expr, faces.pupil_offset(left)))
    u_r, _ = _pupil_centroid(faces.face_image(expr, faces.pupil_offset(right)))
    assert u_l > u_c + 10 > u_r + 20
    if expr != "bored":  # bored lids hide the upper half; the downward look is still visible below
        _, v_low = _pupil_centroid(faces.face_image(expr, faces.pupil_offset(low)))
        assert v_low > v_c + 10


def test_pupils_follow_hand_on_the_table():
    # the hand in the shared workspace is below and ahead of the head: pupils look down
    off = faces.pupil_offset([0.85, 0.2, -0.1])
    assert off[1] > 0.3 and off[0] > 0  # down, and toward +y (the viewer's right)


def test_bad_inputs():
    with pytest.raises(ValueError, match="expression"):
        faces.face_image("angry")
    with pytest.raises(ValueError, match="hand_pos_base"):
        faces.pupil_offset([1, 2])
    with pytest.raises(ValueError, match="display_pose_4x4"):
        faces.pupil_offset([1, 0, 0], np.zeros((3, 3)))


def test_bad_looks_and_widths_are_named():
    with pytest.raises(ValueError, match="look"):
        faces.all_faces("left")
    with pytest.raises(ValueError, match="look"):
        faces.face_png("happy", (np.nan, 0.0))
    with pytest.raises(ValueError, match="width_m"):
        faces.pixel_to_panel(10, 10, 0.0)
    # the panel's centre pixel is the panel's origin; a corner is half the width and height away
    assert faces.pixel_to_panel(512, 300, 1.024) == (0.0, 0.0)
    assert faces.pixel_to_panel(0, 0, 1.024) == pytest.approx((-0.512, 0.3))
