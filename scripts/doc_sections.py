"""Generated sections of a docs page: each study script owns the text between its pair of
markers, ``<!-- NAME: begin -->`` and ``<!-- NAME: end -->``, and rewrites only that."""

from __future__ import annotations

import re
from pathlib import Path

_BLOCK = re.compile(r"<!-- (?P<name>[\w-]+): begin -->.*?<!-- (?P=name): end -->", re.S)


def markers(name: str) -> tuple[str, str]:
    """The begin and end markers of the section NAME."""
    return f"<!-- {name}: begin -->", f"<!-- {name}: end -->"


def sections(text: str) -> dict[str, str]:
    """Every marked section of a page, markers included, by name, in page order."""
    return {m["name"]: m[0] for m in _BLOCK.finditer(text)}


def write_section(doc: Path, name: str, section: str) -> None:
    """Replace the section NAME of doc (markers included in ``section``), or append it."""
    text = doc.read_text() if doc.exists() else ""
    old = sections(text).get(name)
    text = text.replace(old, section) if old is not None else text.rstrip() + "\n\n" + section + "\n"
    doc.write_text(text)


def write_page(doc: Path, page: str) -> None:
    """Write a whole generated page, keeping the marked sections that other scripts own and
    that ``page`` lacks, appended in their order."""
    kept = sections(doc.read_text()) if doc.exists() else {}
    owned = sections(page)
    foreign = [block for name, block in kept.items() if name not in owned]
    doc.write_text("\n\n".join([page.rstrip(), *foreign]) + "\n")
