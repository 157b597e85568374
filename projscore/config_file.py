"""``configs/default.yaml``, generated from the config dataclasses: every key, its default and its doc.

The docs are the string literals under each field in :mod:`projscore.config`
(read from its source with :mod:`ast`), so the file cannot drift from the code:
``make configs`` (``projscore config --defaults --out configs/default.yaml``)
writes it and a test fails when it differs.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from typing import Any

import yaml

from .config import Config, to_dict

HEADER = (
    "# projscore defaults: every key, with its default and what it means. Generated from the dataclasses of\n"
    "# projscore/config.py by `make configs` (projscore config --defaults); do not edit by hand.\n"
    "# Copy and edit a few keys for a config of your own: unknown keys are rejected.\n"
)


def field_docs(cls: type) -> dict[str, str]:
    """Field name -> the string literal under it in the class body of dataclass ``cls`` ("" if none)."""
    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0]
    if not isinstance(body, ast.ClassDef):
        raise TypeError(f"{cls.__name__} is not a class defined in Python source")
    docs: dict[str, str] = {}
    for stmt, after in zip(body.body, [*body.body[1:], None]):
        if not (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)):
            continue
        is_doc = (
            isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        )
        docs[stmt.target.id] = inspect.cleandoc(after.value.value) if is_doc else ""
    return docs


def _comment(text: str, indent: str) -> list[str]:
    return [f"{indent}# {line}".rstrip() for line in text.splitlines()]


def _entry(key: str, value: Any, indent: str) -> list[str]:
    # Block style for the key, flow style for a list or mapping value: one line per key.
    flow = None if isinstance(value, (list, dict)) else False
    text = yaml.safe_dump({key: value}, sort_keys=False, default_flow_style=flow, width=10**6)
    return [indent + line for line in text.rstrip("\n").splitlines()]


def defaults_yaml() -> str:
    """The text of ``configs/default.yaml``: every key of :class:`~projscore.config.Config` at its default,
    each section and key under the docs of its dataclass and field."""
    cfg = Config()
    values = to_dict(cfg)
    docs = field_docs(Config)
    lines = [HEADER.rstrip("\n")]
    for f in dataclasses.fields(Config):
        section = getattr(cfg, f.name)
        lines.append("")
        if dataclasses.is_dataclass(section):
            lines += _comment(docs[f.name] or inspect.cleandoc(type(section).__doc__ or ""), "")
            lines.append(f"{f.name}:")
            section_docs = field_docs(type(section))
            for key, value in values[f.name].items():
                lines += _comment(section_docs[key], "  ")
                lines += _entry(key, value, "  ")
        else:
            lines += _comment(docs[f.name], "")
            lines += _entry(f.name, values[f.name], "")
    return "\n".join(lines) + "\n"
