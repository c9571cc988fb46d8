"""A griffe extension (mkdocstrings loads it, mkdocs.yml): the package's docstrings use Sphinx's
inline markup (``code``, :class:`~x.Y`, :func:`f`), which the API pages would show raw; here
each becomes Markdown code (`code`, `Y`, `f`) as the docstrings are loaded."""

from __future__ import annotations

import re
from typing import Any

from griffe import Extension

ROLE = re.compile(r":(?:py:)?(?:func|class|attr|meth|mod|data|exc|obj|const):`(~?)([^`]+)`")


def markdown(text: str) -> str:
    """Sphinx roles and double backticks as Markdown inline code."""
    def role(m: re.Match) -> str:
        tilde, target = m.groups()
        return f"`{target.split('.')[-1] if tilde else target}`"

    return ROLE.sub(role, text).replace("``", "`")


class SphinxInlineMarkup(Extension):
    def on_object(self, *, obj: Any, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = markdown(obj.docstring.value)
