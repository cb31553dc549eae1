"""griffe extension for the API reference: the package's docstrings name objects with Sphinx
roles (``:class:`~qddhand.world.MujocoBackend```, ``:func:`draw_hand```), which Markdown
would print as they are; this turns each into inline code of the name (its last part for ~)."""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj):`(~?)([^`]+)`")


def _name(m: re.Match) -> str:
    return f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`"


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj: Any, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_name, obj.docstring.value)
