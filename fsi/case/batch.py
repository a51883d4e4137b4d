"""Section [batch]: a sweep of cases declared in one case file, and its expansion (``fsi batch``).

    [batch]
    vary = { "flight.velocity" = [4.0, 6.0, 8.0], "structure.rods.0.section.diameter" = [0.0015, 0.002] }
    zip = false    # false: every combination (3 x 2 = 6 cases); true: the i-th values together (equal lengths)

A key path names a case-file key as ``fsi check`` prints it: sections and keys joined by
dots, an integer for an entry of an array of tables (``structure.rods.0`` is the first rod).
Every expanded case is validated like a case file of its own, so a misspelt key path is
refused (exit 2) naming it. The cases are named after their values,
``<name>--velocity-4--diameter-0.0015`` (the last part of each key path, with the one before it for an
entry's index, ``cg.0-m0.03`` for vehicle.cg.0 = -0.03: a minus sign reads ``m``), which is also the name of each
one's results folder. ``fsi run`` refuses a case with a sweep: it is many cases.
"""

from __future__ import annotations

import copy
import itertools
import re
from typing import Any, Union

from pydantic import Field, field_validator, model_validator

from ..errors import CaseError
from .base import Section

Scalar = Union[bool, int, float, str]
Value = Union[Scalar, list[Scalar]]
"""A value of a swept key: a scalar, or a list for a key that takes one (vehicle.cg = [x, y, z])."""
MAX_CASES = 1000
"""The most cases one sweep may expand into (a typo such as a 1000-value list times another is refused)."""


class Batch(Section):
    """[batch]: a sweep of this case over key paths (fsi/case/batch.py)."""

    vary: dict[str, list[Value]] = Field(
        ..., description="key path -> values: the cases of the sweep (every combination, or with zip the i-th "
                         "values together); key paths as 'flight.velocity' or 'structure.rods.0.section.diameter' "
                         "(or rods[0])")
    zip: bool = Field(False, description="pair the i-th values of every key path instead of taking every combination")

    @field_validator("vary")
    @classmethod
    def _paths_and_values(cls, vary):
        if not vary:
            raise ValueError("name at least one key path")
        # the case's messages write an entry of a list as rods[0]: taken here as rods.0 (a user's trial wrote it so)
        vary = {re.sub(r"\[(\d+)\]", r".\1", path): values for path, values in vary.items()}
        for path, values in vary.items():
            parts = path.split(".")
            if len(parts) < 2 or not all(parts) or parts[0] in ("batch", "case", "run"):
                raise ValueError(f"{path!r}: a key path is 'section.key' (or deeper) outside [case], [run] and [batch]")
            if not values:
                raise ValueError(f"{path!r}: give at least one value")
        return vary

    @model_validator(mode="after")
    def _size(self):
        lengths = [len(v) for v in self.vary.values()]
        if self.zip and len(set(lengths)) > 1:
            raise ValueError(f"zip = true pairs the i-th values: the lists must have one length, got {lengths}")
        count = lengths[0] if self.zip else _product(lengths)
        if count > MAX_CASES:
            raise ValueError(f"the sweep makes {count} cases, more than {MAX_CASES}")
        return self


def _product(values: list[int]) -> int:
    out = 1
    for v in values:
        out *= v
    return out


def _set(data: dict, path: str, value: Any) -> None:
    """Set the key at ``path`` in the raw case ``data`` (sections created when absent); ValueError naming the
    part of the path that does not exist."""
    parts = path.split(".")
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        where = ".".join(parts[:depth + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ValueError(f"{path!r}: {'.'.join(parts[:depth]) or 'the case'} has {len(node)} entries, "
                                 f"no entry {part!r}")
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node and parts[depth + 1].isdigit():
                raise ValueError(f"{path!r}: the case has no {where} (entry {parts[depth + 1]} of it is named)")
            node = node.setdefault(part, {})
        else:
            raise ValueError(f"{path!r}: {where} is a value, not a section")
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise ValueError(f"{path!r}: {'.'.join(parts[:-1])} has {len(node)} entries, no entry {last!r}")
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ValueError(f"{path!r}: {'.'.join(parts[:-1])} is a value, not a section")


def _label(path: str, value: Any) -> str:
    """``key-value`` for a case's name: the last part of the key path (with the one before it where that is an entry's
    index: ``cg.0``, as two of them read "0" alike), the value with its minus sign as ``m`` (``-0.03`` made
    ``--0.03``, read as the separator of the name's parts: a user's trial), a list's entries joined by ``_``."""
    parts = path.split(".")
    key = ".".join(parts[-2:]) if parts[-1].isdigit() and len(parts) > 1 else parts[-1]

    def text(v):
        if isinstance(v, bool):
            return str(v).lower()
        if isinstance(v, list):
            return "_".join(text(x) for x in v)
        out = f"{v:g}" if isinstance(v, float) else str(v)
        return "m" + out[1:] if isinstance(v, (int, float)) and out.startswith("-") else out

    safe = "".join(c if (c.isascii() and c.isalnum()) or c in "_.-" else "_" for c in text(value))  # ASCII names
    return f"{key}-{safe}"


def expand(data: dict, source) -> list[tuple[str, dict]]:
    """The cases of the sweep in the raw case ``data`` (its [batch] section) as (name, raw case dict) pairs, each
    without [batch]; a case without [batch] is itself. Raises CaseError naming the file and the key path."""
    if "batch" not in data:
        return [(str(data.get("case", {}).get("name", "")), data)]
    from pydantic import ValidationError

    from . import format_validation_error

    try:
        batch = Batch.model_validate(data["batch"])
    except ValidationError as error:
        raise CaseError(source, [f"batch.{line}" for line in format_validation_error(error)]) from None
    base = {k: v for k, v in data.items() if k != "batch"}
    name = str(base.get("case", {}).get("name", "case"))
    paths = list(batch.vary)
    combos = zip(*batch.vary.values()) if batch.zip else itertools.product(*batch.vary.values())
    out = []
    for values in combos:
        case = copy.deepcopy(base)
        for path, value in zip(paths, values):
            try:
                _set(case, path, value)
            except ValueError as error:
                raise CaseError(source, [f"batch.vary: {error}"]) from None
        label = "--".join([name] + [_label(p, v) for p, v in zip(paths, values)])
        case.setdefault("case", {})["name"] = label[:100]
        out.append((label[:100], case))
    names = [n for n, _ in out]
    if len(set(names)) < len(names):
        raise CaseError(source, ["batch.vary: two cases of the sweep get the same name (values that print alike, "
                                 "or names cut at 100 characters); give distinct values"])
    return out
