"""jampy.report.html: report.md and league.md as HTML pages of `snakemake --report`, captions filled in."""

from jampy.report import html as jhtml

MD = """# Title `x`

## Ensemble

- Systems: **3** (seeds 1, 2);
  continued
- second <item>

Some text with [a link](a.csv) and ``code``.

| seed | value |
| --- | --- |
| 1 | 0.5 ± 0.1 |
| 2 | a | b |

![fig1](fig1.png)

## Figures

### Figure 1

dropped text

## Beyond the paper

kept
"""


def test_markdown_to_html_subset():
    page = jhtml.markdown_to_html(MD, "t")
    assert "<h1>Title <code>x</code></h1>" in page and "<h2>Ensemble</h2>" in page
    assert "<li>Systems: <strong>3</strong> (seeds 1, 2); continued</li>" in page
    assert "<li>second &lt;item&gt;</li>" in page
    assert "<p>Some text with a link and <code>code</code>.</p>" in page
    assert "<tr><th>seed</th><th>value</th></tr>" in page and "<tr><td>1</td><td>0.5 ± 0.1</td></tr>" in page
    assert "---" not in page and "fig1.png" not in page  # the separator row and the image line are left out


def test_without_section_drops_to_the_next_heading_of_its_level():
    text = jhtml.without_section(MD, "## Figures")
    assert "dropped text" not in text and "### Figure 1" not in text
    assert "## Beyond the paper" in text and "kept" in text and "## Ensemble" in text


def test_config_table_has_every_leaf():
    md = jhtml.config_table({"run_name": "tiny", "system": {"diameters": [1.0, 1.4], "n": 48}})
    assert "| `run_name` | tiny |" in md and "| `system.diameters` | 1.0, 1.4 |" in md and "| `system.n` | 48 |" in md


def test_caption_rst_keeps_link_text():
    assert jhtml.caption_rst("Numbers: [ranks.csv](ranks.csv) (n).") == "Numbers: ranks.csv (n).\n"
