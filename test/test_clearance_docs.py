"""docs/clearance.md tells the clearance model's truth: its table of left-out pairs is core.clearance.PAIR_RULES,
the pair counts it states are the checked pairs', and every body parameter it names exists in the one table."""
import re
from pathlib import Path

import pytest

from upu5dof_ros.config import SPEC_BY_NAME
from upu5dof_ros.core.clearance import BODY_NAMES, PAIR_RULES, checked_pairs

pytestmark = pytest.mark.core
PAGE = (Path(__file__).resolve().parent.parent / "docs" / "clearance.md").read_text(encoding="utf-8")


def left_out_rows():
    """{(body, body): reason} of the page's left-out table, rN expanded to r1, r2, r3."""
    section = PAGE.split("## The pairs", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for a, b, why in re.findall(r"^\| `([\w]+)` - `([\w]+)`[^|]*\| (.+?) \|$", section, re.M):
        for n in ("1", "2", "3") if "N" in a + b else ("",):
            rows[frozenset((a.replace("N", n), b.replace("N", n)))] = why
    return rows


def test_the_left_out_table_is_pair_rules():
    rows = left_out_rows()
    assert rows == {frozenset((a, b)): why for a, b, why in PAIR_RULES}


def test_the_stated_pair_counts_are_the_checked_pairs():
    m = re.search(r"That leaves (\d+) pairs without a part.*?and (\d+) more with a part", PAGE, re.S)
    assert m, "the page states no pair count"
    without, extra = int(m.group(1)), int(m.group(2))
    assert len(checked_pairs(False)) == without
    assert len(checked_pairs(True)) == without + extra
    # and by hand from the rule "every pair not joined by a joint": 11 bodies, 55 pairs, 15 left out
    assert len(BODY_NAMES) * (len(BODY_NAMES) - 1) // 2 - len(PAIR_RULES) == without + extra


def test_every_parameter_the_page_names_exists():
    named = set(re.findall(r"`((?:bodies|tool|workpiece|limits|servo)\.[a-z_]+)`", PAGE))
    assert named, "the page names no parameter"
    missing = sorted(n for n in named if n not in SPEC_BY_NAME and not n.endswith("_"))
    assert missing == []
