"""A notebook's ``parameters`` cell, read as typed, documented declarations.

Every chapter notebook has exactly one code cell tagged ``parameters``. Each of its lines
declares one parameter as an annotated assignment with a trailing comment::

    acceptance_mm: float = 10.0  # acceptance radius for a grasp, mm (the paper's Δd < 10 mm)

This module parses that cell with :mod:`ast` (nothing is executed), so the CLI can refuse
unknown names and badly typed values *before* papermill starts a kernel: papermill itself only
warns about unknown parameters and injects whatever string it is given.
"""

from __future__ import annotations

import ast
import io
import json
import tokenize
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Annotations a parameter may carry. Values must be literals of these types so that the
#: declaration stays readable and papermill can inject overrides as Python source.
SCALAR_TYPES = {"int": int, "float": float, "str": str, "bool": bool}
CONTAINER_TYPES = {"list": list, "tuple": tuple, "dict": dict}


class ParameterError(ValueError):
    """A parameter declaration or a parameter value is invalid (the message says which)."""


@dataclass(frozen=True)
class Parameter:
    """One declared notebook parameter.

    ``annotation`` is the source text of the type (e.g. ``"float"``, ``"str | None"``,
    ``"list[float]"``); ``doc`` is the trailing comment of its line.
    """

    name: str
    annotation: str
    default: Any
    doc: str
    line: int

    @property
    def base_type(self) -> str:
        """The annotation without ``| None`` and without element types: ``"list"``, ``"int"``…"""
        parts = [p.strip() for p in self.annotation.split("|")]
        parts = [p for p in parts if p != "None"]
        if len(parts) != 1:
            raise ParameterError(f"parameter {self.name!r}: unsupported annotation {self.annotation!r}")
        return parts[0].split("[", 1)[0]

    @property
    def optional(self) -> bool:
        return "None" in [p.strip() for p in self.annotation.split("|")]

    def convert(self, text: str) -> Any:
        """Turn a command-line string into a value of this parameter's type.

        Raises :class:`ParameterError` with a one-line reason if ``text`` does not fit.
        """
        where = f"parameter {self.name!r} ({self.annotation})"
        if self.optional and text.strip() in ("None", "none", "null"):
            return None
        kind = self.base_type
        if kind == "str":
            return text
        if kind == "bool":
            lowered = text.strip().lower()
            if lowered in ("true", "1", "yes"):
                return True
            if lowered in ("false", "0", "no"):
                return False
            raise ParameterError(f"{where}: {text!r} is not a boolean (use true or false)")
        if kind == "int":
            try:
                return int(text.strip())
            except ValueError:
                raise ParameterError(f"{where}: {text!r} is not an integer") from None
        if kind == "float":
            try:
                value = float(text.strip())
            except ValueError:
                raise ParameterError(f"{where}: {text!r} is not a number") from None
            return value
        if kind in CONTAINER_TYPES:
            try:
                value = ast.literal_eval(text)
            except (ValueError, SyntaxError):
                try:
                    value = json.loads(text)
                except ValueError:
                    raise ParameterError(f"{where}: {text!r} is not a {kind} literal") from None
            if kind == "tuple" and isinstance(value, list):
                value = tuple(value)
            if not isinstance(value, CONTAINER_TYPES[kind]):
                raise ParameterError(f"{where}: {text!r} is not a {kind}")
            return value
        raise ParameterError(f"{where}: unsupported type {kind!r}")

    def coerce(self, value: Any) -> Any:
        """Check a value that is already typed (read from a YAML parameter file) against this
        parameter's annotation; return it as the declared type.

        An integer is a valid ``float`` (``5`` → ``5.0``); nothing else is converted: a number for
        a ``str`` parameter, a string for a number, or a boolean for a number are refused with a
        one-line :class:`ParameterError`, because YAML's guess of a type is not the reader's intent.
        """
        where = f"parameter {self.name!r} ({self.annotation})"
        if value is None:
            if self.optional:
                return None
            raise ParameterError(f"{where}: null is not allowed")
        kind = self.base_type
        if kind in CONTAINER_TYPES:
            if kind == "tuple" and isinstance(value, list):
                value = tuple(value)
            if not isinstance(value, CONTAINER_TYPES[kind]):
                raise ParameterError(f"{where}: {value!r} is not a {kind}")
            element = self.annotation.split("[", 1)[1].rstrip("]").strip() if "[" in self.annotation else ""
            if element in ("float", "int") and not isinstance(value, dict):
                items = [_scalar(element, item, where) for item in value]
                value = tuple(items) if kind == "tuple" else items
            return value
        return _scalar(kind, value, where)


