"""Limits on input files (missions, scenarios): size, YAML aliases, nesting depth, expanded size.

A mission or scenario is a small hand-written file. Whatever arrives, loading must answer within a
second with one line `file:line: field: what is wrong (allowed: ...)` (exit 2), so:

- files above MAX_FILE_BYTES are refused before they are parsed (read at most one byte more, so a
  device or an endless pipe cannot stall the loader);
- YAML is composed by `BoundedLoader`, a `yaml.SafeLoader` whose composer counts alias uses (at most
  MAX_ALIASES) and nesting depth (at most MAX_DEPTH: PyYAML's composer recurses, so a deep file would
  otherwise end in a RecursionError);
- the tree with aliases expanded may hold at most MAX_NODES nodes (a "billion laughs" bomb or a
  self-referencing alias is refused without being expanded).
"""

from __future__ import annotations

from pathlib import Path

import yaml
from yaml.composer import ComposerError
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, SequenceNode

from rctfc.errors import InputError

MAX_FILE_BYTES = 1 << 20  # 1 MiB
MAX_ALIASES = 32  # uses of *alias in one file
MAX_DEPTH = 32  # nested mappings / lists
MAX_NODES = 100_000  # nodes of the tree with every alias expanded


class _LimitError(ComposerError):
    def __init__(self, field: str, what: str, allowed: str, mark) -> None:
        super().__init__(None, None, what, mark)
        self.field, self.what, self.allowed = field, what, allowed


class BoundedLoader(yaml.SafeLoader):
    """SafeLoader whose composer refuses too many aliases and too deep nesting (see module docstring)."""

    def __init__(self, stream) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):  # noqa: D102 - PyYAML hook
        if self.check_event(AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _LimitError("aliases", f"more than {MAX_ALIASES} uses of *alias",
                                  f"at most {MAX_ALIASES}; write the values out", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError("nesting", f"deeper than {MAX_DEPTH} levels of mappings and lists",
                                  f"at most {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def read_text(path: Path, shown: str, allowed: str) -> str:
    """The file's UTF-8 text; InputError (`shown: ...`) if unreadable, a directory, or above MAX_FILE_BYTES."""
    if path.is_dir():
        raise InputError(f"{shown}: is a directory (allowed: {allowed})")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise InputError(f"{shown}: cannot read: {e.strerror} (allowed: {allowed})") from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError(f"{shown}:1: size: the file is larger than {MAX_FILE_BYTES // 1024} KiB "
                         f"(allowed: at most {MAX_FILE_BYTES} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{shown}: not UTF-8 text (allowed: {allowed})") from None


def compose(text: str, shown: str) -> Node | None:
    """yaml.compose with the limits above. Limit breaches raise InputError `shown:line: field: ...`;
    YAML syntax errors propagate as yaml.YAMLError for the caller's own message."""
    if len(text) > MAX_FILE_BYTES:
        raise InputError(f"{shown}:1: text is longer than {MAX_FILE_BYTES} characters "
                         f"(allowed: at most {MAX_FILE_BYTES})")
    loader = BoundedLoader(text)
    try:
        root = loader.get_single_node()
    except _LimitError as e:
        raise InputError(f"{shown}:{e.problem_mark.line + 1}: {e.field}: {e.what} (allowed: {e.allowed})") from None
    finally:
        loader.dispose()
    if root is not None:
        _check_expanded_size(root, shown)
    return root


def _check_expanded_size(root: Node, shown: str) -> None:
    """Count nodes as a reader walking every alias would see them; stop at MAX_NODES (cycles included)."""
    count = 0
    stack = [root]
    while stack:
        node = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise InputError(f"{shown}:{node.start_mark.line + 1}: aliases: the file expands to more than "
                             f"{MAX_NODES} values (allowed: at most {MAX_NODES}; aliases are expanded)")
        if isinstance(node, SequenceNode):
            stack.extend(node.value)
        elif isinstance(node, MappingNode):
            for k, v in node.value:
                stack.append(k)
                stack.append(v)
