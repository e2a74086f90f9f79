"""The decision records keep their form: one decision a file, numbered, with its status, date, context, decision
and consequences, each listed in the index and in the site's navigation
(docs/decisions/0036-design-and-decisions-apart.md)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs" / "decisions"
RECORDS = sorted(FOLDER.glob("[0-9][0-9][0-9][0-9]-*.md"))


def test_the_records_are_numbered_one_to_n_without_gaps():
    numbers = [int(p.name[:4]) for p in RECORDS]
    assert numbers == list(range(1, len(RECORDS) + 1)), numbers


def test_each_record_has_its_title_status_date_context_decision_and_consequences():
    bad = []
    for path in RECORDS:
        text = path.read_text(encoding="utf-8")
        title = text.splitlines()[0]
        if not title.startswith(f"# {int(path.name[:4])}. "):
            bad.append(f"{path.name}: title {title!r}")
        if not re.search(r"^- Status: (accepted|superseded by \[\d{4}\]\(.+\.md\))$", text, re.MULTILINE):
            bad.append(f"{path.name}: no status")
        if not re.search(r"^- Date: 20\d\d-\d\d-\d\d", text, re.MULTILINE):
            bad.append(f"{path.name}: no date")
        headings = re.findall(r"^## (.+)$", text, re.MULTILINE)
        if headings != ["Context", "Decision", "Consequences"]:
            bad.append(f"{path.name}: sections {headings}")
    assert not bad, "\n".join(bad)


def test_each_record_is_in_the_index_and_in_the_sites_navigation():
    index = (FOLDER / "README.md").read_text(encoding="utf-8")
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    missing = [p.name for p in RECORDS if f"]({p.name})" not in index or f"decisions/{p.name}" not in nav]
    assert not missing, missing