def _scalar(kind: str, value: Any, where: str) -> Any:
    """``value`` as a scalar of type ``kind`` (int accepted for float), or a ParameterError."""
    if kind == "bool":
        if isinstance(value, bool):
            return value
        raise ParameterError(f"{where}: {value!r} is not a boolean (use true or false)")
    if isinstance(value, bool):
        raise ParameterError(f"{where}: {value!r} is a boolean, not a {kind}")
    if kind == "int" and isinstance(value, int):
        return value
    if kind == "float" and isinstance(value, (int, float)):
        return float(value)
    if kind == "str" and isinstance(value, str):
        return value
    expected = {"int": "an integer", "float": "a number", "str": "a string (quote it)"}.get(kind, kind)
    raise ParameterError(f"{where}: {value!r} is not {expected}")


def _trailing_comments(source: str) -> dict[int, str]:
    """Map 1-based line numbers of ``source`` to the text of their trailing comment."""
    comments: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()
    return comments


def parse_parameters_source(source: str, *, where: str = "parameters cell") -> dict[str, Parameter]:
    """Parse the source of a ``parameters`` cell into ``{name: Parameter}``.

    Every statement must be ``name: type = literal  # doc``; anything else is refused, because an
    undeclared type or an undocumented parameter cannot be checked or explained to a reader.
    """
    try:
        tree = ast.parse(source)
    except SyntaxError as exc:
        raise ParameterError(f"{where}, line {exc.lineno}: not valid Python ({exc.msg})") from None
    comments = _trailing_comments(source)
    params: dict[str, Parameter] = {}
    for node in tree.body:
        line = node.lineno
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value):
            raise ParameterError(f"{where}, line {line}: expected 'name: type = value  # description'")
        name = node.target.id
        annotation = ast.unparse(node.annotation)
        try:
            default = ast.literal_eval(node.value)
        except ValueError:
            raise ParameterError(f"{where}, line {line}: default of {name!r} is not a literal") from None
        # A declaration the formatter wrapped over several lines keeps its comment on one of them.
        doc = next((comments[i] for i in range(line, node.end_lineno + 1) if i in comments), "")
        if not doc:
            raise ParameterError(f"{where}, line {line}: parameter {name!r} has no '# description'")
        if name in params:
            raise ParameterError(f"{where}, line {line}: parameter {name!r} declared twice")
        param = Parameter(name, annotation, default, doc, line)
        kind = param.base_type
        if kind not in SCALAR_TYPES and kind not in CONTAINER_TYPES:
            raise ParameterError(f"{where}, line {line}: unsupported type {annotation!r} for {name!r}")
        params[name] = param
    return params


def parameters_cell(notebook: dict, *, where: str) -> tuple[int, str]:
    """Index and source of the single cell tagged ``parameters`` in a notebook (as a dict)."""
    hits = [
        (i, cell)
        for i, cell in enumerate(notebook.get("cells", []))
        if "parameters" in cell.get("metadata", {}).get("tags", [])
    ]
    if len(hits) != 1:
        raise ParameterError(f"{where}: expected exactly one cell tagged 'parameters', found {len(hits)}")
    index, cell = hits[0]
    source = cell["source"]
    return index, "".join(source) if isinstance(source, list) else source


def notebook_parameters(path: str | Path) -> dict[str, Parameter]:
    """The declared parameters of the notebook at ``path``."""
    path = Path(path)
    try:
        notebook = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ParameterError(f"{path}, line {exc.lineno}: not a notebook (invalid JSON: {exc.msg})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(
            f"{path}: cannot read the notebook ({getattr(exc, 'strerror', None) or exc})"
        ) from None
    if not isinstance(notebook, dict):
        raise ParameterError(f"{path}: not a notebook (the JSON is not an object)")
    _, source = parameters_cell(notebook, where=str(path))
    return parse_parameters_source(source, where=f"{path} (parameters cell)")


def convert_overrides(
    declared: dict[str, Parameter], overrides: dict[str, str], *, where: str
) -> dict[str, Any]:
    """Check raw ``{name: text}`` overrides against ``declared`` and convert them.

    Unknown names and values of the wrong type raise :class:`ParameterError` naming the
    notebook, the parameter and the reason.
    """
    unknown = sorted(set(overrides) - set(declared))
    if unknown:
        known = ", ".join(sorted(declared)) or "none"
        raise ParameterError(f"{where}: unknown parameter(s) {', '.join(unknown)} (known: {known})")
    converted = {}
    for name, text in overrides.items():
        try:
            converted[name] = declared[name].convert(text)
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    return converted
