"""Parameter overrides from a YAML file and from the command line, resolved per chapter.

A parameter file (``gmm-grasp book --params FILE.yml``) holds top-level names, which apply to
every chapter that declares them, and ``CHAPTER:`` mappings, which scope names to one chapter::

    acceptance_mm: 5          # every chapter that declares acceptance_mm
    06_success_rates:
      n_seeds: 400            # chapter 6 only
      new_area_px: [455, 725, 87, 297]

On the command line ``-p NAME VALUE`` is book-wide and ``-p CHAPTER.NAME VALUE`` scoped. The
precedence, lowest first: the file's top-level names, the file's chapter scopes, the command
line's book-wide names, the command line's scoped names. Everything is checked against the
chapters' declared parameters (:mod:`bookbuild.parameters`) before any kernel starts; an
error names the file and line (or the ``-p`` option) and the reason.

A parameter whose name ends in ``_path`` names a file: a relative value is resolved against the
directory the user ran ``gmm-grasp`` from (``-p``) or against the parameter file's directory, so
the kernel, which runs in a staging folder, receives an absolute path; a missing file is refused.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bookbuild.parameters import Parameter, ParameterError

#: Suffix of the parameters that name a file (resolved against the caller, checked to exist).
PATH_SUFFIX = "_path"


@dataclass(frozen=True)
class Setting:
    """One parameter value as given by the user.

    ``chapter`` is the stem it is scoped to, or ``None`` for a book-wide name; ``value`` is the
    command line's text (``from_text``) or a YAML value; ``source`` says where it came from
    (``"params.yml, line 3"`` or ``"-p acceptance_mm"``) and ``base_dir`` is what a relative path
    value is resolved against.
    """

    chapter: str | None
    name: str
    value: Any
    source: str
    base_dir: Path
    from_text: bool


def cli_settings(pairs: Sequence[Sequence[str]] | None, cwd: Path) -> list[Setting]:
    """``-p NAME VALUE`` / ``-p CHAPTER.NAME VALUE`` pairs as settings; a name given twice is refused."""
    settings: list[Setting] = []
    seen: set[str] = set()
    for key, text in pairs or []:
        if key in seen:
            raise ParameterError(f"parameter {key!r} given twice")
        seen.add(key)
        chapter, _, name = key.rpartition(".")
        settings.append(Setting(chapter or None, name, text, f"-p {key}", cwd, True))
    return settings


def file_settings(path: str | Path) -> list[Setting]:
    """The settings of a YAML parameter file, each with its line number.

    The file must be a mapping; a key whose value is a mapping is a chapter scope (its keys are
    parameter names), any other key a book-wide parameter. Duplicate keys are refused.
    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the parameter file ({exc.strerror or exc})") from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f", line {mark.line + 1}" if mark is not None else ""
        raise ParameterError(f"{path}{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    if root is None:
        return []
    if not isinstance(root, yaml.MappingNode):
        raise ParameterError(f"{path}, line {root.start_mark.line + 1}: expected a mapping of parameters")
    base = path.resolve().parent
    constructor = yaml.SafeLoader("")
    settings: list[Setting] = []

    def entries(node: yaml.MappingNode, scope: str | None) -> Iterable[tuple[str, yaml.Node, int]]:
        seen: set[str] = set()
        for key_node, value_node in node.value:
            line = key_node.start_mark.line + 1
            key = constructor.construct_object(key_node, deep=True)
            if not isinstance(key, str):
                raise ParameterError(f"{path}, line {line}: key {key!r} is not a name")
            if key in seen:
                where = f" in {scope}" if scope else ""
                raise ParameterError(f"{path}, line {line}: {key!r} given twice{where}")
            seen.add(key)
            yield key, value_node, line

    for key, value_node, line in entries(root, None):
        if isinstance(value_node, yaml.MappingNode):
            for name, inner, inner_line in entries(value_node, key):
                value = constructor.construct_object(inner, deep=True)
                settings.append(Setting(key, name, value, f"{path}, line {inner_line}", base, False))
        else:
            value = constructor.construct_object(value_node, deep=True)
            settings.append(Setting(None, key, value, f"{path}, line {line}", base, False))
    return settings


def _value(param: Parameter, setting: Setting) -> Any:
    try:
        value = param.convert(setting.value) if setting.from_text else param.coerce(setting.value)
    except ParameterError as exc:
        raise ParameterError(f"{setting.source}: {exc}") from None
    if setting.name.endswith(PATH_SUFFIX) and isinstance(value, str):
        resolved = (setting.base_dir / value).resolve()
        if not resolved.is_file():
            raise ParameterError(f"{setting.source}: parameter {setting.name!r}: no file {resolved}")
        value = str(resolved)
    return value


def resolve(
    declared: Mapping[str, Mapping[str, Parameter]], settings: Sequence[Setting]
) -> dict[str, dict[str, Any]]:
    """Per chapter, the overridden parameters and their converted values.

    ``declared`` maps each chapter stem to its declared parameters. ``settings`` are applied in
    precedence order (see the module docstring), whatever order they are given in. A scope that is
    not a chapter, a name its chapter does not declare, a book-wide name no chapter declares and a
    value of the wrong type are refused, naming the setting's source.
    """
    chapters = ", ".join(declared) or "none"

    def rank(s: Setting) -> int:
        return (2 if s.from_text else 0) + (s.chapter is not None)

    out: dict[str, dict[str, Any]] = {stem: {} for stem in declared}
    for setting in sorted(settings, key=rank):
        if setting.chapter is not None:
            if setting.chapter not in declared:
                raise ParameterError(
                    f"{setting.source}: unknown chapter {setting.chapter!r} (chapters: {chapters})"
                )
            params = declared[setting.chapter]
            if setting.name not in params:
                known = ", ".join(params) or "none"
                raise ParameterError(
                    f"{setting.source}: chapter {setting.chapter} has no parameter {setting.name!r} "
                    f"(known: {known})"
                )
            targets = [setting.chapter]
        else:
            targets = [stem for stem, params in declared.items() if setting.name in params]
            if not targets:
                raise ParameterError(
                    f"{setting.source}: no chapter declares parameter {setting.name!r} (chapters: {chapters})"
                )
        for stem in targets:
            out[stem][setting.name] = _value(declared[stem][setting.name], setting)
    return out
