"""The repository stands alone (issue 21): no file points outside it (at a design file or
a reference folder next to the checkout), every "docs/<page>.md §N" a file cites exists,
the documentation's links resolve, and README.md and ARCHITECTURE.md lead to it."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
THIS = Path(__file__).resolve().relative_to(ROOT).as_posix()

#: Files that are not text (skipped by suffix).
BINARY = {".png", ".jpg", ".jpeg", ".gif", ".svg", ".parquet", ".rrd", ".npz", ".npy", ".pkl", ".zip", ".gz",
          ".obj", ".stl", ".glb", ".ply"}
#: Folders never part of the repository's content (when not in a git checkout).
NOT_CONTENT = {".git", ".venv", ".cache", "runs", "__pycache__", ".pytest_cache", "node_modules"}

#: A reference outside the repository. Case-sensitive and word-bounded, so ordinary
#: words ("design", "shares", "shared memory", "shared by") and identifiers that merely
#: contain the word (`_DESIGN_TAG`) do not count:
#: - DESIGN as a word of its own: the design file (DESIGN.md, "DESIGN §2", "DESIGN start");
#: - a path through a folder named shared (shared/…, ../shared/…, /work/shared/…), or
#:   one built from the string "shared" (ROOT.parent / "shared" / …);
#: - the published FR3 numbers' or the paper's source file by their outside names.
OUTSIDE = re.compile(
    r"(?<![A-Za-z0-9_])DESIGN(?![A-Za-z0-9_])"
    r"|(?<![A-Za-z0-9_.-])shared/"
    r"|[\"']shared[\"']\s*/"
    r"|(?<![\w/])reference/fr3_and_hand\.md"
    r"|active_contact_sensing_handover\.tex"
)
#: A citation of a documentation section: docs/robot.md §2 (also "docs/robot.md#…").
CITATION = re.compile(r"docs/([a-z0-9_-]+\.md) §(\d+)")
#: A markdown link target: [text](target).
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _files() -> list[str]:
    """The repository's files (tracked files in a git checkout, else the tree)."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], check=True, capture_output=True).stdout
        files = [p for p in out.decode().split("\0") if p]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in NOT_CONTENT and not d.endswith(".egg-info")]
        files += [(Path(dirpath) / f).relative_to(ROOT).as_posix() for f in filenames]
    return files


def _text_files() -> dict[str, str]:
    out = {}
    for rel in _files():
        path = ROOT / rel
        if Path(rel).suffix.lower() in BINARY or not path.is_file():
            continue
        try:
            out[rel] = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
    return out


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _sections(page: Path) -> tuple[set[str], set[str]]:
    """The numbered sections ("## 2. Controller" → "2") and the anchors of a page."""
    numbers, anchors = set(), set()
    for line in page.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^(#+)\s+(.*?)\s*$", line)
        if m:
            anchors.add(_slug(m.group(2)))
            n = re.match(r"(\d+)\.\s", m.group(2))
            if n and len(m.group(1)) == 2:
                numbers.add(n.group(1))
    return numbers, anchors


def test_no_file_points_outside_the_repository():
    hits = []
    for rel, text in _text_files().items():
        if rel == THIS or rel.startswith("docs/"):
            continue
        for i, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f"{rel}:{i}: {line.strip()}")
    assert not hits, "references outside the repository (cite docs/ instead):\n" + "\n".join(hits)


@pytest.mark.parametrize(
    "line, outside",
    [
        ("(DESIGN.md §5)", True),
        ("compliant controller (DESIGN §2)", True),
        ("DESIGN start 8 1/s", True),
        ("shared/reference/objects.csv", True),
        ("../shared/reference", True),
        ("/work/shared/DESIGN.md", True),
        ('ROOT.parent / "shared" / "reference"', True),
        ("reference/fr3_and_hand.md", True),
        ("_DESIGN_TAG = 0", False),
        ("_MAX_DESIGN_ATTEMPTS = 1000", False),
        ("the paper's design (assignment, method blocks)", False),
        ("the gains shared by all three methods", False),
        ("shared read-only.", False),
        ("the machine is shared (2 cores", False),
        ("shares one random stream", False),
        ("tests/reference/objects.csv", False),
        ("docs/robot.md §1", False),
    ],
)
def test_the_outside_pattern_is_precise(line, outside):
    assert bool(OUTSIDE.search(line)) is outside


def test_every_cited_docs_section_exists():
    missing = []
    pages: dict[str, set[str]] = {}
    for rel, text in _text_files().items():
        if rel == THIS:
            continue
        for m in CITATION.finditer(text):
            page, number = m.groups()
            path = DOCS / page
            if page not in pages:
                pages[page] = _sections(path)[0] if path.is_file() else set()
            if number not in pages[page]:
                missing.append(f"{rel}: {m.group(0)}")
    assert not missing, "cited documentation sections that do not exist:\n" + "\n".join(sorted(set(missing)))


def test_documentation_links_resolve():
    broken = []
    for page in [ROOT / "README.md", ROOT / "ARCHITECTURE.md", *sorted(DOCS.glob("*.md"))]:
        for target in LINK.findall(page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            path = (page.parent / file_part).resolve() if file_part else page
            if not path.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and path.suffix == ".md" and anchor not in _sections(path)[1]:
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such section)")
    assert not broken, "broken documentation links:\n" + "\n".join(broken)


def test_the_documentation_is_reachable():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "## Documentation" in readme
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    for page in ("robot.md", "method.md", "human.md", "reference-data.md"):
        assert (DOCS / page).is_file(), page
        assert f"(docs/{page})" in readme, f"README.md does not link docs/{page}"
        assert f"({page})" in index, f"docs/README.md does not link {page}"
    assert "(docs/README.md)" in (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")


def test_the_reference_data_is_in_the_repository():
    for name in ("objects.csv", "objects_parts.json"):
        assert (ROOT / "tests" / "reference" / name).is_file(), name
