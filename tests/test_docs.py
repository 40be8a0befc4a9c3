"""The docs site's sources (mkdocs.yml, docs/): links resolve, and the pages that restate the code
agree with it. ``mkdocs build --strict`` itself runs in CI (.ci/run), not here."""

import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

import vibro

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
FORMAT_PAGE = DOCS / "system-files.md"

_FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
_LINK = re.compile(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")  # [text](target "title"), ![alt](...)
_HEADING = re.compile(r"^### (?:Top level|`\[\[?(\w+)\]\]?`)$", re.MULTILINE)
_ROW_KEY = re.compile(r"^\| `(\w+)` \|", re.MULTILINE)


def relative_links(path: Path) -> list[str]:
    """The targets of the Markdown links and images of ``path`` that are not URLs or in-page anchors."""
    text = _FENCE.sub("", path.read_text(encoding="utf-8"))
    targets = (m.group(1) for m in _LINK.finditer(text))
    return [t for t in targets if not re.match(r"^(\w+:|#)", t)]


@pytest.mark.parametrize("page", [ROOT / "README.md", *PAGES], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page):
    missing = [t for t in relative_links(page) if not (page.parent / t.split("#")[0]).exists()]
    assert not missing, f"{page.relative_to(ROOT)} links to missing files: {missing}"


def format_docstring_example() -> dict:
    """The TOML example of the system file format's docstring: the literal block after ``::`` in the
    docstring of the module that defines ``vibro.SystemDescription`` (what ``vibro.load_system``
    returns), so that the check follows the module wherever it moves."""
    doc = sys.modules[vibro.SystemDescription.__module__].__doc__ or ""
    _, marker, rest = doc.partition("::\n")
    assert marker, f"{vibro.SystemDescription.__module__}: no TOML example (a '::' block) in its docstring"
    block = []
    for line in rest.split("\n"):
        if line.strip() and not line.startswith(" "):
            break
        block.append(line)
    return tomllib.loads(textwrap.dedent("\n".join(block)))


def keys_of(data: dict) -> dict[str, set[str]]:
    """table -> the keys it uses ("" for the top level, whose keys include the tables); the names of
    ``[parameters]`` are the file's own, not keys of the format."""
    out = {"": set(data)}
    for table, value in data.items():
        if isinstance(value, dict | list) and table != "parameters":
            entries = value if isinstance(value, list) else [value]
            out[table] = {key for entry in entries for key in entry}
    return out


def page_keys() -> dict[str, set[str]]:
    """table -> the keys the format page's "## Keys" section lists (first column of its tables)."""
    text = FORMAT_PAGE.read_text(encoding="utf-8")
    section = text.split("\n## Keys\n", 1)[1].split("\n## ", 1)[0]
    headings = list(_HEADING.finditer(section))
    out: dict[str, set[str]] = {}
    for heading, after in zip(headings, [*headings[1:], None], strict=True):
        body = section[heading.end() : after.start() if after else len(section)]
        out[heading.group(1) or ""] = set(_ROW_KEY.findall(body))
    out[""] |= set(out) - {""}
    return {table: keys for table, keys in out.items() if keys or table == ""}


def parser_keys(tmp_path: Path) -> dict[str, set[str]]:
    """table -> the keys the system file parser accepts, as its one-line error for an unknown key
    lists them."""
    minimal = 'name = "t"\n[[mass]]\nname = "x1"\nmass = 1.0\n'
    files = {"": "not_a_key = 1\n" + minimal}
    for header in ("[[mass]]", "[[spring]]", "[[damper]]", "[[force]]", "[[stop]]", "[base]", "[mujoco]"):
        files[header.strip("[]")] = f"{minimal}{header}\nnot_a_key = 1\n"
    out = {}
    for table, text in files.items():
        path = tmp_path / f"unknown_{table or 'top'}.toml"
        path.write_text(text)
        with pytest.raises(vibro.VibroError, match="unknown key 'not_a_key'; accepted: ") as error:
            vibro.load_system(path)
        out[table] = set(str(error.value).split("accepted: ", 1)[1].split(", "))
    return out


def test_format_page_names_every_key_of_the_docstring():
    page = page_keys()
    missing = {
        t: sorted(keys - page.get(t, set())) for t, keys in keys_of(format_docstring_example()).items()
    }
    assert not any(missing.values()), f"{FORMAT_PAGE.name} lacks keys of the docstring: {missing}"


def test_format_page_names_exactly_the_keys_the_parser_accepts(tmp_path):
    assert page_keys() == parser_keys(tmp_path)


def test_format_page_example_is_the_shipped_file():
    example = re.search(
        r"^```toml\n(.*?)^```", FORMAT_PAGE.read_text(encoding="utf-8"), re.MULTILINE | re.DOTALL
    )
    shipped = tomllib.loads((DOCS / "systems" / "absorber.toml").read_text(encoding="utf-8"))
    assert example and tomllib.loads(example.group(1)) == shipped
    vibro.load_system(DOCS / "systems" / "absorber.toml")


def test_api_page_documents_every_public_name_and_nothing_else():
    directives = {
        page: re.findall(r"^:::\s*(\S+)", page.read_text(encoding="utf-8"), re.MULTILINE) for page in PAGES
    }
    named = [name for names in directives.values() for name in names]
    assert all(re.fullmatch(r"vibro\.\w+", name) for name in named), f"not a public name: {named}"
    api = directives[DOCS / "api.md"]
    assert sorted(api) == sorted(f"vibro.{name}" for name in vibro.__all__)


def test_every_command_has_a_page_in_the_nav():
    usage = subprocess.run(
        [sys.executable, "-m", "vibro", "--help"], capture_output=True, text=True, check=True
    ).stdout
    commands = re.search(r"\{([\w,-]+)\}", usage).group(1).split(",")
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    missing = [c for c in commands if not (DOCS / "cli" / f"{c}.md").exists() or f"cli/{c}.md" not in nav]
    assert not missing, f"commands without a page in mkdocs.yml: {missing}"
