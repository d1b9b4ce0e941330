"""The tracked text says what jampy is and does, never how it was developed.

History lives in git and in CHANGELOG.md. Everything else (code, comments, docstrings, rules, configs,
tests, docs) states what is true of the current tree: no work sessions or turns, no issue numbers, no
"earlier jampy", "before <date>", "now does", "used to", "no longer". Dates of measurements are fine (a
measurement carries its date, machine and command), and so are the physics' own words ("the stress
turns positive", "a minimum that no longer exists past the instability" is written "that vanishes").

Each pattern is narrow enough to leave physics and the test framework's words alone (a pytest
"session" is the test run: ``scope="session"``, "once per session"); a line that must keep a match for
another reason names the pattern in a trailing ``narration: allow`` comment.
"""

from __future__ import annotations

import re
import subprocess

import pytest
from _tiny import ROOT

#: files whose subject is the history itself, and this file, which names the patterns
HISTORY_FILES = {"CHANGELOG.md", "tests/test_narration.py"}
#: what a match may be, on a line that also says so
ALLOW_MARK = "narration: allow"
#: the test framework's sessions (pytest's test run), which are not development narration
PYTEST_SESSION = re.compile(r"scope=\"session\"|per[- ]session|once per session|session'?s? scratch|"
                            r"pytest_session|start_new_session|test session", re.I)

_ORDINAL = (r"(?:first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth|thirteenth|"
            r"fourteenth|fifteenth|sixteenth|seventeenth|eighteenth|nineteenth|twentieth|\d+(?:st|nd|rd|th))")
_DATE = r"20\d\d-\d\d-\d\d"

#: name -> pattern of development narration
PATTERNS = {
    "work session": re.compile(r"\bsessions?\b", re.I),
    "work turn": re.compile(rf"\b(?:this|that|last|next|previous|earlier|later|{_ORDINAL}) turn\b", re.I),
    "issue reference": re.compile(r"\bissues? #?\d+\b|(?<![\w&#/=:-])#\d{1,4}\b(?![\w;:%-])", re.I),
    "earlier jampy": re.compile(r"\b(?:earlier|older|previous|former|new(?:er)?|old) (?:versions? of )?jampy\b|"
                                rf"\bjampy (?:before|since|until|after) {_DATE}", re.I),
    "before/since <date>": re.compile(rf"\b(?:before|since|until|as of|prior to) (?:the )?{_DATE}", re.I),
    "now does": re.compile(r"\bnow (?:does|uses|gives|writes|reads|takes|keeps|runs|"
                           r"checks|counts|computes|returns|lives|supports|includes|accepts|refuses|stores|"
                           r"comes|goes|starts|stops)\b", re.I),
    "used to": re.compile(r"\b(?:it|this|that|which|jampy|we|they|the code|the test|the workflow|[a-z_]+\(\)) "
                          r"used to\b|(?<!\bis )(?<!\bare )(?<!\bbe )(?<!\bwas )(?<!\bwere )(?<!\bbeen )\bused to (?:be|have|do|take|write|read|run|give|use|count|call|keep|"
                          r"compute|return|fail|pass)\b", re.I),
    "no longer": re.compile(r"\bno longer\b", re.I),
    "was changed": re.compile(r"\b(?:was|were|has been|have been|had been) (?:changed|renamed|moved|removed|"
                              r"replaced|rewritten|dropped|reverted|refactored|introduced|fixed)\b", re.I),
    "previously": re.compile(r"\b(?:previously|formerly|until now|from now on|so far this)\b", re.I),
    "helper": re.compile(r"\((?:helper|agent) [A-Z]\)|\bthe lead\b|\bhelper [A-Z]\b"),
}


def _tracked_text_files():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in out.decode().split("\0"):
        path = ROOT / name
        if not name or name in HISTORY_FILES or not path.is_file() or path.stat().st_size > 2_000_000:
            continue
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary (netCDF, PNG, archives)
        try:
            yield name, data.decode("utf-8")
        except UnicodeDecodeError:
            continue


def narration(text: str) -> list[tuple[int, str, str]]:
    """``(line number, pattern name, matched text)`` of every narration in ``text``."""
    found = []
    for k, line in enumerate(text.splitlines(), 1):
        if ALLOW_MARK in line:
            continue
        for name, pat in PATTERNS.items():
            for m in pat.finditer(line):
                if name == "work session" and PYTEST_SESSION.search(line):
                    continue
                found.append((k, name, m.group(0)))
    return found


def test_the_patterns_catch_narration_and_leave_physics():
    narrated = ["systems are added session by session", "the sixteenth session's comparison",
                "since the thirteenth campaign session", "in the previous turn", "(issue 42)", "see #45",
                "a league file of an earlier jampy", "a jampy before 2026-12-21", "records analysed before 2026-12-24",
                "the flow now does the test", "jampy now writes it", "it used to fail", "this is no longer needed",
                "the key was renamed", "previously the default", "(helper B)"]
    for text in narrated:
        assert narration(text), f"not caught: {text!r}"
    plain = ["the shear stress turns positive", "@pytest.fixture(scope=\"session\")", "run once per session",
             "color: #1f77b4", "measured 2026-12-14, 20:13 UTC", "is used to compute the ranks",
             "# 1. the first step", "f\"{x:#x}\"", "seed 1 (frame 822)", "the turning point",
             "a frame that is past the instability", "now = time.time() if now is None else now",
             "the strain where it first turns >= 0", "the ranks are used to compute T_opt", "p = subprocess.Popen(cmd, start_new_session=True)"]
    for text in plain:
        assert not narration(text), f"caught physics or code: {text!r} -> {narration(text)}"




def _hits(select) -> list[str]:
    return [f"{name}:{k}: {what} ({pattern})" for name, text in _tracked_text_files() if select(name)
            for k, pattern, what in narration(text)]


def test_no_development_narration_in_the_tree():
    """Every tracked text file except CHANGELOG.md; the failure names file:line and what matched."""
    hits = _hits(lambda name: True)
    assert not hits, f"{len(hits)} lines narrate development:\n" + "\n".join(hits[:200])
