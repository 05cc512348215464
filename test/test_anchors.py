"""Cross-references stay true: every section of a Markdown page that code, scripts, parameter files or the manuals
cite (`README "Simulator"`, `docs/nodes.md "Stop and following error"`, `[page](x.md) "Section"`, `docs/x.md#anchor`)
is a heading of that page, every docs/*.md and benchmarks/ path they name exists, and no "issue N" points to a
tracker that is not in the repository. (test_docs.py checks the Markdown links of README.md and docs/*.md.)

A cited section matches a heading by its GitHub anchor (lower case, punctuation dropped, spaces as hyphens), with or
without the heading's trailing qualifier: "Calibration" is the heading "Calibration (2026-12-23, quiet machine)"."""
import re
from functools import lru_cache
from pathlib import Path

from test_docs import anchors, prose_lines, slug

ROOT = Path(__file__).resolve().parent.parent
#: Where cross-references are written: the package, its tests, benchmarks, scripts, launch and parameter files, the
#: manuals. docs/report/ is a generated report (its own links are checked by nothing here).
TREES = ["upu5dof_ros", "test", "benchmarks", "scripts", "launch", "msg_config", "docs", ".ci"]
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".sh", ".txt", ".cfg", ".toml", ".xml", ""}
SKIP = {"docs/report", "test/__pycache__"}

#: A page cited by name, then a quoted section: README "X", README's "X", README: "X", docs/x.md "X", x.md's "X".
_CITED = re.compile(r"(?<![\w/.-])(?P<page>(?:[\w.-]*/)*(?:README(?:\.md)?|[\w-]+\.md))"
                    r"(?:'s)?:?\s+\"(?P<sec>[^\"]{2,90})\"")
#: A Markdown link to a page, then a quoted section: [text](../x.md) "X".
_LINKED = re.compile(r"\]\((?P<page>[^)#\s]+\.md)\)\s+\"(?P<sec>[^\"]{2,90})\"")
#: A page with an anchor: docs/x.md#anchor, README.md#anchor, ../benchmarks/README.md#anchor.
_ANCHOR = re.compile(r"(?<![\w/.-])(?P<page>(?:[\w.-]*/)*[\w-]+\.md)#(?P<anchor>[\w-]+)")
#: A docs/ Markdown page or a benchmarks/ file named by path.
_PATH = re.compile(r"(?<![\w./-])(?P<path>(?:docs/[\w./-]+\.md|benchmarks/[\w./-]*\w))")
#: A reference to an issue tracker that is not in the repository.
_ISSUE = re.compile(r"\bissues? #?\d+", re.I)


def source_files():
    out = [ROOT / "README.md", ROOT / "setup.py"]
    for tree in TREES:
        for p in sorted((ROOT / tree).rglob("*")):
            rel = p.relative_to(ROOT).as_posix()
            if p.is_file() and p.suffix in SUFFIXES and not any(rel.startswith(s) for s in SKIP) \
                    and "__pycache__" not in p.parts:
                out.append(p)
    return [p for p in out if p.exists()]


FILES = [p for p in source_files() if p != Path(__file__).resolve()]      # this file's examples are not references


_BREAK = re.compile(r"[ \t]*\n[ \t]*(?:#:?[ \t]*)?")


def joined(text: str):
    """The text with line breaks (and the comment marks that continue a comment) as single spaces, so that a
    quoted section broken over two lines reads as one; and the line number of each of its characters."""
    parts, lines, line, last = [], [], 1, 0
    for m in _BREAK.finditer(text):
        parts += [text[last:m.start()], " "]
        lines += [line] * (m.start() - last + 1)
        line, last = line + 1, m.end()
    parts.append(text[last:])
    lines += [line] * (len(text) - last)
    return "".join(parts), lines


def page_path(page: str, where: Path) -> Path:
    """The file a cited page means: bare README is the repository's front page; a path is tried relative to the
    citing file, then to the repository root."""
    if page == "README":
        return ROOT / "README.md"
    for base in (where.parent, ROOT, ROOT / "docs"):          # docs/: the text of a generated page (parameters_doc)
        if (base / page).is_file():
            return (base / page).resolve()
    return ROOT / page


