"""The figures of chapter 10's sensitivity section (``hrc.figures.sensitivity``): the tornado shows zero
and a margin even when every effect of a panel is equal, a bar of no width is drawn as a tick, and the
flip map carries its colour scale and the k/m count of each cell that flips."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from hrc.figures import sensitivity as fsens
from hrc.study import sensitivity


def _run():
    """A two-factor Morris design (v_phys, share_experience; 2 trajectories) with hand-made outputs: a
    trial output that only v_phys moves, by the same amount at both of its steps (its bar has no width),
    and one decision that v_phys flips at every step."""
    design = sensitivity.morris_design(["v_phys", "share_experience"], trajectories=2, seed=0)
    v = design["v_phys"].to_numpy(float)
    outputs = pd.DataFrame({"F|velocity": 10.0 * v,
                            "decision|velocity|omnibus significant": (v > 0.4).astype(float),
                            "decision|trust|omnibus significant": np.ones(len(design))})
    return design, outputs


def test_tornado_shows_zero_and_draws_equal_effects_as_a_tick():
    design, outputs = _run()
    fig = fsens.tornado(design, outputs, columns=["F|velocity"])
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    ee = sensitivity.elementary_effects(design, outputs["F|velocity"].to_numpy(float))
    assert np.ptp(ee["v_phys"]) == 0 and np.all(ee["share_experience"] == 0)
    assert lo < 0 < hi and hi > ee["v_phys"][0] and lo < 0 - 0.05 * ee["v_phys"][0]      # zero and a margin
    assert any(np.allclose(line.get_xdata(), 0) for line in ax.lines)                    # the zero line
    assert any(line.get_marker() == "|" for line in ax.lines)                           # the tick of no width
    plt.close(fig)


def test_flip_map_has_a_colour_scale_and_counts():
    design, outputs = _run()
    ax = fsens.flip_map(design, outputs)
    fig = ax.figure
    assert len(fig.axes) == 2                                                            # the colour bar
    assert "flip" in fig.axes[1].get_ylabel()
    steps = sum(n == "v_phys" for _, _, n in sensitivity.steps(design))
    flips = sensitivity.flips(design, outputs)
    k = int((flips["factor"] == "v_phys").sum())
    assert f"{k}/{steps}" in [t.get_text() for t in ax.texts]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels and all("holds at" in s for s in labels) and not any(s.startswith("trust") for s in labels)
    plt.close(fig)
