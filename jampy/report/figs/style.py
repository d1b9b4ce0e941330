"""Shared style of the figures: sizes, fonts, units, labels, colours, panel letters, saving, CSVs, bands.

Every figure is drawn at its printed size: :data:`SINGLE_COLUMN_IN` or :data:`DOUBLE_COLUMN_IN`
wide (never more than :data:`MAX_WIDTH_IN`), in the one style :data:`RC` (no text below
:data:`MIN_FONT_PT`), applied by every builder through :func:`styled` (or :func:`rc`) and
created by :func:`figure` / :func:`subplots` (constrained layout, so nothing overlaps or is
clipped). Figures carry no titles: what a figure shows, for how many systems and which frame is
said by its caption (jampy/report/captions, read by report.md and the Snakemake report); axes
carry at most a short label that tells panels apart ("T = 50"). Panel letters: :func:`letter`, the same everywhere.
"""

from __future__ import annotations

import functools
import textwrap
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors as mcolors
from matplotlib import ticker
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.transforms import ScaledTranslation

from jampy.io.paths import atomic
from jampy.io.tables import write_csv

NO_EVENT = "no system with a selected event"
DPI = 300
#: the files of every figure by default: PNG at :data:`DPI` (what report.md and ``snakemake --report`` show)
#: and PDF (vector, for print)
FORMATS = ("png", "pdf")
_FORMATS = ContextVar("jampy_figure_formats", default=FORMATS)
#: the formats matplotlib writes (:func:`formats` accepts these)
WRITABLE_FORMATS = frozenset(FigureCanvasBase.get_supported_filetypes())
#: printed widths [in]: one journal column, two columns (a full page), and the most any figure may take
SINGLE_COLUMN_IN = 3.4
DOUBLE_COLUMN_IN = 7.0
MAX_WIDTH_IN = 7.5
#: the smallest font of any text in a figure at its printed size [pt] (tick labels, legends)
MIN_FONT_PT = 7.0
#: axis labels, short axes labels, in-axes text
FONT_PT = 8.0
#: panel letters (bold lowercase)
LETTER_PT = 9.0
#: where a panel letter sits: this far left of and above the axes' top-left corner [in]
LETTER_OFFSET_IN = (0.06, 0.04)
#: the most labelled ticks of a log colour bar (at its printed height they would touch)
MAX_COLORBAR_TICKS = 5
#: the one matplotlib style of every figure
RC = {
    "font.size": FONT_PT, "axes.labelsize": FONT_PT, "axes.titlesize": FONT_PT, "figure.titlesize": FONT_PT,
    "xtick.labelsize": MIN_FONT_PT, "ytick.labelsize": MIN_FONT_PT, "legend.fontsize": MIN_FONT_PT,
    "legend.title_fontsize": MIN_FONT_PT, "figure.labelsize": FONT_PT,
    "axes.linewidth": 0.6, "xtick.major.width": 0.6, "ytick.major.width": 0.6, "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4, "xtick.major.size": 2.5, "ytick.major.size": 2.5, "xtick.minor.size": 1.5,
    "ytick.minor.size": 1.5, "lines.linewidth": 1.0, "lines.markersize": 3.0, "axes.titlepad": 3.0,
    "axes.labelpad": 2.0, "legend.frameon": False, "legend.handlelength": 1.6, "legend.borderaxespad": 0.3,
    "legend.labelspacing": 0.3, "legend.handletextpad": 0.4, "legend.columnspacing": 1.0,
    "axes.formatter.use_mathtext": True, "figure.dpi": 100, "savefig.dpi": DPI, "pdf.compression": 6,
    "figure.constrained_layout.h_pad": 0.03, "figure.constrained_layout.w_pad": 0.03,
    "figure.constrained_layout.hspace": 0.03, "figure.constrained_layout.wspace": 0.03,
}


@contextmanager
def rc():
    """The figures' matplotlib style (:data:`RC`) for the ``with`` block."""
    with plt.rc_context(RC):
        yield


