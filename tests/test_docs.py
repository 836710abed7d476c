"""The README and docs/ stand on their own in a clone: generated pages are current, links lead
to files that exist, every file a docstring, a comment or a page names is in the repository,
nothing points outside it."""

import io
import re
import subprocess
import tokenize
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


#: a file name ending in .md anywhere, or a repository path (a top-level folder, then a file)
_MD = re.compile(r"(?<![\w./-])((?:\.\./)*[\w./-]*[\w-]\.md)\b")
_PATH = re.compile(r"(?<![\w./-])((?:[\w-]+/)+[\w.-]+\.(?:py|md|toml|c|json|png|csv))\b")


def _tracked() -> list[str]:
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return out.split()


def _prose(path: Path) -> str:
    """What a file says to a reader: a Python file's strings and comments, any other file whole."""
    text = path.read_text(errors="replace")
    if path.suffix != ".py":
        return text
    tokens = tokenize.generate_tokens(io.StringIO(text).readline)
    return "\n".join(t.string for t in tokens if t.type in (tokenize.STRING, tokenize.COMMENT))


def test_every_file_that_code_and_pages_name_is_in_the_repository():
    """Every *.md name mentioned in code (docstrings and comments included), tests, benchmarks,
    scenario files, the README and docs/, and every path into a top-level folder, exists."""
    tracked = _tracked()
    tops = {t.split("/")[0] for t in tracked if "/" in t}
    names = {Path(t).name for t in tracked}
    missing = []
    for rel in tracked:
        if not rel.endswith((".py", ".md", ".toml", ".c")) and not rel.startswith(".ci/"):
            continue
        path = ROOT / rel
        text = _prose(path)
        for found in set(_MD.findall(text)):
            if not ((path.parent / found).exists() or (ROOT / found).exists() or Path(found).name in names):
                missing.append(f"{rel} names {found}")
        for found in set(_PATH.findall(text)):
            if found.split("/")[0] in tops and not ((ROOT / found).exists() or (path.parent / found).exists()):
                missing.append(f"{rel} names {found}")
    assert missing == []
