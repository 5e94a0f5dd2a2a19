"""Griffe extension of the API reference: deprecated aliases get no entry of their own.

A member whose docstring starts with "Deprecated" (the 0.1 names kept for old code, such
as ``Plan.k`` or ``Plan.positions``) is dropped from the rendered reference, so the table of
contents lists only the names of the vocabulary. The aliases still work in code.
"""

from __future__ import annotations

from typing import Any

from griffe import Extension


def _drop(obj: Any) -> int:
    n = 0
    for name, member in list(obj.members.items()):
        if member.is_alias:
            continue
        doc = member.docstring.value.lstrip() if member.docstring else ""
        if doc.startswith("Deprecated"):
            obj.del_member(name)
            n += 1
        elif member.is_class or member.is_module:
            n += _drop(member)
    return n


class HideDeprecated(Extension):
    """Remove members documented as deprecated aliases."""

    def on_package(self, *, pkg: Any, **kwargs: Any) -> None:  # noqa: ARG002
        _drop(pkg)
