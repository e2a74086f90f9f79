"""Every link of the README and the docs, and every ``docs/...`` path named in the code, points at a file.

Anchors too: ``docs/design.md#the-robot`` and ``[text](page.md#anchor)`` must name a heading of that page, by
the slug Python-Markdown's ``toc`` gives it (what mkdocs renders). And no page or module cites a section by
number (``§16``): headings move, slugs and decision files say what they point at
(docs/decisions/0036-design-and-decisions-apart.md).
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#([^)\s]*))?\)")
DOC_PATH = re.compile(r"\bdocs/[\w./-]+\.(?:md|png|csv)\b")
DOC_ANCHOR = re.compile(r"\b(docs/[\w./-]+\.md)#([\w-]+)")
HEADING = re.compile(r"^#{1,6} +(.+?) *#*$", re.MULTILINE)
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
SECTION_NUMBER = re.compile(r"§ ?\d")


def slug(heading: str) -> str:
    """The id Python-Markdown's toc extension gives a heading (its default ``slugify``)."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).replace("`", "")
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    return {slug(h) for h in HEADING.findall(text)}


def _pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _sources() -> list[Path]:
    rooms = ("wmr_gym", "tuners", "baselines", "tests", "tools")
    code = [p for room in rooms for p in ROOT.joinpath(room).rglob("*.py")]
    return [*code, *_pages()]


def test_slug_follows_python_markdowns_toc():
    assert slug("The robot's stack") == "the-robots-stack"
    assert slug("The 11-dimensional gain vector") == "the-11-dimensional-gain-vector"
    assert slug("Tuners at equal budget (the default `python -m tuners.compare`)") == (
        "tuners-at-equal-budget-the-default-python-m-tunerscompare"
    )


def test_every_relative_link_of_the_pages_points_at_a_file_and_heading():
    broken = []
    for page in _pages():
        if not page.exists():
            continue
        for target, anchor in LINK.findall(page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            path = (page.parent / target).resolve()
            if not path.exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
            elif anchor and path.suffix == ".md" and anchor not in anchors(path):
                broken.append(f"{page.relative_to(ROOT)} -> {target}#{anchor} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_every_docs_path_named_in_the_code_and_pages_exists():
    missing = set()
    for path in _sources():
        text = path.read_text(encoding="utf-8", errors="replace")
        for name in DOC_PATH.findall(text):
            if not (ROOT / name).exists():
                missing.add(f"{path.relative_to(ROOT)}: {name}")
        for name, anchor in DOC_ANCHOR.findall(text):
            if (ROOT / name).exists() and anchor not in anchors(ROOT / name):
                missing.add(f"{path.relative_to(ROOT)}: {name}#{anchor} (no such heading)")
    assert not missing, "named but missing:\n" + "\n".join(sorted(missing))


def test_no_page_or_module_cites_a_section_by_number():
    cited = [f"{p.relative_to(ROOT)}:{n}" for p in _sources() if p.name != "test_links.py"
             for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
             if SECTION_NUMBER.search(line)]  # fmt: skip
    assert not cited, "cite a heading's slug or a decision file instead:\n" + "\n".join(cited)
