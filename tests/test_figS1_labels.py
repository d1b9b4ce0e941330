"""Figure S1 with many systems (the records' stress-strain figure, 24 systems): the seed labels do not overlap."""

from types import SimpleNamespace

import numpy as np
import pytest

from jampy.report.figs import figS1


def _systems(n):
    g = np.linspace(0, 0.01, 101)
    out = []
    for k in range(n):
        # alternate curves that end high (3.5 x their typical stress) and low: their ends crowd each other
        end = 3.5 if k % 2 == 0 else 0.0
        sx = 1e-4 * np.concatenate([np.full(60, 1.0), np.linspace(1.0, end, 41)])
        out.append(SimpleNamespace(seed=k + 1, status="ok", ok=True, strain=g, shear_stress=sx,
                                   dpe=np.zeros(100), event_frame=-1))
    return out


def test_spread_keeps_order_and_gap():
    y = np.array([0.0, 0.1, 0.05, 3.0, 3.02])
    z = figS1.spread(y, 0.5)
    assert list(np.argsort(z)) == list(np.argsort(y, kind="stable"))
    assert np.diff(np.sort(z)).min() >= 0.5 - 1e-12
    assert np.mean(z) == pytest.approx(np.mean(y))
    assert np.array_equal(figS1.spread(np.array([0.0, 1.0]), 0.5), [0.0, 1.0])  # far apart: unmoved


def test_seed_labels_do_not_overlap(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    figs = []
    monkeypatch.setattr(figS1.style, "save", lambda fig, out_dir, name: figs.append(fig))
    figS1.draw(_systems(24), 1e-5, tmp_path)
    fig = figs[0]
    fig.canvas.draw()
    ax = fig.axes[0]
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in ax.texts if t.get_text().isdigit()]
    assert len(boxes) == 24
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (i + 1, j + 1)
    plt.close(fig)
