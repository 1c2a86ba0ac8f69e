"""Docs that live in the repository: every docstring pointer into docs/decisions.md names an
entry that exists, and nothing in the package points outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [p for d in ("bctoolkit", "bench", "configs", "examples", "docs")
           for p in sorted((ROOT / d).rglob("*")) if p.suffix in {".py", ".yaml", ".md"}]


def decision_titles() -> set[str]:
    text = (ROOT / "docs" / "decisions.md").read_text()
    return {m.group(1).strip() for m in re.finditer(r"(?m)^### (.+)$", text)}


def decision_references() -> list[tuple[str, str]]:
    """(file, title) for every ``docs/decisions.md, 'Title'`` in the sources (lines joined)."""
    refs = []
    for path in SOURCES:
        text = re.sub(r"\s*\n\s*(#\s*)?", " ", path.read_text())
        text = re.sub(r"\"\s+\"", "", text)  # implicit string concatenation across lines
        for m in re.finditer(r"decisions\.md[,:]? ['\"‘“]([^'\"’”]+)['\"’”]", text):
            refs.append((str(path.relative_to(ROOT)), m.group(1).strip()))
    return refs


def test_decision_references_name_existing_entries():
    titles = decision_titles()
    refs = decision_references()
    assert len(refs) >= 10  # the parser finds the pointers
    missing = [f"{f}: {t!r}" for f, t in refs if t not in titles]
    assert not missing, "no such entry in docs/decisions.md:\n" + "\n".join(missing)


def test_decision_entries_have_what_evidence_and_date():
    text = (ROOT / "docs" / "decisions.md").read_text()
    for entry in re.split(r"(?m)^(?=### )", text)[1:]:
        title = entry.splitlines()[0]
        for field in ("**What:**", "**Evidence:**", "**Date:**"):
            assert field in entry, f"{title}: missing {field}"


def test_nothing_points_outside_the_repository():
    # the names are assembled so that this file does not itself contain them
    names = [r"\.\./" + "shared", "DESIGN" + r"\.md", "FIELD" + "-NOTES", r"\bissue \d+"]
    bad = re.compile("|".join(names), re.IGNORECASE)
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in SOURCES + [ROOT / "README.md"]
            for i, line in enumerate(p.read_text().splitlines(), 1) if bad.search(line)]
    assert not hits, "references outside the repository:\n" + "\n".join(hits)
