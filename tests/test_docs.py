"""The documentation stands on the repository alone: its links resolve, and nothing cites
the specification file that lives outside it (docs/algorithm.md is the specification)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Files that still name ALGORITHM.md, to be changed (issue 15); never add one.
KNOWN_ALGORITHM_MD: frozenset[str] = frozenset(
    set()
)

_LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _tracked() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    return [line for line in out.splitlines() if line]


def _markdown() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_every_relative_link_of_the_docs_resolves():
    broken = []
    for doc in _markdown():
        for target in _LINK.findall(doc.read_text(encoding="utf-8")):
            if "://" not in target and not (doc.parent / target).exists():
                broken.append(f"{doc.relative_to(ROOT)} -> {target}")
    assert not broken, f"links to files that do not exist: {broken}"


def test_nothing_cites_a_specification_outside_the_repository():
    citing = set()
    for name in _tracked():
        path = ROOT / name
        if name == "tests/test_docs.py" or path.suffix not in (".py", ".md", ".toml"):
            continue
        if path.exists() and "ALGORITHM.md" in path.read_text(encoding="utf-8"):
            citing.add(name)
    new = sorted(citing - KNOWN_ALGORITHM_MD)
    assert not new, (
        f"{new} cite ALGORITHM.md, which is not in the repository; "
        "cite the section of docs/algorithm.md instead"
    )
    gone = sorted(KNOWN_ALGORITHM_MD - citing)
    assert not gone, f"{gone} no longer cite ALGORITHM.md: delete them from KNOWN_ALGORITHM_MD"
