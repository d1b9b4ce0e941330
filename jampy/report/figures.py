"""Figures 1-4 and S1-S12 of the paper (method.md section 7) from the ensemble summary: the public entry.

:data:`REGISTRY` is the one list of the figures: per figure its name, its
report.md heading, its builder, the values of its caption and its section of
report.md. Its caption is one file, ``jampy/report/captions/NAME.rst``, that
report.md (:func:`caption`, through :mod:`jampy.report.markdown`) and
``snakemake --report`` (the ``caption=`` of rule report in rules/analysis.smk)
both read: plain text with slots ``{{ name | default("text") }}``, which
report.md fills with the run's values and Snakemake's Jinja2 rendering leaves
at their default text (CONTRIBUTING.md, "Adding a figure").

:func:`make_all` writes, under ``out_dir``, ``NAME.png`` and ``NAME.pdf`` (its ``formats``) for
every figure of :data:`REGISTRY` (always all of them; :func:`paper` are the
paper's, the every-event figure comes after them), and one tidy CSV per
plotted panel, ``NAME_<panel>.csv`` (``<panel>`` = the panel letter printed in
the figure plus a short slug), holding exactly the numbers drawn. The rank
curves (figures 3, 4, S4-S11) are written as the subset of ``ranks.csv`` /
``t_opt.csv`` rows they plot, in the same columns and number format, so a
figure CSV can be compared line by line with the ensemble tables. Stale
``NAME_*.csv`` of an earlier run are removed before a figure is drawn.

The figures, one module each under :mod:`jampy.report.figs` (panels are
``panel_<name>(ax, data, ...)`` functions on plain, already extracted data):

- fig1: one system through its event (series, a zoom on the event, snapshots of
  the best and worst Spearman systems; one row of snapshots when they are the
  same system); fig2: alpha(omega, T), density of states, pooled mean
  |e_omega|^2 of the extreme-controllability particles (100 omega bins),
  snapshots; fig3: <r_c(T)> at T = 50 and 10 and <r_v> by both definitions;
  fig4: <r_c(T_opt)> and <r_v>, and <T_opt> per definition with the search
  range 1..T_max and its limits flagged.
- Supplementary, numbered after method.md's list (initial shear-stress
  distribution; <D2min> vs dPE; Spearman distribution; the 2nd..5th
  rearrangers for figures 3 and 4). Our numbering follows method.md's list;
  the paper's own SI was not available to check.
  S1 stress-strain curves of every system with its events and the initial
  shear-stress distribution; S2 <D2min> versus |dPE|; S3 Spearman distribution
  of the selected events against all events; S4-S7 figure 3 for rearranger 2,
  3, 4, 5; S8-S11 figure 4 for rearranger 2..5; S12 figure 2 (c, d) as
  per-system means +- SEM. A rearranger beyond ``analysis.n_rearrangers``
  gives its figure a text panel saying so.

Choices (documented here and in report.md):

- *Shown system* (figures 1 and 2): the analysed system with the highest
  Spearman correlation between critical-mode participation and D2min (ties
  and NaN: the first in seed order); figure 1's "worst" snapshots are the
  analysed system with the lowest.
- *Snapshots*: positions of shear.nc at the event frame t, wrapped into the
  sheared (Lees-Edwards) cell spanned by a = (lx, 0), b = (xy, ly), with the
  periodic images of the disks cut by the cell edges; disks at their true
  diameter. Rattlers at the event are drawn grey (no value). The top
  ``n_rearrangers`` particles of the definition matching the colouring are
  ringed black and white (visible on dark and light disks). High values are
  dark red in every colour map, and high / low controllability are red / blue
  in every panel; log colour bars carry at least three ticks.
- *Translations*: the two eigenvalues of smallest ``|omega^2|`` of a spectrum
  are the trivial translations and are left out of figure 2's density of
  states and participation spectra. Other negative ``omega^2`` are counted
  and reported on the panel (omega = NaN); in figure 1 frames with a negative
  eigenvalue among the lowest ones are marked by red triangles.
- *Omega binning* (figures 2, S12): 100 linear bins from 0 to the largest
  omega of all analysed spectra. Figure 2 pools the modes of all systems per
  bin (the paper's average); S12 averages per system first, then mean and SEM
  over the systems with modes in the bin.
- *T_opt limits* (figures 4, S8-S11): a dgamma is flagged where <T_opt> is 1
  or T_max, or at least half of the systems' T_opt are (jampy.report.figs.fig4).
- ``<D2min>(t, t+1)`` is plotted at ``gamma_t``.
- Layout (:mod:`jampy.report.figs.style`): every figure at a journal width, 3.4 in (one column:
  figure S2) or 7 in (two columns: the multi-panel figures), in one matplotlib style with no text
  below 7 pt, bold lowercase panel letters in the same place, no figure titles: what a figure shows,
  for how many systems and at which frame is its caption's (report.md; the caption files for
  ``snakemake --report``), axes carry at most a short label telling panels apart.
- Units: reduced Lennard-Jones-like units of the simulation, small diameter
  ``d``, energy ``eps``, mass ``m``, time ``tau = sqrt(m d^2 / eps)``.

Missing data (no system with a selected event, no shear.nc for a snapshot,
a single rearranger, ...) give the panel a text saying so, never an error.
A figure whose builder still raises (a bug) is replaced by a placeholder with
the error text, the traceback goes to stderr and the failure is listed in
``figure_errors.txt`` (which report.md shows); ``strict=True`` re-raises.
"""

