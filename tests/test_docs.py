"""The README and docs/ stand on their own in a clone: generated pages are current, links lead
to files that exist, nothing points outside the repository."""

import re
from pathlib import Path

from flexrobot.fmus.reference import markdown

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_the_fmu_reference_is_generated_from_the_declarations():
    assert (ROOT / "docs" / "fmus.md").read_text() == markdown(), \
        "docs/fmus.md is stale: python -m flexrobot.fmus.reference > docs/fmus.md"


def test_links_lead_to_files_in_the_repository():
    missing = []
    for page in PAGES:
        text = page.read_text()
        assert "../shared" not in text, page
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)} -> {target}")
    assert missing == []
