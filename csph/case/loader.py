"""Load a case file: YAML with line numbers, `--set` overrides, pydantic validation.

Every problem is reported on one line as

    case.yaml:LINE:COL: dotted.path: message (got VALUE)

and all problems of a file are collected into one `CaseError`. Numbers follow
YAML 1.2 (`1e-3`, `1.0e+5` and `.5` are floats, which PyYAML's YAML 1.1
resolver would leave as strings) and so do booleans (only true/false; `yes`,
`no`, `on` and `off` stay strings, and pydantic still reads them as booleans
where a field is a boolean).
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml
from pydantic import BaseModel, ValidationError

from csph import __version__
from csph.case.schema import Case
from csph.errors import CaseError

__all__ = ["LoadedCase", "load_case", "load_case_text", "parse_yaml_value", "format_value", "dotted"]

# ---------------------------------------------------------------------------------------------
# YAML 1.2 scalars on PyYAML's safe loader

_FLOAT_12 = re.compile(
    r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
        |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_BOOL_12 = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")


class CaseLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader with YAML 1.2 floats and booleans."""


CaseLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in ("tag:yaml.org,2002:float", "tag:yaml.org,2002:bool")]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
# prepended so a float spelling is never read as anything else first
for _first in "-+0123456789.":
    CaseLoader.yaml_implicit_resolvers.setdefault(_first, []).insert(0, ("tag:yaml.org,2002:float", _FLOAT_12))
for _first in "tTfF":
    CaseLoader.yaml_implicit_resolvers.setdefault(_first, []).insert(0, ("tag:yaml.org,2002:bool", _BOOL_12))


class _CaseDumper(yaml.SafeDumper):
    """SafeDumper that also quotes strings YAML 1.2 would read as numbers ('1e3'), so csph reads back what it wrote."""


_CaseDumper.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeDumper.yaml_implicit_resolvers.items()}
for _first in "-+0123456789.":
    _CaseDumper.yaml_implicit_resolvers.setdefault(_first, []).insert(0, ("tag:yaml.org,2002:float", _FLOAT_12))


# A case is a few hundred YAML values nested a few levels deep. Aliases (*name) may repeat a part, but
# nested ones multiply: nine lines of them (the "billion laughs") expand to 387 million values. Text
# beyond these limits is refused before it is expanded.
MAX_EXPANDED_VALUES = 100_000
MAX_NESTING = 50


class YamlLimitError(yaml.YAMLError):
    """YAML beyond what a case can hold: too many values once its aliases are expanded, or nested too deeply."""

    def __init__(self, problem: str, node, path: tuple = ()):
        self.problem = problem
        self.problem_mark = node.start_mark
        self.path = path
        super().__init__(problem)


def expanded_size(node, _memo: dict | None = None, _active: set | None = None, _depth: int = 0) -> int:
    """How many values (scalars, lists and mappings) a YAML node holds once its aliases are expanded,
    counted without expanding them: a node repeated by aliases is counted once and multiplied. Raises
    YamlLimitError where lists and mappings nest more than MAX_NESTING deep."""
    memo = {} if _memo is None else _memo
    active = set() if _active is None else _active
    key = id(node)
    if key in memo:
        return memo[key]
    if key in active:  # a recursive alias, reported by the builder
        return 1
    size = 1
    if isinstance(node, (yaml.SequenceNode, yaml.MappingNode)):
        if _depth >= MAX_NESTING:
            raise YamlLimitError(f"lists and mappings nest more than {MAX_NESTING} levels deep here (a case nests "
                                 f"them a few levels); check the brackets", node)
        active.add(key)
        children = node.value if isinstance(node, yaml.SequenceNode) else [n for pair in node.value for n in pair]
        for child in children:
            size += expanded_size(child, memo, active, _depth + 1)
        active.discard(key)
    memo[key] = size
    return size


