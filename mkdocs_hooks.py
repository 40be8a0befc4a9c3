"""The docs site's build hooks (mkdocs.yml): the API reference from vibro's public names.

- mkdocs hook: ``::: vibro.NAME`` documents the public object where it is defined.
  ``vibro.simulate``, ``vibro.sweep`` and ``vibro.basins`` are functions named like submodules
  of vibro, and mkdocstrings (griffe) resolves such a path to the submodule. So every
  ``::: vibro.NAME`` line of a page becomes the defining path of the object ``vibro.NAME`` is
  at run time, headed ``vibro.NAME``: the pages name only the public API and survive module moves.
- griffe extension ``FieldLines``: vibro's docstrings list fields as ``name: meaning`` lines,
  which Markdown would run into one paragraph; each such line starts a new line.
"""

import re

import griffe
from mkdocs.exceptions import PluginError

import vibro

_DIRECTIVE = re.compile(r"^::: vibro\.(\w+)[ \t]*$", re.MULTILINE)
_FIELD = re.compile(r"^[a-z_]\w*[:,] ")  # "name: meaning" or "name, other: meaning", unindented


def _definition(name: str) -> str:
    """The dotted path where ``vibro.NAME`` is defined (a value such as __version__: its own)."""
    obj = getattr(vibro, name)
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname else f"vibro.{name}"


def _rewrite(match: re.Match) -> str:
    name = match.group(1)
    if name not in vibro.__all__:
        raise PluginError(f"::: vibro.{name}: not a public name (vibro.__all__)")
    options = f"    options:\n      heading: vibro.{name}\n      toc_label: vibro.{name}"
    return f"::: {_definition(name)}\n{options}"


def on_page_markdown(markdown: str, **kwargs) -> str:
    return _DIRECTIVE.sub(_rewrite, markdown)


class FieldLines(griffe.Extension):
    """A hard line break before every ``name: meaning`` line inside a docstring's paragraph."""

    def on_object(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is None:
            return
        lines = obj.docstring.value.split("\n")
        for i in range(1, len(lines)):
            if lines[i - 1].strip() and _FIELD.match(lines[i]):
                lines[i - 1] += "  "
        obj.docstring.value = "\n".join(lines)