from __future__ import annotations

import re
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from jampy.io.paths import write_text
from jampy.report.figs import every_event, fig1, fig2, fig3, fig4, figS1, figS2, figS3, style
from jampy.report.figs.select import best_worst, fig2_T, t_report

NO_EVENT = style.NO_EVENT
ERRORS_FILE = "figure_errors.txt"
#: the caption files, NAME.rst: report.md and ``snakemake --report`` read the same text
CAPTIONS = Path(__file__).parent / "captions"
#: a slot of a caption file, ``{{ name | default("text") }}`` (Jinja2 syntax, which Snakemake renders)
SLOT = re.compile(r'\{\{\s*(\w+)\s*\|\s*default\("([^"]*)"\)\s*\}\}')


#: section -> its heading in report.md and its category in ``snakemake --report``
SECTIONS = {"paper": "Figures", "beyond": "Beyond the paper"}


@dataclass(frozen=True)
class Figure:
    """One figure of the report.

    Attributes
    ----------
    name : str
        File stem: ``NAME.png``, ``NAME.pdf``, ``NAME_<panel>.csv``, the caption ``captions/NAME.rst``.
    title : str
        Its heading in report.md.
    build : callable
        ``build(summary, cfg, shear_paths, out_dir, cache)`` draws it and writes its panel CSVs.
    caption_values : callable
        ``caption_values(summary, cfg)`` -> the values of its caption's slots (name -> text) in report.md.
    section : str
        A key of :data:`SECTIONS`: ``"paper"`` (report.md's "Figures") or ``"beyond"`` ("Beyond the paper").
    """

    name: str
    title: str
    build: Callable
    caption_values: Callable
    section: str = "paper"

    def __post_init__(self):
        if self.section not in SECTIONS:
            raise ValueError(f"figure {self.name}: section must be one of {', '.join(SECTIONS)}, not {self.section!r}")

    @property
    def caption_file(self) -> Path:
        return CAPTIONS / f"{self.name}.rst"

    @property
    def report_labels(self) -> dict | None:
        """Its labels in ``snakemake --report`` (rule report): a figure of the paper its number, two digits (the
        report sorts by the first label, so S2 comes before S10), and its heading; none beyond the paper."""
        if self.section != "paper":
            return None
        return {"no.": f"{paper().index(self.name) + 1:02d}", "figure": self.title}


REGISTRY = (
    Figure("fig1", "Figure 1: one system through its event", fig1.build, fig1.caption_values),
    Figure("fig2", "Figure 2: controllability and modes", fig2.build, fig2.caption_values),
    Figure("fig3", "Figure 3: predictive power at fixed horizons", *fig3.figure("fig3", 1)),
    Figure("fig4", "Figure 4: optimal horizon", *fig4.figure("fig4", 1)),
    Figure("figS1", "Figure S1: stress-strain curves and initial shear stress", figS1.build, figS1.caption_values),
    Figure("figS2", "Figure S2: <D2min> versus dPE", figS2.build, figS2.caption_values),
    Figure("figS3", "Figure S3: Spearman correlation, selected and all events", figS3.build, figS3.caption_values),
    *(Figure(f"figS{2 + r}", f"Figure S{2 + r}: figure 3 for rearranger {r}", *fig3.figure(f"figS{2 + r}", r))
      for r in range(2, 6)),
    *(Figure(f"figS{6 + r}", f"Figure S{6 + r}: figure 4 for rearranger {r}", *fig4.figure(f"figS{6 + r}", r))
      for r in range(2, 6)),
    Figure("figS12", "Figure S12: figure 2 (c, d) as per-system mean ± SEM", fig2.build_s12, fig2.caption_values_s12),
    Figure("every_event", "Every event", every_event.build, every_event.caption_values, section="beyond"),
)