def _check_expansion(node) -> None:
    """Raise YamlLimitError if `node` nests too deeply or expands beyond the limit; the latter located at
    the entry of the top-level mapping (or list) that expands most."""
    memo: dict = {}
    size = expanded_size(node, memo)
    if size <= MAX_EXPANDED_VALUES:
        return
    where, path = node, ()
    if isinstance(node, yaml.MappingNode) and node.value:
        where = max(node.value, key=lambda pair: memo.get(id(pair[1]), 1))[0]
        path = (str(where.value),) if isinstance(where, yaml.ScalarNode) else ()
    elif isinstance(node, yaml.SequenceNode) and node.value:
        index = max(range(len(node.value)), key=lambda k: memo.get(id(node.value[k]), 1))
        where, path = node.value[index], (index,)
    raise YamlLimitError(f"the YAML's aliases (*name) expand to {size:,} values, more than the "
                         f"{MAX_EXPANDED_VALUES:,} a case may hold (a case needs a few hundred); write the repeated "
                         f"parts out, or nest aliases less deeply", where, path)


def parse_yaml_value(text: str) -> Any:
    """A YAML value (as given to --set) read with the case loader: '1e-3' -> 0.001, '[+z]' -> ['+z']."""
    loader = CaseLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


# ---------------------------------------------------------------------------------------------
# formatting helpers


def dotted(path: Sequence) -> str:
    """('walls', 0, 'min') -> 'walls.0.min'; () -> '<case>'."""
    return ".".join(str(p) for p in path) if path else "(top level)"


