"""The case-file reference, generated from the pydantic models (so it cannot drift).

``python -m fsi.case.reference`` prints it; the README carries a copy between the
markers ``<!-- case-reference:start -->`` and ``<!-- case-reference:end -->``,
kept equal by a test (tests/fsi/test_reference.py) and refreshed with
``python -m fsi.case.reference --write README.md``.
"""

from __future__ import annotations

import argparse
import sys
import typing
from pathlib import Path

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

START = "<!-- case-reference:start -->"
END = "<!-- case-reference:end -->"


def _model_of(annotation):
    """The section model inside an annotation (Optional[M], list[M]) and whether it is a list."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    if origin in (list,) and args and isinstance(args[0], type) and issubclass(args[0], BaseModel):
        return args[0], True
    for arg in args:
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg, False
    return None, False


def _type_name(annotation) -> str:
    if typing.get_origin(annotation) is typing.Annotated:  # a constrained type (fsi.case.base.PathText): its base
        return _type_name(typing.get_args(annotation)[0])
    if typing.get_origin(annotation) is typing.Literal:
        return " or ".join(f'"{a}"' for a in typing.get_args(annotation))
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is typing.Union and len(args) == 1:
        return _type_name(args[0])
    if typing.get_origin(annotation) is list and args and typing.get_origin(args[0]) is typing.Literal:
        return "list of " + _type_name(args[0])
    if typing.get_origin(annotation) is list and args and typing.get_origin(args[0]) is typing.Annotated:
        return f"list[{_type_name(args[0])}]"
    text = str(annotation).replace("typing.", "").replace("<class '", "").replace("'>", "")
    return text.replace("Optional[", "").rstrip("]") if text.startswith("Optional[") else text


def _bounds(metadata, each: str = "") -> list[str]:
    """The numeric bounds in pydantic metadata (Field constraints), each prefixed with ``each``."""
    parts = []
    for meta in metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{each}{sym} {value}")
        for item in getattr(meta, "metadata", ()):  # a FieldInfo's own constraints
            parts += _bounds([item], each)
    return parts


def _range(field) -> str:
    parts = _bounds(field.metadata)
    for meta in field.metadata:
        for attr, word in (("min_length", "min length"), ("max_length", "max length")):
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{word} {value}")
    # bounds inside the annotation: a list's elements (each ...), an Optional's value
    annotation = field.annotation
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is typing.Union and len(args) == 1:
        annotation = args[0]
    if typing.get_origin(annotation) is typing.Annotated:
        parts += _bounds(typing.get_args(annotation)[1:])
    elif typing.get_origin(annotation) is list:
        element = typing.get_args(annotation)[0] if typing.get_args(annotation) else None
        if typing.get_origin(element) is typing.Annotated:
            parts += _bounds(typing.get_args(element)[1:], "each ")
    return ", ".join(parts)


def _default(field) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        return "(section defaults)"
    if field.default is None or field.default is PydanticUndefined:
        return "none"
    return f"`{field.default!r}`".replace("'", '"')


def _rows(model: type[BaseModel], prefix: str, tables: list[str]) -> None:
    rows = []
    nested = []
    for name, field in model.model_fields.items():
        sub, is_list = _model_of(field.annotation)
        key = f"{prefix}.{name}" if prefix else name
        if sub is not None:
            nested.append((f"{key}[]" if is_list else key, sub, field))
            kind = f"list of [{key}] tables" if is_list else f"[{key}] table"
            rows.append(f"| `{name}` | {kind} | {_default(field)} | | {field.description or ''} |")
        else:
            desc = (field.description or "").replace("|", "\\|")
            rows.append(f"| `{name}` | {_type_name(field.annotation)} | {_default(field)} | {_range(field)} | {desc} |")
    if prefix:
        doc = (model.__doc__ or "").strip().splitlines()[0] if model.__doc__ else ""
        tables.append(f"### `[{prefix}]`\n\n{doc}\n\n| key | type | default | range | meaning [unit] |\n|---|---|---|---|---|\n" + "\n".join(rows) + "\n")
    for key, sub, _ in nested:
        _rows(sub, key, tables)


def reference_markdown() -> str:
    """Markdown tables of every section and key of a case file."""
    from . import Case

    tables: list[str] = []
    _rows(Case, "", tables)
    return "\n".join(tables)


def replace_in(text: str) -> str:
    """`text` with the block between the markers replaced by the current reference."""
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    return f"{head}{START}\n\n{reference_markdown()}\n{END}{tail}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", metavar="README", help="replace the reference block in this file")
    args = parser.parse_args(argv)
    if args.write:
        path = Path(args.write)
        path.write_text(replace_in(path.read_text()))
    else:
        sys.stdout.write(reference_markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
