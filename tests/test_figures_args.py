"""The data-argument checks of ``hrc.figures`` (issue 19): valid input still gives the numbers worked
out by hand, the bounds hold, and a wrong shape is named with the argument."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from hrc.figures import cell as fcell
from hrc.figures import human as fh
from hrc.figures import paths as fpaths
from hrc.figures import trust as ftrust
from hrc.kinematics import MoveLog
from hrc.paths import CubicPath, HandDensity

POIS = [[0.6, 0.3, 0.0], [0.55, 0.5, 0.05], [0.45, 0.7, 0.0]]


def _log():
    t = np.array([0.0, 0.05, 0.1, 0.2, 0.3])
    s = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    z = np.zeros((5, 3))
    return MoveLog(t=t, s=s, v=np.ones(5), p=z, p_ref=z, error=np.array([1.0, 2, 3, 4, 5]) / 1e3,
                   q=np.zeros((5, 7)), qdot=np.zeros((5, 7)), done=True)


def test_tracking_summary_of_a_hand_made_log():
    # t < 0.1: ticks 0, 1 (2 mm); s >= 0.4 - 0.01: tick 4 (5 mm); between: 3 and 4 mm
    st = fpaths.tracking_summary(_log())
    assert st["start_max_mm"] == pytest.approx(2.0)
    assert st["end_max_mm"] == pytest.approx(5.0)
    assert st["steady_max_mm"] == pytest.approx(4.0)
    assert st["steady_rms_mm"] == pytest.approx(np.sqrt((9 + 16) / 2))
    assert st["duration_s"] == 0.3 and st["done"] is True
    with pytest.raises(ValueError, match=r"length = 0 is invalid"):
        fpaths.tracking_summary(_log(), length=0)
    with pytest.raises(ValueError, match=r"logs\['a'\].*MoveLog"):
        fpaths.tracking_plot({"a": {"t": [0.0]}})


def test_reach_profile_counts_the_samples_near_the_path_ends():
    path = CubicPath(POIS)
    rng = np.random.default_rng(0)
    p0 = path.position(np.array([0.0]))[0]
    near = p0 + rng.uniform(-1e-3, 1e-3, (10, 3))            # 10 samples within 2 mm of p(0)
    far = p0 + [5.0, 5.0, 0.0] + rng.uniform(-1e-3, 1e-3, (10, 3))
    dens = HandDensity(np.r_[near, far], radius=0.15)
    # p(L) = (0.45, 0.7) lies 0.43 m from p(0) in x-y: no sample within 0.15 m there
    s, f = fpaths.reach_profile(dens, path, n=2)
    np.testing.assert_allclose(s, [0.0, path.length])
    np.testing.assert_allclose(f, [0.5, 0.0])
    s, f = fpaths.reach_profile(dens, path, n=np.int64(3))    # numpy integers are integers
    assert len(f) == 3
    for bad in (1, 2.0, fpaths.MAX_PROFILE_POINTS + 1):
        with pytest.raises(ValueError, match=r"^n = "):
            fpaths.reach_profile(dens, path, n=bad)
    with pytest.raises(ValueError, match=r"library has no path 'fwd_safe'"):
        fpaths.exposure_plot({"fwd_efficient": path}, dens)


def test_shapes_are_named_before_drawing():
    t = np.linspace(0, 1, 4)
    with pytest.raises(ValueError, match=r"^P has shape \(4, 2\)"):
        fh.hand_trace(t, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"^qdot has shape \(4, 2\)"):
        fcell.step_response(t, np.zeros((4, 2)), np.zeros(3), ("a", "b", "c"))
    with pytest.raises(ValueError, match=r"^k = 4 is invalid"):
        fh.forecast_snapshot(t, np.zeros((4, 3)), [None] * 4, 4, np.zeros((2, 3)), np.zeros((2, 3)), 1, 0.01)
    with pytest.raises(ValueError, match=r"^log is empty"):
        ftrust.regions(pd.DataFrame({"t": [], "S_R": []}))
    with pytest.raises(ValueError, match=r"^lambdas = 0"):
        fpaths.damping_plot([0.1, 1.0], [0])


def test_valid_arrays_still_draw_the_same_lines():
    t = np.linspace(0, 1, 5)
    P = np.c_[t, 2 * t, 3 * t]
    ax = fh.hand_trace(list(t), P.tolist())                    # lists are arrays too
    for d, line in enumerate(ax.get_lines()[:3]):
        np.testing.assert_allclose(line.get_ydata(), (d + 1) * t)
    plt.close(ax.figure)
