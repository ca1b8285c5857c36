"""The documents older folders hold, read as today's: one table of changes per kind.

Every document a folder or a node keeps (a reproduction's ``settings.json`` and
episode records, a tune study's ``tune.json``, a ROS node's parameters) has a kind;
:data:`CHANGES` lists, per kind, what changed since the first documents were written:
fields renamed (old name -> new name) and fields added, with the value every document
from before the field existed implies. :func:`migrate` brings a document of any past
version to the current one; :func:`first_form` takes a current document back to the
first version's shape (the fields at their added value left out, the renamed ones under
their old names), which is what a reproduction's settings id hashes, so that older
folders keep their id and resume.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CHANGES", "Changes", "first_form", "migrate"]


@dataclass(frozen=True)
class Changes:
    """What changed in one kind of document since its first version."""

    renamed: Mapping[str, str] = field(default_factory=dict)
    added: Mapping[str, Any] = field(default_factory=dict)


_RENAMED = {"c": "tolerance"}  # the goal tolerance c of eq. 8-9

#: Per kind of document: ``reproduce`` (``settings.json``), ``record`` (a line of
#: ``results.jsonl``), ``tune`` (``tune.json``) and ``ros`` (a node's parameters). The
#: added values are the ones the documents of their time had, fixed for good.
CHANGES: dict[str, Changes] = {
    "reproduce": Changes(
        renamed=_RENAMED,
        added={
            "plant": "table1",
            "mde_rho": None,
            "actions": "grid",
            "k_action": 2.0,
            "alpha_action": 0.5,
            "task": "pouring",
            "tolerance_y": 0.25,
            "inflation_signs": None,
            "data_sha256": None,
            "model_sha256": None,
            "max_depth": 50,
            "n_rollouts": 10,
            "gamma": 1.0,
        },
    ),
    "record": Changes(renamed=_RENAMED),
    "tune": Changes(added={"plant": "table1"}),
    "ros": Changes(renamed=_RENAMED),
}


def migrate(doc: Mapping[str, Any], kind: str) -> dict[str, Any]:
    """A copy of the document ``doc`` of ``kind`` (:data:`CHANGES`) as the current
    version has it: renamed fields under their new names, added fields that it lacks at
    the value older documents imply."""
    changes = CHANGES[kind]
    out = dict(doc)
    for old, new in changes.renamed.items():
        if old in out and new not in out:
            out[new] = out.pop(old)
    for name, value in changes.added.items():
        out.setdefault(name, value)
    return out


def first_form(doc: Mapping[str, Any], kind: str) -> dict[str, Any]:
    """A copy of the current document ``doc`` in the first version's shape: an added
    field left out where it holds the value older documents imply, a renamed field
    under its old name."""
    changes = CHANGES[kind]
    out = {k: v for k, v in doc.items() if not (k in changes.added and changes.added[k] == v)}
    for old, new in changes.renamed.items():
        if new in out:
            out[old] = out.pop(new)
    return out