__all__ = ["ERRORS_FILE", "NO_EVENT", "REGISTRY", "SECTIONS", "Figure", "best_worst", "by_name", "caption", "fig2_T",
           "make_all", "paper", "render_caption", "t_report"]


# by_name and paper read REGISTRY when called, never at import, so that every consumer (make_all, report.md, the
# rule report, the docs) sees one registry, also one a test extends.


def by_name(name: str) -> Figure:
    """The :data:`REGISTRY` entry called ``name``."""
    return {f.name: f for f in REGISTRY}[name]


def paper() -> list[str]:
    """The names of the paper's figures (section ``"paper"``), in report order."""
    return [f.name for f in REGISTRY if f.section == "paper"]


def render_caption(text: str, values: dict | None = None) -> str:
    """Fill the slots ``{{ name | default("text") }}`` of a caption with ``values[name]``, else their default text.

    The defaults are what ``snakemake --report`` shows (its Jinja2 rendering of the same file).
    """
    values = values or {}
    return SLOT.sub(lambda m: str(values[m[1]]) if m[1] in values else m[2], text)


def caption(name: str, summary=None, cfg=None) -> str:
    """Figure ``name``'s caption: its caption file with the slots filled for ``summary`` and ``cfg`` (validated),
    or with their defaults (what the Snakemake report says) when ``summary`` is None."""
    fig = by_name(name)
    values = fig.caption_values(summary, cfg) if summary is not None else None
    return render_caption(fig.caption_file.read_text().strip(), values)


@style.styled
def _placeholder(out_dir, name, msg):
    fig, ax = style.subplots(1, 1, style.SINGLE_COLUMN_IN, 2.0)
    style.no_data(ax, f"{name} could not be drawn:\n{msg}")
    style.save(fig, out_dir, name)


def make_all(summary, cfg, shear_paths, out_dir, strict: bool = False, formats=style.FORMATS) -> list[str]:
    """Draw every figure of :data:`REGISTRY` into ``out_dir`` (PNG and PDF by default, per-panel CSVs).

    Parameters
    ----------
    summary : dict
        :func:`jampy.pipeline.ensemble.summarise` output ("systems", "stats", "ranks", "t_opt").
    cfg : dict
        Validated configuration (``analysis`` section used).
    shear_paths : dict[int, path]
        seed -> shear.nc, for the snapshot panels (missing seeds give a text panel).
    out_dir : path
    strict : bool
        Re-raise a failing figure builder instead of drawing a placeholder.
    formats : sequence of str
        File formats of every figure (:func:`jampy.report.figs.style.formats`; "png" required).

    Returns
    -------
    list of str
        The figure names written (always all of :data:`REGISTRY`, in its order).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    shear_paths = {int(k): v for k, v in (shear_paths or {}).items()}
    errors = []
    cache = {}
    with style.formats(formats) as style_formats, style.rc():  # every builder applies rc too (style.styled)
        for fig in REGISTRY:
            name = fig.name
            for old in out_dir.glob(f"{name}_*.csv"):  # panels of an earlier layout must not linger
                old.unlink()
            for old in out_dir.glob(f"{name}.*"):  # nor formats this report does not write
                if old.suffix[1:] in style.WRITABLE_FORMATS and old.suffix[1:] not in style_formats:
                    old.unlink()
            try:
                fig.build(summary, cfg, shear_paths, out_dir, cache)
            except Exception as exc:  # a bug: keep the other figures and the report
                plt.close("all")
                if strict:
                    raise
                print(f"jampy.report.figures: {name} failed:\n{traceback.format_exc()}", file=sys.stderr, flush=True)
                errors.append(f"{name}: {type(exc).__name__}: {exc}")
                _placeholder(out_dir, name, f"{type(exc).__name__}: {exc}")
    err = out_dir / ERRORS_FILE
    if errors:
        write_text(err, "\n".join(errors) + "\n")
    elif err.exists():
        err.unlink()
    return [f.name for f in REGISTRY]