def styled(fn):
    """Decorator: run a figure builder in the figures' style (:func:`rc`)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with rc():
            return fn(*args, **kwargs)

    return wrapper


def figure(width, height):
    """A new figure ``width`` x ``height`` inches (``width`` at most :data:`MAX_WIDTH_IN`), constrained layout."""
    if not 0 < width <= MAX_WIDTH_IN:
        raise ValueError(f"a figure {width} in wide: the journal widths are {SINGLE_COLUMN_IN} and "
                         f"{DOUBLE_COLUMN_IN} in, at most {MAX_WIDTH_IN} in")
    return plt.figure(figsize=(width, height), layout="constrained")


def subplots(nrows, ncols, width, height, **kw):
    """:func:`figure` with an ``nrows`` x ``ncols`` grid of axes (``kw`` as for ``Figure.subplots``)."""
    fig = figure(width, height)
    return fig, fig.subplots(nrows, ncols, **kw)
DEF_LABEL = {"critical_mode": "top critical-mode particle", "d2min": r"top $D^2_{\min}$ particle"}
UNIT_STRESS = r"[$\varepsilon/d^2$]"
UNIT_ENERGY = r"[$\varepsilon$]"
UNIT_D2 = r"[$d^2$]"
UNIT_OMEGA = r"[$\tau^{-1}$]"
UNIT_TIME = r"[$\tau$]"
UNIT_C = r"[$\tau(1+\tau^2)$]"
LABEL_DGAMMA = r"$\Delta\gamma = \gamma_r - \gamma_p$ [1]"
LABEL_RANK = r"normalised rank $\langle r\rangle$ [1]"

#: high / low controllability: the same colours in every panel (curves and snapshot colour maps)
COLOR_HIGH = "#b2182b"
COLOR_LOW = "#2166ac"
#: snapshot colour maps: high values dark red everywhere; c_i(T) diverging red (high) / blue (low)
CMAP_SEQ = "YlOrRd"
CMAP_C = "RdBu_r"
#: rank curves: one hue per reported horizon (first = the largest), vibrality, r_c(T_opt)
COLOR_T = ["#d95f02", "#1b9e77", "#7570b3", "#e7298a"]
COLOR_VIB = "#222222"
COLOR_TOPT = "#7b3294"
COLOR_DEF = {"critical_mode": "#1f77b4", "d2min": "#2ca02c"}
COLOR_FLAG = "#d62728"


def pl(n, word):
    """``"3 systems"``, ``"1 system"``: a count with its noun."""
    return f"{n} {word}" + ("" if n == 1 else "s")


def num(x, digits=4):
    """A number for a caption or report.md: ``digits`` significant digits, "n/a" when not finite."""
    x = float(x)
    if not np.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}"


def ordinal(r):
    return {1: "1st", 2: "2nd", 3: "3rd"}.get(int(r), f"{int(r)}th")


def wrapped(ax, msg):
    """``msg`` with its lines wrapped to the width of ``ax`` (at :data:`FONT_PT`)."""
    width_in = ax.get_position().width * ax.figure.get_figwidth()
    n = max(16, int(width_in * 72 / (0.6 * FONT_PT)))  # characters that fit the panel
    return "\n".join(textwrap.fill(line, n) for line in str(msg).splitlines())


def no_data(ax, msg=NO_EVENT):
    """A text panel in place of a plot (the message wrapped to the panel's width)."""
    ax.text(0.5, 0.5, wrapped(ax, msg), ha="center", va="center", transform=ax.transAxes, color="0.3")
    ax.set_xticks([])
    ax.set_yticks([])


def letter(ax, text):
    """The panel letter: bold lowercase, :data:`LETTER_PT`, :data:`LETTER_OFFSET_IN` off the top-left corner."""
    dx, dy = LETTER_OFFSET_IN
    tr = ax.transAxes + ScaledTranslation(-dx, dy, ax.figure.dpi_scale_trans)
    ax.text(0.0, 1.0, text.lower(), transform=tr, ha="right", va="bottom", fontsize=LETTER_PT, fontweight="bold")


def save(fig, out_dir, name):
    """``NAME.<format>`` for every format of :func:`formats` (default :data:`FORMATS`: PNG and PDF) at the
    figure's own size and :data:`DPI`, then close it."""
    for ext in _FORMATS.get():
        with atomic(Path(out_dir) / f"{name}.{ext}") as tmp:  # written whole or not at all
            fig.savefig(tmp, dpi=DPI, format=ext)
    plt.close(fig)


def check_formats(names) -> tuple:
    """``names`` as :func:`formats` takes them (lower case, no dot, no repeats); ValueError if one is not a
    format matplotlib writes or "png" is missing."""
    names = tuple(dict.fromkeys(str(n).lower().lstrip(".") for n in names))
    bad = [n for n in names if n not in WRITABLE_FORMATS]
    if bad:
        raise ValueError(f"figure formats {bad}: not formats matplotlib writes (it writes {sorted(WRITABLE_FORMATS)})")
    if "png" not in names:
        raise ValueError(f"figure formats {list(names)}: 'png' is required (report.md shows the PNGs)")
    return names


@contextmanager
def formats(names):
    """Inside the block :func:`save` writes the formats ``names`` (file extensions that matplotlib writes, e.g.
    ``("png", "svg")``); "png" is required, since report.md and ``snakemake --report`` show the PNGs.

    Raises
    ------
    ValueError
        Naming the format matplotlib cannot write, or saying that "png" is missing, before any figure is drawn.
    """
    token = _FORMATS.set(check_formats(names))
    try:
        yield _FORMATS.get()
    finally:
        _FORMATS.reset(token)


def text_figure(out_dir, name, why, empty_csvs, width=SINGLE_COLUMN_IN):
    """A figure that can only say why it has no data (one text panel), with its panels' CSVs written empty.

    ``empty_csvs``: ``[(panel, columns), ...]`` as for :func:`panel_csv`. What the figure would
    show is its caption's.
    """
    fig, ax = subplots(1, 1, width, 1.4)
    letter(ax, "a")
    no_data(ax, why)
    for panel, columns in empty_csvs:
        panel_csv(out_dir, name, panel, [], columns)
    save(fig, out_dir, name)


def panel_csv(out_dir, name, panel, rows, columns):
    """``NAME_<panel>.csv``: exactly the numbers a panel drew."""
    write_csv(out_dir / f"{name}_{panel}.csv", rows, columns)


def sci_x(ax):
    if ax.get_xscale() == "linear":
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3), useMathText=True)


