"""Input values that remember where they came from (file:line), and a typed field reader that reports
every problem as `file:line: field: what is wrong (allowed: ...)`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import yaml

from rctfc import inputfile
from rctfc.errors import InputError

MISSING: Any = object()


@dataclass
class Val:
    """A value from an input file: dict[str, Val], list[Val] or a scalar, with its location."""

    v: Any
    where: str  # "path:line" (or "path: item" for non-YAML sources)


class Problems:
    """Collected one-line problem messages."""

    def __init__(self) -> None:
        self.items: list[str] = []

    def add(self, where: str, field: str, what: str, allowed: str | None = None) -> None:
        msg = f"{where}: {field}: {what}" if field else f"{where}: {what}"
        self.items.append(msg + (f" (allowed: {allowed})" if allowed else ""))

    def __len__(self) -> int:
        return len(self.items)


_constructor = yaml.constructor.SafeConstructor()


def parse_yaml(text: str, path: str, problems: Problems) -> Val | None:
    """YAML text to a Val tree with 1-based line numbers (yaml.compose node marks)."""
    try:
        node = inputfile.compose(text, path)
    except InputError as e:
        problems.items.append(str(e))
        return None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark is not None else 1
        problems.add(f"{path}:{line}", "", f"malformed YAML: {e.problem or e.context}", "YAML 1.1 syntax")
        return None
    except yaml.YAMLError as e:
        problems.add(f"{path}:1", "", f"malformed YAML: {str(e).splitlines()[0]}", "YAML 1.1 syntax")
        return None
    if node is None:
        problems.add(f"{path}:1", "", "empty file", "a mission mapping with version, frame, units, segments")
        return None
    return _from_node(node, path, problems, "")


def _from_node(node: yaml.Node, path: str, problems: Problems, field: str) -> Val:
    where = f"{path}:{node.start_mark.line + 1}"
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Val] = {}
        for knode, vnode in node.value:
            kwhere = f"{path}:{knode.start_mark.line + 1}"
            if not isinstance(knode, yaml.ScalarNode) or knode.tag != "tag:yaml.org,2002:str":
                problems.add(kwhere, field, f"key {_scalar_text(knode)} is not a text key",
                             "plain names")
                continue
            sub = f"{field}.{knode.value}" if field else knode.value
            if knode.value in out:
                problems.add(kwhere, sub, "duplicate key", "each key once")
                continue
            out[knode.value] = _from_node(vnode, path, problems, sub)
        return Val(out, where)
    if isinstance(node, yaml.SequenceNode):
        return Val([_from_node(n, path, problems, f"{field}[{i}]") for i, n in enumerate(node.value)], where)
    try:
        return Val(_constructor.construct_object(node), where)
    except yaml.YAMLError as e:
        problems.add(where, field, f"bad value: {str(e).splitlines()[0]}", "plain YAML scalars")
        return Val(None, where)


def _scalar_text(node: yaml.Node) -> str:
    return repr(node.value) if isinstance(node, yaml.ScalarNode) else f"of type {node.id}"


def from_python(obj: Any, where: str) -> Val:
    """Wrap plain Python data (e.g. built by an importer) as a Val tree, every node at `where`.
    A dict may carry a '__where__' entry that overrides the location for itself and its children."""
    if isinstance(obj, dict):
        w = obj.get("__where__", where)
        return Val({k: from_python(v, w) for k, v in obj.items() if k != "__where__"}, w)
    if isinstance(obj, (list, tuple)):
        return Val([from_python(v, where) for v in obj], where)
    return Val(obj, where)


def type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if v is None:
        return "empty (null)"
    return {int: "an integer", float: "a number", str: "text", dict: "a mapping", list: "a list"}.get(
        type(v), type(v).__name__)


class Reader:
    """Typed access to one mapping; each failed read records a problem and returns None."""

    def __init__(self, m: Val, prefix: str, problems: Problems):
        self.m = m
        self.prefix = prefix
        self.problems = problems
        self._n0 = len(problems)
        self.ok = isinstance(m.v, dict)
        self.d: dict[str, Val] = m.v if self.ok else {}
        if not self.ok:
            problems.add(m.where, prefix or "(top level)", f"is {type_name(m.v)}", "a mapping of key: value")

    def failed(self) -> bool:
        """True when any problem was recorded since this reader was made."""
        return len(self.problems) > self._n0

    def field(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def bad(self, key: str, what: str, allowed: str | None = None) -> None:
        where = self.d[key].where if key in self.d else self.m.where
        self.problems.add(where, self.field(key), what, allowed)

    def has(self, key: str) -> bool:
        return key in self.d

    def check_keys(self, allowed: list[str]) -> None:
        for k, val in self.d.items():
            if k not in allowed:
                self.problems.add(val.where, self.field(k), "unknown key", ", ".join(allowed))

    def exclusive(self, keys: list[str], required: bool) -> str | None:
        """The one key of `keys` present; a problem if several (or none when required)."""
        present = [k for k in keys if k in self.d]
        if len(present) > 1:
            self.bad(present[1], f"conflicts with {present[0]}", f"one of {', '.join(keys)}")
            return None
        if not present:
            if required:
                self.problems.add(self.m.where, self.field(keys[0]), "missing", f"one of {', '.join(keys)}")
            return None
        return present[0]

    def number(self, key: str, default: Any = MISSING, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, unit: str = "") -> float | None:
        if key not in self.d:
            if default is MISSING:
                self.problems.add(self.m.where, self.field(key), "missing", f"a number{_unit(unit)}")
            return default if default is not MISSING else None
        return self._num(self.d[key], self.field(key), lo, hi, lo_open, unit)

    def _num(self, val: Val, field: str, lo: float | None, hi: float | None, lo_open: bool,
             unit: str) -> float | None:
        v = val.v
        rng = _range(lo, hi, lo_open) + _unit(unit)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.problems.add(val.where, field, f"is {type_name(v)} ({v!r})", f"a number{rng}")
            return None
        x = float(v)
        if not math.isfinite(x):
            self.problems.add(val.where, field, f"is {v!r}", f"a finite number{rng}")
            return None
        if (lo is not None and (x < lo or (lo_open and x == lo))) or (hi is not None and x > hi):
            self.problems.add(val.where, field, f"{v!r} is out of range", f"a number{rng}")
            return None
        return x

    def numbers(self, key: str, n: int | None = None, lo: float | None = None, lo_open: bool = False,
                scalar_ok: bool = False, unit: str = "", default: Any = MISSING) -> list[float] | None:
        """A list of numbers (length n if given); a scalar is repeated n times when scalar_ok."""
        if key not in self.d:
            if default is MISSING:
                self.problems.add(self.m.where, self.field(key), "missing", _list_desc(n, scalar_ok) + _unit(unit))
            return default if default is not MISSING else None
        val = self.d[key]
        if scalar_ok and not isinstance(val.v, list) and n is not None:
            x = self._num(val, self.field(key), lo, None, lo_open, unit)
            return None if x is None else [x] * n
        if not isinstance(val.v, list) or (n is not None and len(val.v) != n) or not val.v:
            got = f"a list of {len(val.v)}" if isinstance(val.v, list) else f"{type_name(val.v)} ({val.v!r})"
            self.problems.add(val.where, self.field(key), f"is {got}", _list_desc(n, scalar_ok) + _unit(unit))
            return None
        out = [self._num(item, f"{self.field(key)}[{i}]", lo, None, lo_open, unit) for i, item in enumerate(val.v)]
        return None if any(x is None for x in out) else out  # type: ignore[return-value]

    def points(self, key: str, max_n: int) -> list[tuple[float, float, float]] | None:
        """A non-empty list of at most max_n [north, east, down] positions (m)."""
        if key not in self.d:
            self.problems.add(self.m.where, self.field(key), "missing", "a list of [north, east, down] in m")
            return None
        val = self.d[key]
        if not isinstance(val.v, list) or not val.v:
            self.problems.add(val.where, self.field(key), f"is {type_name(val.v)}",
                              "a non-empty list of [north, east, down] in m")
            return None
        if len(val.v) > max_n:
            self.problems.add(val.where, self.field(key), f"has {len(val.v)} points",
                              f"at most {max_n} per waypoints segment; split it into several segments")
            return None
        out = []
        for i, item in enumerate(val.v):
            sub = f"{self.field(key)}[{i}]"
            if not isinstance(item.v, list) or len(item.v) != 3:
                got = f"a list of {len(item.v)}" if isinstance(item.v, list) else type_name(item.v)
                self.problems.add(item.where, sub, f"is {got}", "[north, east, down] in m")
                out.append(None)
                continue
            xs = [self._num(x, f"{sub}[{j}]", None, None, False, "m") for j, x in enumerate(item.v)]
            out.append(None if any(x is None for x in xs) else tuple(xs))
        return None if any(p is None for p in out) else out  # type: ignore[return-value]

    def choice(self, key: str, options: list[Any], default: Any = MISSING) -> Any:
        allowed = ", ".join(str(o) for o in options)
        if key not in self.d:
            if default is MISSING:
                self.problems.add(self.m.where, self.field(key), "missing", allowed)
                return None
            return default
        v = self.d[key].v
        if v not in options or isinstance(v, bool) != any(isinstance(o, bool) for o in options):
            self.bad(key, f"is {v!r}", allowed)
            return None
        return v

    def text(self, key: str, default: Any = MISSING) -> str | None:
        if key not in self.d:
            if default is MISSING:
                self.problems.add(self.m.where, self.field(key), "missing", "text")
                return None
            return default
        v = self.d[key].v
        if not isinstance(v, str):
            self.bad(key, f"is {type_name(v)} ({v!r})", "text")
            return None
        return v

    def angle(self, base: str, default: Any = None, per_axis: bool = False) -> Any:
        """`<base>_deg` or `<base>_rad` (at most one), returned in radians (a list of 3 when per_axis)."""
        key = self.exclusive([f"{base}_deg", f"{base}_rad"], required=False)
        if key is None:
            return default
        scale = 1.0 if key.endswith("_rad") else math.pi / 180.0
        unit = "rad" if key.endswith("_rad") else "deg"
        if per_axis:
            xs = self.numbers(key, n=3, scalar_ok=True, unit=unit)
            return None if xs is None else [x * scale for x in xs]
        x = self.number(key, unit=unit)
        return None if x is None else x * scale


def _unit(unit: str) -> str:
    return f" in {unit}" if unit else ""


def _range(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f" <= {hi:g}"
    return f" {'>' if lo_open else '>='} {lo:g} and <= {hi:g}"


def _list_desc(n: int | None, scalar_ok: bool) -> str:
    base = f"a list of {n} numbers" if n else "a non-empty list of numbers"
    return base + (" or one number" if scalar_ok else "")
