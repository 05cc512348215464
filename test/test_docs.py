"""The documentation stays true: docs/parameters.md is the generator's output, the README is a front
door of at most 12 KB whose Quick start has exactly its two commands, and every relative link of the README and of
docs/*.md reaches a file (and, for an anchor into a Markdown file, a heading of that slug)."""
import re
from pathlib import Path

import pytest

from upu5dof_ros.parameters_doc import COMMAND, main, parameters_markdown

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
README_LIMIT = 12000                                   # bytes: 12 KB read strictly (the aim is 10 KB)
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]

_FENCE = re.compile(r"^\s*(```|~~~)")
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def prose_lines(text):
    """The lines outside fenced code blocks."""
    out, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            out.append(line)
    return out


def slug(heading):
    """GitHub's anchor of a heading: the rendered text, lower case, without punctuation, spaces as hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).replace("`", "")
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def anchors(text):
    """Every heading's anchor, with GitHub's -1, -2 suffixes for repeated ones."""
    seen, out = {}, set()
    for line in prose_lines(text):
        m = _HEADING.match(line)
        if m:
            base = slug(m.group(2))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(text):
    """The link and image targets of Markdown text, code blocks and code spans left out."""
    out = []
    for line in prose_lines(text):
        out += _LINK.findall(re.sub(r"`[^`]*`", "", line))
    return out


def broken_links(text, where):
    """Relative links of `text` (a file in directory `where`) that do not resolve, with the reason."""
    bad = []
    for target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):           # http(s), mailto: not checked here
            continue
        path, _, anchor = target.partition("#")
        dest = (where / path).resolve() if path else None
        if dest is not None and not dest.exists():
            bad.append(f"{target}: no file {dest.relative_to(ROOT) if ROOT in dest.parents else dest}")
            continue
        if anchor and (dest is None or dest.suffix == ".md"):
            body = text if dest is None else dest.read_text(encoding="utf-8")
            if anchor not in anchors(body):
                bad.append(f"{target}: no heading with the anchor #{anchor}")
    return bad


def quick_start_commands(text):
    """The commands in the first code block of the README's Quick start (comments and blank lines aside, a line
    ending in a backslash continued)."""
    m = re.search(r"^## Quick start\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert m, "README.md has no '## Quick start' section"
    block = re.search(r"^```[^\n]*\n(.*?)^```", m.group(1), re.M | re.S)
    assert block, "the Quick start has no code block"
    joined = re.sub(r"\\\n", " ", block.group(1))
    return [line.strip() for line in joined.splitlines() if line.strip() and not line.strip().startswith("#")]


def test_parameters_page_is_generated():
    expected = parameters_markdown()
    current = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    if current != expected:
        first = next((i for i, (a, b) in enumerate(zip(current.splitlines(), expected.splitlines())) if a != b),
                     min(len(current.splitlines()), len(expected.splitlines())))
        pytest.fail(f"docs/parameters.md is stale (from line {first + 1}): regenerate it with `{COMMAND}`")


def test_parameters_check_command(tmp_path, capsys):
    page = tmp_path / "parameters.md"
    assert main(["--write", str(page)]) == 0 and page.read_text(encoding="utf-8") == parameters_markdown()
    assert main(["--check", str(page)]) == 0
    page.write_text(parameters_markdown().replace("| `geometry.base_side` |", "| `geometry.base_size` |"))
    capsys.readouterr()
    assert main(["--check", str(page)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and COMMAND in err, err


def test_every_parameter_is_in_the_page():
    from upu5dof_ros.config import PARAMETERS
    text = parameters_markdown()
    missing = [p.name for p in PARAMETERS if f"| `{p.name}` |" not in text]
    assert not missing, missing


def test_readme_is_a_front_door():
    size = len(README.read_bytes())
    assert size <= README_LIMIT, f"README.md is {size} bytes, above {README_LIMIT}: move manuals to docs/"


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_relative_links_resolve(page):
    bad = broken_links(page.read_text(encoding="utf-8"), page.parent)
    assert not bad, f"{page.relative_to(ROOT) if ROOT in page.parents else page}: " + "; ".join(bad)


def test_readme_links_every_docs_page():
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in links(README.read_text(encoding="utf-8"))
              if not re.match(r"^[a-z]+:", t)}
    unlinked = [p.name for p in PAGES[1:] if p.resolve() not in linked]
    assert not unlinked, f"README.md does not link docs/{', docs/'.join(unlinked)}"


def test_quick_start_has_exactly_two_commands():
    commands = quick_start_commands(README.read_text(encoding="utf-8"))
    assert len(commands) == 2, commands
    assert "bash scripts/test.sh" in README.read_text(encoding="utf-8")