#: a curve of more points than this gets a marker on every len // MARKERS_PER_CURVE-th point only: at the
#: paper's 201 window snapshots, markers on every point fuse into a band that hides the curves under it
MARKERS_PER_CURVE = 12


def band(ax, x, m, e, label, color, ls="-", marker="o", ms=3.5, mfc=None, alpha=0.25, zorder=2, lw=1.3,
         marker_phase=0.0):
    """A mean curve with a +-SEM band (the band is left out where the SEM is NaN). A long curve carries a
    marker every ``len(x) // MARKERS_PER_CURVE`` points, the first at ``marker_phase`` (a fraction of that
    step), so that curves drawn on top of each other keep their markers apart."""
    x, m, e = (np.asarray(v, dtype=float) for v in (x, m, e))
    every = None
    if len(x) > 2 * MARKERS_PER_CURVE:
        step = len(x) // MARKERS_PER_CURVE
        every = (int(round(marker_phase * step)) % step, step)
    ax.plot(x, m, ls=ls, marker=marker, ms=ms, color=color, label=label, lw=lw, markevery=every,
            mfc=color if mfc is None else mfc, zorder=zorder + 0.5)
    lo, hi = m - e, m + e
    if np.isfinite(lo).any():
        ax.fill_between(x, lo, hi, color=color, alpha=alpha, lw=0, where=np.isfinite(lo), zorder=zorder)


def n_label(rows):
    """'n = 3' or 'n = 2..3' over the rows' n_systems."""
    n = [int(r["n_systems"]) for r in rows]
    if not n:
        return ""
    return f"n = {min(n)}" if min(n) == max(n) else f"n = {min(n)}..{max(n)}"


