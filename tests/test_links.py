"""Every link of the README and the docs, and every ``docs/...`` path named in the code, points at a file."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
DOC_PATH = re.compile(r"\bdocs/[\w./-]+\.(?:md|png|csv)\b")


def _pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_every_relative_link_of_the_pages_points_at_a_file():
    broken = []
    for page in _pages():
        if not page.exists():
            continue
        for target in LINK.findall(page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            if not (page.parent / target).resolve().exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_every_docs_path_named_in_the_code_and_pages_exists():
    sources = [*ROOT.joinpath("wmr_gym").rglob("*.py"), *ROOT.joinpath("tuners").rglob("*.py"),
               *ROOT.joinpath("baselines").rglob("*.py"), *ROOT.joinpath("tests").rglob("*.py"),
               *ROOT.joinpath("tools").rglob("*.py"), *_pages()]  # fmt: skip
    missing = set()
    for path in sources:
        for name in DOC_PATH.findall(path.read_text(encoding="utf-8", errors="replace")):
            if not (ROOT / name).exists():
                missing.add(f"{path.relative_to(ROOT)}: {name}")
    assert not missing, "named but missing:\n" + "\n".join(sorted(missing))