@lru_cache(maxsize=None)
def heading_names(page: Path) -> frozenset:
    """The anchors of a page's headings, and of each heading without its trailing qualifier ("Name (...)",
    "Name: ...")."""
    out = set(anchors(page.read_text(encoding="utf-8")))
    for line in prose_lines(page.read_text(encoding="utf-8")):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            out |= {slug(re.split(r" \(|: ", m.group(1), maxsplit=1)[0])}
    return frozenset(out)


@lru_cache(maxsize=None)
def page_anchors(page: Path) -> frozenset:
    return frozenset(anchors(page.read_text(encoding="utf-8")))


def citations(path: Path):
    """(page, cited section or None, anchor or None, line) of every section and anchor `path` cites."""
    flat, line = joined(path.read_text(encoding="utf-8", errors="replace"))
    for rx in (_CITED, _LINKED):
        for m in rx.finditer(flat):
            yield m.group("page"), m.group("sec"), None, line[m.start()]
    for m in _ANCHOR.finditer(flat):
        yield m.group("page"), None, m.group("anchor"), line[m.start()]


def rel(p: Path) -> str:
    return p.relative_to(ROOT).as_posix() if ROOT in p.parents else str(p)


def broken_citations(path: Path) -> list:
    bad = []
    for page, section, anchor, line in citations(path):
        target = page_path(page, path)
        if not target.is_file():
            bad.append(f"{rel(path)}:{line}: {page} does not exist")
        elif section is not None and slug(section) not in heading_names(target):
            bad.append(f'{rel(path)}:{line}: {page} has no heading "{section}"')
        elif anchor is not None and anchor not in page_anchors(target):
            bad.append(f"{rel(path)}:{line}: {page} has no heading with the anchor #{anchor}")
    return bad


def test_every_cited_section_is_a_heading():
    bad = [b for p in FILES for b in broken_citations(p)]
    assert not bad, "\n".join(bad)


#: Folders the benchmarks write (not in a fresh clone).
WRITTEN = ("benchmarks/results",)


def test_every_named_docs_page_and_benchmarks_file_exists():
    missing = []
    for path in FILES:
        for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            missing += [f"{rel(path)}:{n}: {m.group('path').rstrip('.')}" for m in _PATH.finditer(line)
                        if not (ROOT / m.group("path").rstrip(".")).exists()
                        and not m.group("path").rstrip(".").startswith(WRITTEN)]
    assert not missing, "no such file:\n" + "\n".join(missing)


def issue_references(trees=("upu5dof_ros", "docs")):
    out = []
    for p in FILES:
        if p.relative_to(ROOT).parts[0] in trees:
            for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                if _ISSUE.search(line):
                    out.append(f"{rel(p)}:{n}")
    return out


def test_no_issue_numbers_in_the_package_and_the_manuals():
    """'issue 19' means nothing to a reader of the repository: the feature is named instead."""
    found = issue_references()
    assert not found, "an issue number instead of what is meant: " + ", ".join(found)


def test_the_checks_find_what_they_look_for(tmp_path):
    """Each pattern finds its form (a quoted section across a line break and a comment mark, a link then a quote,
    an anchor, a path) and the heading rules hold: a slug, with or without a trailing qualifier."""
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n## The limits\n\n## Calibration (2026-12-23, quiet)\n\n```\n## not a heading\n```\n")
    src = tmp_path / "x.py"
    src.write_text('# see page.md "The\n# limits", page.md\'s "Calibration", [p](page.md) "Nope",\n'
                   '"""page.md#the-limits and page.md#not-a-heading; README "Quick start"; docs/none.md."""\n')
    found = sorted((s or a, n) for _, s, a, n in citations(src))
    assert found == [("Calibration", 2), ("Nope", 2), ("Quick start", 3), ("The limits", 1), ("not-a-heading", 3),
                     ("the-limits", 3)], found
    names = heading_names(page)
    assert {"the-limits", "calibration", "calibration-2026-12-23-quiet"} <= names and "not-a-heading" not in names
    assert slug("Driving ros2_control controllers") == "driving-ros2_control-controllers"
    assert [m.group("path") for m in _PATH.finditer("see docs/none.md. and benchmarks/README.md, x/docs/a.md")] \
        == ["docs/none.md", "benchmarks/README.md"]
    assert _ISSUE.search("(issues 28 and 30)") and _ISSUE.search("Issue 19's") and not _ISSUE.search("tissue 3")
