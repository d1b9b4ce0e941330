"""Figure 1's snapshot panels: large enough that every disk of the packing is seen (N = 2500: 2500 disks)."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from jampy.report.figs import fig1


@pytest.mark.parametrize("n", [48, 512, 2500, 10000])
def test_snapshot_panels_give_each_disk_its_minimum_size(n):
    """Every snapshot cell of the layout for N disks is at least snapshot_side_in(N) wide and tall after the
    constrained layout (less its colour bar and labels: SNAPSHOT_MARGIN_IN), or the layout is the small one."""
    fig, series, zoom, snap = fig1.layout(n)
    axes = [fig.add_subplot(snap(i, j)) for i in range(2) for j in range(2)]
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlim(0, 1.05 * np.sqrt(n))
        ax.set_ylim(0, 1.05 * np.sqrt(n))
    fig.canvas.draw()
    need = min(fig1.snapshot_side_in(n), fig1.WIDTH / 2 - 0.9)
    for ax in axes:
        bb = ax.get_position().transformed(fig.transFigure).transformed(fig.dpi_scale_trans.inverted())
        side = min(bb.width, bb.height)
        if fig1.snapshot_side_in(n) <= fig1.RIGHT_PANEL_IN:
            assert fig.get_figheight() == fig1.HEIGHT  # small packings: the snapshots in the right column
        else:
            assert side >= 0.9 * need, (n, side, need)  # 10 %: the cell also holds the colour bar's gap
            # the small disk (diameter 1) spans at least DISK_MIN_PT points, up to the width the figure has
            assert side * 72 / (1.05 * np.sqrt(n)) >= 0.9 * min(fig1.DISK_MIN_PT, need * 72 / (1.05 * np.sqrt(n)))
    plt.close(fig)


def test_n2500_gets_the_full_width_grid():
    assert fig1.snapshot_side_in(2500) > fig1.RIGHT_PANEL_IN >= fig1.snapshot_side_in(512)
