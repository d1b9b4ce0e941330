"""What ``snakemake --report`` shows of a run: report.md and league.md as HTML pages, and the figure captions
with the run's values filled in.

Snakemake embeds every output flagged ``report()`` in one HTML file, each with the reStructuredText caption its
rule names. A figure's caption file (``jampy/report/captions/NAME.rst``) has slots that only a finished run can
fill (which seeds, frames, Spearman values): :func:`write_captions` writes each caption with its slots filled
(:func:`jampy.report.figures.caption`, the text report.md shows) to ``report/captions/NAME.rst``, the file rule
report hands Snakemake. The headline numbers live in report.md and league.md (Markdown), which Snakemake does
not render: :func:`markdown_to_html` turns them into HTML pages (the subset of Markdown they use: headings,
paragraphs, lists, pipe tables, inline code, bold, links) that the report embeds.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

#: the folder (under the report's) of the filled captions that rule report hands ``snakemake --report``
CAPTIONS_DIR = "captions"

_LINK = re.compile(r"\[([^\]]*)\]\(([^)\s]*)\)")
_IMAGE = re.compile(r"^!\[[^\]]*\]\([^)]*\)\s*$")
_CODE = re.compile(r"``(.+?)``|`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")

_STYLE = """body { font-family: sans-serif; max-width: 70em; margin: 1em auto; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; }
th { background: #eee; }
code { background: #f4f4f4; padding: 0 0.2em; }"""


def _inline(text: str) -> str:
    """One line of Markdown as HTML: escaped, then inline code, bold and links (the link's text; the files a
    link names are beside the report, not inside the embedded page)."""
    parts, last = [], 0
    for m in _CODE.finditer(text):
        parts.append(_inline_plain(text[last:m.start()]))
        parts.append(f"<code>{html.escape(m[1] if m[1] is not None else m[2])}</code>")
        last = m.end()
    parts.append(_inline_plain(text[last:]))
    return "".join(parts)


def _inline_plain(text: str) -> str:
    text = _LINK.sub(lambda m: m[1], text)
    return _BOLD.sub(lambda m: f"<strong>{m[1]}</strong>", html.escape(text, quote=False))


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _table(rows: list[str]) -> list[str]:
    head, body = _cells(rows[0]), [r for r in rows[1:] if not re.fullmatch(r"[\s|:-]+", r)]
    out = ["<table>", "<tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in _cells(r)) + "</tr>" for r in body]
    return out + ["</table>"]


def markdown_to_html(text: str, title: str) -> str:
    """A Markdown document (the subset report.md and league.md use) as a whole HTML page.

    Headings (``#`` .. ``####``), paragraphs, lists (lines starting with a dash), pipe tables (first row the header), inline code,
    bold and links (their text); image lines are left out (the figures are report items of their own).
    """
    out, para, items, table = [], [], [], []

    def flush():
        if para:
            out.append("<p>" + " ".join(_inline(x) for x in para) + "</p>")
            para.clear()
        if items:
            out.extend(["<ul>", *(f"<li>{_inline(x)}</li>" for x in items), "</ul>"])
            items.clear()
        if table:
            out.extend(_table(table))
            table.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            if not table:
                flush()
            table.append(s)
            continue
        if table:
            flush()
        if not s or _IMAGE.match(s):
            flush()
        elif m := re.match(r"(#{1,4})\s+(.*)", s):
            flush()
            n = len(m[1])
            out.append(f"<h{n}>{_inline(m[2])}</h{n}>")
        elif s.startswith("- "):
            if para:
                flush()
            items.append(s[2:])
        elif items:
            items[-1] += " " + s
        else:
            para.append(s)
    flush()
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
            + "\n".join(out) + "\n</body></html>\n")


def without_section(text: str, heading: str) -> str:
    """``text`` without the Markdown section that starts at the line ``heading`` (to the next heading of the
    same or a higher level)."""
    lines, out, skip = text.splitlines(), [], None
    for line in lines:
        level = len(line) - len(line.lstrip("#")) if line.startswith("#") else 0
        if line.strip() == heading:
            skip = level
            continue
        if skip is not None and level and level <= skip:
            skip = None
        if skip is None:
            out.append(line)
    return "\n".join(out)


def config_table(cfg: dict, heading: str = "## Configuration") -> str:
    """The validated configuration as a Markdown section: one row per key (``section.key``, its value), the
    readable form of the JSON that Snakemake's "Job parameters" of rule report shows."""
    rows = []

    def walk(prefix, val):
        if isinstance(val, dict):
            for k, v in val.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        else:
            text = ", ".join(str(x) for x in val) if isinstance(val, (list, tuple)) else str(val)
            rows.append(f"| `{prefix}` | {text.replace('|', '/')} |")

    walk("", cfg)
    return "\n".join([heading, "", "The validated configuration of this report, every default filled in "
                      "(docs: jampy config-doc):", "", "| key | value |", "| --- | --- |", *rows, ""])


def write_html(md_path, title: str, drop: str | None = None, cfg: dict | None = None) -> Path:
    """Write ``<md_path without .md>.html`` from a Markdown file (its section ``drop`` left out, the configuration
    ``cfg`` appended as a table, :func:`config_table`); returns it."""
    md_path = Path(md_path)
    text = md_path.read_text()
    if drop:
        text = without_section(text, drop)
    if cfg is not None:
        text += "\n\n" + config_table(cfg)
    out = md_path.with_suffix(".html")
    out.write_text(markdown_to_html(text, title))
    return out


def caption_rst(text: str) -> str:
    """A filled caption (Markdown links as report.md shows it) as reStructuredText: links become their text."""
    return _LINK.sub(lambda m: m[1], text).strip() + "\n"


def write_captions(summary, cfg, names, out_dir) -> list[Path]:
    """Write each figure's caption with the run's values filled in to ``out_dir/captions/NAME.rst`` (what
    ``snakemake --report`` shows under the figure); returns the files."""
    from jampy.report import figures as jfig

    d = Path(out_dir) / CAPTIONS_DIR
    d.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names:
        p = d / f"{name}.rst"
        p.write_text(caption_rst(jfig.caption(name, summary, cfg)))
        written.append(p)
    return written