def hist_bins(v, lo=None, hi=None):
    v = np.asarray(v, dtype=float)
    if lo is None:
        lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        lo, hi = lo - 0.5 * abs(lo or 1e-3), hi + 0.5 * abs(hi or 1e-3)
    nb = int(np.clip(np.ceil(np.sqrt(len(v))) + 1, 5, 40))
    return np.linspace(lo, hi, nb + 1)


def log_ticks(vmin, vmax, n=5):
    """At least three ticks for a log colour bar on [vmin, vmax].

    Decades (and 2, 5 times them) when they give three or more ticks inside the range,
    else ``n`` geometrically spaced values.
    """
    vmin, vmax = float(vmin), float(vmax)
    if not (np.isfinite(vmin) and np.isfinite(vmax) and 0 < vmin < vmax):
        return np.array([vmin]) if np.isfinite(vmin) else np.zeros(0)
    for subs in ((1.0,), (1.0, 2.0, 5.0)):
        t = ticker.LogLocator(base=10, subs=subs).tick_values(vmin, vmax)
        t = t[(t >= vmin * (1 - 1e-9)) & (t <= vmax * (1 + 1e-9))]
        if len(t) >= 3:
            return t
    return np.geomspace(vmin, vmax, n)


def colorbar(ax, mappable, label, log=False):
    """A colour bar right of ``ax``, as tall as the drawn axes (equal-aspect ones too); log scales get at least
    three labelled ticks."""
    cb = ax.figure.colorbar(mappable, cax=ax.inset_axes([1.04, 0.0, 0.06, 1.0]), label=label)
    norm = mappable.norm
    if log and isinstance(norm, mcolors.LogNorm) and norm.vmin is not None:
        t = log_ticks(norm.vmin, norm.vmax)
        if len(t) > MAX_COLORBAR_TICKS:  # 1, 2, 5 x decades over a wide range: every other one
            t = t[::2]
        cb.set_ticks(t)
        cb.set_ticklabels([f"{v:.2g}" for v in t])
        cb.ax.yaxis.set_minor_locator(ticker.NullLocator())
    return cb


def outer_labels(axs):
    """In a grid of panels of the same axes (2-D array), x labels on the bottom row and y labels on the first
    column only (tick labels stay on every panel)."""
    axs = np.asarray(axs)
    for ax in axs[:-1].flat:
        ax.set_xlabel("")
    for ax in axs[:, 1:].flat:
        ax.set_ylabel("")


def share_ylim(axes):
    """Give panels of the same metric one y range (the union of their own); text panels are not passed."""
    axes = [ax for ax in axes if ax is not None]
    if len(axes) < 2:
        return
    lo = min(ax.get_ylim()[0] for ax in axes)
    hi = max(ax.get_ylim()[1] for ax in axes)
    for ax in axes:
        ax.set_ylim(lo, hi)


#: :func:`web_copy`'s default scale and palette: a figure's copy in a Markdown page (the results page's
#: ``docs/reproduction/*.png``) at 2/3 of the 300-dpi size, 256 colours (the line art loses nothing visible)
WEB_SCALE, WEB_COLOURS = 2 / 3, 256


def web_copy(src, dst, scale: float = WEB_SCALE, colours: int = WEB_COLOURS):
    """A smaller copy of a figure's PNG for a document kept in git: resized by ``scale`` (Lanczos) and
    quantised to ``colours`` colours (an 8-bit palette PNG, about a third of the bytes). Returns ``dst``."""
    from pathlib import Path

    from PIL import Image

    if not 0 < scale <= 1 or not 2 <= colours <= 256:
        raise ValueError(f"web_copy: scale {scale} must lie in (0, 1] and colours {colours} in [2, 256]")
    with Image.open(src) as im:
        size = (max(1, round(im.width * scale)), max(1, round(im.height * scale)))
        small = im.convert("RGB").resize(size, Image.LANCZOS)
    small.quantize(colors=colours, method=Image.MEDIANCUT).save(dst, optimize=True)
    return Path(dst)
