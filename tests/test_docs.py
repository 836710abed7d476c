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


def test_the_claims_figures_are_one_source():
    """The README and docs/reproduction.md show every claim figure as docs/claims.json has it,
    and between them they show every figure there (bench/claims.py measures and writes them)."""
    import json

    claims = json.loads((ROOT / "docs" / "claims.json").read_text())
    shown = {}
    for page in (ROOT / "README.md", ROOT / "docs" / "reproduction.md"):
        for key, text in re.findall(r"<!-- claim:([\w-]+) -->(.*?)<!-- /claim -->", page.read_text(), re.S):
            assert key in claims, f"{page.name}: unknown claim {key}"
            assert text == claims[key]["text"], f"{page.name}: {key} shows {text!r}, measured {claims[key]['text']!r}"
            shown.setdefault(key, set()).add(page.name)
    assert set(shown) == set(claims)
    assert all(pages == {"README.md", "reproduction.md"} for pages in shown.values()), shown