def format_value(value: Any, limit: int = 80) -> str:
    """A short YAML-like rendering of a value for messages."""
    text = _fmt(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def _fmt(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return repr(value)


_MISSING = object()


# ---------------------------------------------------------------------------------------------
# the loaded case


@dataclass(frozen=True)
class LoadedCase:
    """A validated case with where each of its values came from."""

    case: Case
    source: Path
    overrides: tuple[str, ...]
    data: dict
    _marks: dict = field(default_factory=dict, repr=False, compare=False)
    _key_marks: dict = field(default_factory=dict, repr=False, compare=False)
    _override_paths: tuple = field(default=(), repr=False, compare=False)
    _name: str = field(default="", repr=False, compare=False)

    @property
    def name(self) -> str:
        """The file name as the user gave it (used in every message)."""
        return self._name or str(self.source)

    def location(self, path: Sequence = (), *, nearest: bool = False, key: bool = False) -> str:
        """'file:line:col' of the value at `path`, '--set path' for an overridden one, else the file name.

        nearest: for a path not in the file (a default), give the location of its closest parent.
        key: point at the key rather than at the value (for unknown keys).
        """
        return _location(self.name, self._marks, self._key_marks, self._override_paths, tuple(path), nearest, key)

    def problem(self, path: Sequence, message: str, value: Any = _MISSING, *, nearest: bool = True) -> str:
        """One formatted problem line: 'location: dotted.path: message (got value)'."""
        return _problem(self.location(path, nearest=nearest), tuple(path), message, value)

    def locate(self, messages: Sequence[str]) -> list[str]:
        """Messages of the form 'dotted.path: text' (from the scene builder, which sees only the Case)
        given this case's 'file:line:col:' location of that path; others prefixed with the file name."""
        out = []
        for m in messages:
            match = re.match(r"^([a-z_]+(?:\.[a-z0-9_]+)*): (.*)$", m, re.S)
            if match:
                path = tuple(int(k) if k.isdigit() else k for k in match.group(1).split("."))
                out.append(self.problem(path, match.group(2)))
            else:
                out.append(f"{self.name}: {m}")
        return out

    def resolved_yaml(self) -> str:
        """The resolved case (overrides applied, defaults filled in) as YAML that loads back to an equal Case."""
        header = [f"# Resolved case written by csph {__version__} from {self.name}"]
        if self.overrides:
            header.append("# overrides: " + " ".join(f"--set {o}" for o in self.overrides))
        else:
            header.append("# overrides: none")
        body = yaml.dump(
            self.case.model_dump(mode="json", exclude_none=True),
            Dumper=_CaseDumper,
            sort_keys=False,
            default_flow_style=None,
            allow_unicode=True,
            width=100,
        )
        return "\n".join(header) + "\n" + body


def _is_prefix(prefix: tuple, path: tuple) -> bool:
    return len(prefix) <= len(path) and path[: len(prefix)] == prefix


def _location(name, marks, key_marks, override_paths, path, nearest, key) -> str:
    for op in override_paths:
        if _is_prefix(op, path):
            return f"--set {dotted(op)}"
    probe = path
    while True:
        mark = None
        if key and probe == path and probe in key_marks:
            mark = key_marks[probe]
        elif probe in marks:
            mark = marks[probe]
        if mark is not None:
            return f"{name}:{mark[0]}:{mark[1]}"
        if not nearest or not probe:
            return name
        probe = probe[:-1]
        for op in override_paths:
            if _is_prefix(op, probe):
                return f"--set {dotted(op)}"


def _problem(location: str, path: tuple, message: str, value: Any = _MISSING) -> str:
    # '--set time.end: ...' names the path once; 'case.yaml:3:5: time.end: ...' and '--set time: time.end: ...'
    head = location if location == f"--set {dotted(path)}" else f"{location}: {dotted(path)}"
    line = f"{head}: {message}"
    if value is not _MISSING and "(got " not in message:
        line += f" (got {format_value(value)})"
    return line


# ---------------------------------------------------------------------------------------------
# YAML nodes -> python objects, with marks


class _Builder:
    def __init__(self, loader: CaseLoader, name: str):
        self.loader = loader
        self.name = name
        self.marks: dict[tuple, tuple[int, int]] = {}
        self.key_marks: dict[tuple, tuple[int, int]] = {}
        self.errors: list[str] = []
        self._active: set[int] = set()

    @staticmethod
    def _mk(mark) -> tuple[int, int]:
        return (mark.line + 1, mark.column + 1)

    def _err(self, node, path, message):
        line, col = self._mk(node.start_mark)
        self.errors.append(f"{self.name}:{line}:{col}: {dotted(path)}: {message}")

    def build(self, node, path: tuple = (), key_node=None):
        # collections are located at their key ("particles:"), scalars at their value
        if key_node is not None and isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            self.marks[path] = self._mk(key_node.start_mark)
        else:
            self.marks[path] = self._mk(node.start_mark)
        if id(node) in self._active:
            self._err(node, path, "recursive YAML alias")
            return None
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.loader.construct_object(node, deep=True)
            except yaml.YAMLError as e:
                self._err(node, path, f"cannot read value: {getattr(e, 'problem', e)}")
                return None
        self._active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return [self.build(item, path + (i,)) for i, item in enumerate(node.value)]
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node, path)
        finally:
            self._active.discard(id(node))
        self._err(node, path, "unsupported YAML node")
        return None

    def _pairs(self, node, path):
        """Key/value node pairs with YAML merge keys (<<) expanded, explicit keys winning."""
        merged, own = [], []
        for knode, vnode in node.value:
            if knode.tag == "tag:yaml.org,2002:merge":
                sources = vnode.value if isinstance(vnode, yaml.SequenceNode) else [vnode]
                for src in sources:
                    if isinstance(src, yaml.MappingNode):
                        merged.extend(self._pairs(src, path))
                    else:
                        self._err(src, path, "a merge key (<<) needs a mapping or a list of mappings")
            else:
                own.append((knode, vnode, False))
        return [(k, v, True) for k, v, *_ in merged] + own

    def _mapping(self, node, path):
        out: dict = {}
        explicit: dict[str, int] = {}
        for knode, vnode, from_merge in self._pairs(node, path):
            if not isinstance(knode, yaml.ScalarNode):
                self._err(knode, path, "a key must be a plain name, not a list or mapping")
                continue
            try:
                key = self.loader.construct_object(knode)
            except yaml.YAMLError:
                key = str(knode.value)
            if not isinstance(key, str):
                key = str(knode.value)
            if from_merge:
                if key in out:
                    continue  # the first merged source wins
            elif key in explicit:
                self._err(knode, path + (key,), f"duplicate key (first given on line {explicit[key]})")
                continue
            else:
                explicit[key] = knode.start_mark.line + 1
            self.key_marks[path + (key,)] = self._mk(knode.start_mark)
            out[key] = self.build(vnode, path + (key,), key_node=knode)
        return out


def _yaml_error_line(name: str, err: yaml.YAMLError, prefix: str = "malformed YAML") -> str:
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    context = getattr(err, "context", None)
    context_mark = getattr(err, "context_mark", None)
    where = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark is not None else name
    text = f"{where}: {prefix}: {problem}"
    if context:
        text += f" ({context}"
        if context_mark is not None:
            text += f" at line {context_mark.line + 1}, column {context_mark.column + 1}"
        text += ")"
    return text


_TOO_DEEP = ("the YAML nests lists and mappings too deeply for a case (a case nests them a few levels); "
             "check the brackets")


def _compose(text: str, name: str):
    """Parse YAML text into plain python data plus marks; raise CaseError on malformed YAML."""
    try:
        return _compose_checked(text, name)
    except RecursionError:
        raise CaseError([f"{name}: {_TOO_DEEP}"]) from None


def _compose_checked(text: str, name: str):
    loader = CaseLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except yaml.YAMLError as e:
            raise CaseError([_yaml_error_line(name, e)]) from None
        if node is None:
            raise CaseError([f"{name}:1:1: the case file is empty; it must be a mapping of sections like 'name: ...'"])
        try:
            _check_expansion(node)
        except YamlLimitError as e:
            mark = e.problem_mark
            where = f"{dotted(e.path)}: " if e.path else ""
            raise CaseError([f"{name}:{mark.line + 1}:{mark.column + 1}: {where}{e.problem}"]) from None
        builder = _Builder(loader, name)
        data = builder.build(node)
        if builder.errors:
            raise CaseError(builder.errors)
        if not isinstance(data, dict):
            line, col = builder.marks[()]
            raise CaseError(
                [
                    f"{name}:{line}:{col}: (top level): the case must be a mapping of sections "
                    f"(name, dimension, particles, ...) (got {format_value(data)})"
                ]
            )
        return data, builder.marks, builder.key_marks
    finally:
        loader.dispose()


# ---------------------------------------------------------------------------------------------
# the schema as a tree, for overrides and for mapping pydantic locations back to YAML paths


def _unwrap(ann) -> tuple:
    """Classify an annotation: ('model', cls) | ('list', item) | ('union', {tag: cls}, key) | ('scalar', ann)."""
    discriminator = None
    while typing.get_origin(ann) is typing.Annotated:
        args = typing.get_args(ann)
        for meta in args[1:]:
            d = getattr(meta, "discriminator", None)
            if isinstance(d, str):
                discriminator = d
        ann = args[0]
    origin = typing.get_origin(ann)
    if origin in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(ann) if a is not type(None)]
        if len(members) == 1:
            inner = _unwrap(members[0])
            return inner
        if discriminator is None:
            models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
            for key in ("type", "model"):  # the tags of the schema's discriminated unions
                if len(models) == len(members) and all(key in m.model_fields for m in models):
                    discriminator = key
                    break
        if discriminator is not None:
            tags = {}
            for m in members:
                for tag in typing.get_args(m.model_fields[discriminator].annotation):
                    tags[tag] = m
            return ("union", tags, discriminator)
        return ("scalar", ann)
    if origin in (list, tuple):
        args = typing.get_args(ann)
        return ("list", args[0] if args else Any)
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ("model", ann)
    return ("scalar", ann)


def _model_keys(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def _map_loc(loc: tuple) -> tuple[tuple, bool, type[BaseModel] | None]:
    """A pydantic error location as the YAML path, dropping the tags pydantic inserts for unions.

    Returns (path, whether member tags of a scalar union were dropped, the model holding the last key).
    """
    out: list = []
    kind: tuple = ("model", Case)
    dropped = False
    parent_model = None
    for el in loc:
        if kind[0] == "union":
            if isinstance(el, str) and el in kind[1]:
                kind = ("model", kind[1][el])  # the tag of a discriminated union: not a YAML key
                continue
            kind = ("unknown",)
        if kind[0] == "model":
            parent_model = kind[1]
            out.append(el)
            f = kind[1].model_fields.get(el) if isinstance(el, str) else None
            kind = _unwrap(f.annotation) if f is not None else ("unknown",)
        elif kind[0] == "list":
            out.append(el)
            kind = _unwrap(kind[1]) if isinstance(el, int) else ("unknown",)
        elif kind[0] == "scalar":
            if isinstance(el, int):
                out.append(el)
            else:
                dropped = True  # a member tag of a scalar union like int | Literal['auto']
        else:
            out.append(el)
    return tuple(out), dropped, parent_model


def _suggest(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


def _get(data, path):
    cur = data
    for p in path:
        try:
            cur = cur[p]
        except (KeyError, IndexError, TypeError):
            return _MISSING
    return cur


def _validation_problems(err: ValidationError, data: dict, loc_of) -> list[str]:
    """One line per pydantic error, located in the YAML (or at its --set)."""
    grouped: dict[tuple, dict] = {}
    order: list[tuple] = []
    for e in err.errors(include_url=False):
        path, dropped, parent_model = _map_loc(tuple(e["loc"]))
        etype = e["type"]
        msg = e["msg"]
        value: Any = e.get("input", _MISSING)
        at_key = False
        locate = path
        if etype == "missing":
            f = parent_model.model_fields.get(path[-1]) if parent_model is not None and path else None
            expected = (f.description or "").strip() if f is not None else ""
            msg = "missing required field" + (f": {expected}" if expected else "")
            value = _MISSING
            locate = path[:-1]
        elif etype == "extra_forbidden":
            allowed = _model_keys(parent_model) if parent_model is not None else []
            msg = f"unknown key; {_suggest(path[-1], allowed)}expected one of: {', '.join(allowed)}"
            # a section may explain a key it lacks but a sibling has (a polymer mode's, another model's)
            explain = getattr(parent_model, "unknown_key_message", None)
            special = explain(path[-1]) if explain is not None and isinstance(path[-1], str) else None
            if special:
                msg = special
            at_key = True
        elif etype == "union_tag_invalid":
            ctx = e.get("ctx", {})
            key = str(ctx.get("discriminator", "'type'")).strip("'")
            tags = str(ctx.get("expected_tags", "")).replace("'", "")
            path = path + (key,)
            locate = path
            value = ctx.get("tag", value)
            msg = f"unknown {key}; {_suggest(value, tags.split(', '))}expected one of: {tags}"
        elif etype == "union_tag_not_found":
            ctx = e.get("ctx", {})
            key = str(ctx.get("discriminator", "'type'")).strip("'")
            kind = _kind_at(path)
            tags = ", ".join(map(str, kind[1])) if kind[0] == "union" else ""
            if isinstance(value, dict):
                msg = f"missing key '{key}' that names the kind (expected one of: {tags})"
                value = _MISSING
            else:
                msg = f"must be a mapping with a '{key}' key (one of: {tags})"
        elif etype in ("model_type", "model_attributes_type", "dict_type"):
            kind = _kind_at(path)
            keys = _model_keys(kind[1]) if kind[0] == "model" else []
            msg = "must be a mapping" + (f" with keys from: {', '.join(keys)}" if keys else "")
        else:
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, ") :]
            msg = msg.replace("Input should be", "must be")
            msg = msg.replace("List should have", "must have")
            msg = msg.replace(" items after validation", " entries").replace(" item after validation", " entry")
            msg = msg.replace("String should have", "must have")
            if etype in _BOUND_ERRORS:
                bound = e.get("ctx", {}).get(_BOUND_ERRORS[etype][0])
                if isinstance(bound, (int, float)):
                    msg = f"must be {_BOUND_ERRORS[etype][1]} {bound:.6g}"
                if parent_model is not None and path and isinstance(path[-1], str):
                    msg += _range_text(path[-1], parent_model.model_fields.get(path[-1]))
        if value is not _MISSING:
            actual = _get(data, path)
            if actual is not _MISSING and not isinstance(actual, (dict, list)):
                value = actual
        key = path
        if key in grouped and (dropped or grouped[key]["dropped"]) and grouped[key]["type"] != "missing":
            if msg not in grouped[key]["msgs"]:
                grouped[key]["msgs"].append(msg)
            continue
        if key in grouped:
            key = key + (len(order),)  # keep distinct errors at one path
        grouped[key] = {
            "path": path,
            "locate": locate,
            "msgs": [msg],
            "value": value,
            "dropped": dropped,
            "type": etype,
            "at_key": at_key,
        }
        order.append(key)
    lines = []
    for key in order:
        g = grouped[key]
        location = loc_of(g["locate"], g["at_key"])
        lines.append((_sort_key(location), _problem(location, g["path"], ", or ".join(g["msgs"]), g["value"])))
    lines.sort(key=lambda item: item[0])
    return [line for _, line in lines]


_BOUND_ERRORS = {  # pydantic's error type: (its context key, the words)
    "greater_than": ("gt", "greater than"),
    "greater_than_equal": ("ge", "greater than or equal to"),
    "less_than": ("lt", "less than"),
    "less_than_equal": ("le", "less than or equal to"),
}


def _range_text(name: str, field) -> str:
    """'; its range is 0.001 <= density <= 100000 kg/m^3' for a field bounded on both sides, else ''."""
    if field is None:
        return ""
    lower = upper = None
    for m in field.metadata:
        for attr, sign in (("gt", "<"), ("ge", "<=")):
            if getattr(m, attr, None) is not None:
                lower = f"{getattr(m, attr):.6g} {sign} "
        for attr, sign in (("lt", "<"), ("le", "<=")):
            if getattr(m, attr, None) is not None:
                upper = f" {sign} {getattr(m, attr):.6g}"
    if lower is None or upper is None:
        return ""
    unit = re.search(r"\[([^\]]+)\]", field.description or "")
    unit = f" {unit.group(1)}" if unit and unit.group(1) != "-" else ""
    return f"; its range is {lower}{name}{upper}{unit}"


def _sort_key(location: str) -> tuple:
    """File lines in order, then --set problems."""
    if location.startswith("--set "):
        return (1, 0, 0)
    head, _, col = location.rpartition(":")
    head, _, line = head.rpartition(":")
    if line.isdigit() and col.isdigit():
        return (0, int(line), int(col))
    return (0, 0, 0)


def _kind_at(path: tuple) -> tuple:
    kind: tuple = ("model", Case)
    for el in path:
        if kind[0] == "model" and isinstance(el, str) and el in kind[1].model_fields:
            kind = _unwrap(kind[1].model_fields[el].annotation)
        elif kind[0] == "list" and isinstance(el, int):
            kind = _unwrap(kind[1])
        else:
            return ("unknown",)
    return kind


# ---------------------------------------------------------------------------------------------
# --set overrides


def _parse_override(text: str) -> tuple[tuple, Any]:
    if "=" not in text:
        raise CaseError([f"--set {text}: expected dotted.path=value, e.g. --set time.end=0.5"])
    raw_key, raw_value = text.split("=", 1)
    raw_key = raw_key.strip()
    segments = raw_key.split(".")
    if not raw_key or any(not s.strip() for s in segments):
        raise CaseError([f"--set {text}: expected dotted.path=value, e.g. --set time.end=0.5 (got path {raw_key!r})"])
    path = tuple(int(s) if s.strip().isdigit() else s.strip() for s in segments)
    try:
        value = parse_yaml_value(raw_value)
    except YamlLimitError as e:
        raise CaseError([f"--set {raw_key}: {e.problem}"]) from None
    except RecursionError:
        raise CaseError([f"--set {raw_key}: {_TOO_DEEP}"]) from None
    except yaml.YAMLError as e:
        problem = getattr(e, "problem", None) or str(e)
        raise CaseError([f"--set {raw_key}: malformed YAML value: {problem} (got {raw_value!r})"]) from None
    return path, value


def _apply_override(data: dict, path: tuple, value: Any) -> None:
    """Set data[path] = value, after checking the path against the schema."""
    where = f"--set {dotted(path)}"
    kind: tuple = ("model", Case)
    cur: Any = data
    for i, seg in enumerate(path):
        here = dotted(path[:i]) if i else "the top level"
        last = i == len(path) - 1
        if kind[0] == "union":
            tag = cur.get(kind[2]) if isinstance(cur, dict) else None
            # the member the data names; a null or empty value of another member's key is let through (it says
            # there is none: fluid.modes=[] on a case an earlier --set made Newtonian), and the schema judges it
            clearing = last and (value is None or value == []) and not (
                tag in kind[1] and isinstance(seg, str) and seg in kind[1][tag].model_fields)
            if tag in kind[1] and not clearing:
                kind = ("model", kind[1][tag])
            else:
                keys = sorted({k for m in kind[1].values() for k in m.model_fields})
                if not isinstance(seg, str) or seg not in keys:
                    raise CaseError([f"{where}: no key '{seg}' in {here} (expected one of: {', '.join(keys)})"])
                kind = ("unknown",)
        if kind[0] == "model":
            model = kind[1]
            if not isinstance(seg, str) or seg not in model.model_fields:
                keys = _model_keys(model)
                raise CaseError(
                    [f"{where}: no key '{seg}' in {here}; {_suggest(seg, keys)}expected one of: {', '.join(keys)}"]
                )
            kind = _unwrap(model.model_fields[seg].annotation)
            if kind[0] == "scalar" and not last:
                raise CaseError([f"{where}: {dotted(path[: i + 1])} is a single value; it has no key '{path[i + 1]}'"])
        elif kind[0] == "list":
            if not isinstance(seg, int):
                raise CaseError([f"{where}: {here} is a list; expected an integer index there (got '{seg}')"])
            n = len(cur) if isinstance(cur, list) else 0
            if seg >= n:
                raise CaseError(
                    [f"{where}: {here} has {n} entries, so index {seg} does not exist (valid: 0..{n - 1})"
                     if n else f"{where}: {here} has no entries, so index {seg} does not exist"]
                )
            kind = _unwrap(kind[1])
            if kind[0] == "scalar" and not last:
                raise CaseError([f"{where}: {dotted(path[: i + 1])} is a single value; it has no key '{path[i + 1]}'"])
        elif kind[0] == "scalar":
            raise CaseError([f"{where}: {here} is a single value, it has no key '{seg}'"])
        # descend in the data
        if isinstance(seg, int):
            if last:
                cur[seg] = value
                return
            nxt = cur[seg]
        else:
            if not isinstance(cur, dict):
                raise CaseError([f"{where}: {here} is {format_value(cur)}, not a mapping; set it as a whole instead"])
            if last:
                cur[seg] = value
                return
            nxt = cur.get(seg)
            if nxt is None:
                if kind[0] == "list":
                    raise CaseError(
                        [f"{where}: {dotted(path[: i + 1])} has no entries, so index {path[i + 1]} does not exist"]
                    )
                nxt = cur[seg] = {}
        if not isinstance(nxt, (dict, list)):
            raise CaseError(
                [f"{where}: {dotted(path[: i + 1])} is {format_value(nxt)}, not a mapping; set it as a whole instead"]
            )
        cur = nxt


# ---------------------------------------------------------------------------------------------
# entry points


def _resolve_files(data, folder: Path) -> None:
    """Make the relative paths of files a case names (STL moulds) relative to the case file's folder, and
    absolute, so that the resolved case written into a run folder still finds them."""
    walls = data.get("walls") if isinstance(data, dict) else None
    if not isinstance(walls, list):
        return
    for wall in walls:
        if isinstance(wall, dict) and wall.get("type") == "stl" and isinstance(wall.get("file"), str):
            path = Path(wall["file"]).expanduser()
            if not path.is_absolute():
                wall["file"] = str((folder / path).resolve())


def load_case_text(text: str, source: str | Path = "case.yaml", overrides: Sequence[str] = ()) -> LoadedCase:
    """Load a case from YAML text; `source` names it in messages."""
    name = str(source)
    data, marks, key_marks = _compose(text, name)
    override_paths: list[tuple] = []
    errors: list[str] = []
    for text_ in overrides:
        try:
            path, value = _parse_override(text_)
            _apply_override(data, path, value)
        except CaseError as e:
            errors.extend(e.messages)
            continue
        # a later override of a parent replaces the earlier child one
        override_paths = [p for p in override_paths if not _is_prefix(path, p)]
        override_paths.append(path)
    ops = tuple(sorted(override_paths, key=len, reverse=True))

    def loc_of(path: tuple, at_key: bool) -> str:
        return _location(name, marks, key_marks, ops, path, True, at_key)

    _resolve_files(data, Path(source).parent)
    try:
        case = Case.model_validate(data)
    except ValidationError as e:
        raise CaseError(_validation_problems(e, data, loc_of) + errors) from None
    if errors:  # overrides that could not be applied
        raise CaseError(errors)
    return LoadedCase(
        case=case,
        source=Path(source),
        overrides=tuple(overrides),
        data=data,
        _marks=marks,
        _key_marks=key_marks,
        _override_paths=ops,
        _name=name,
    )


def load_case(path: str | Path, overrides: Sequence[str] = ()) -> LoadedCase:
    """Read, override and validate a case file; raise CaseError listing every problem."""
    name = str(path)
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise CaseError([f"{name}: case file not found"]) from None
    except IsADirectoryError:
        raise CaseError([f"{name}: is a folder, not a case file"]) from None
    except OSError as e:
        raise CaseError([f"{name}: cannot read the case file: {e.strerror or e}"]) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise CaseError([f"{name}: the case file is not UTF-8 text (byte {e.start} cannot be decoded)"]) from None
    return load_case_text(text, path, overrides)
