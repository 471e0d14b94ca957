"""Strict YAML 1.2 reading (and writing) of scenario and sweep files.

PyYAML implements YAML 1.1: ``1e-3`` is a string there, ``1:30`` is the integer 90,
``yes`` is true and duplicate keys silently keep the last value. This module resolves
plain scalars by the YAML 1.2 core schema instead, refuses duplicate keys and literals
outside the range of an int64 or a double, and bounds the input before any value is built:
its size, its nesting depth and its size after alias expansion (a "billion laughs" document
is refused, not expanded). Only the safe constructors are used (no Python objects).
"""

from __future__ import annotations

import math
import re
from typing import Any

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

MAX_INPUT_BYTES = 1_000_000
"""Largest scenario, sweep file or ``--set`` value read [bytes] (shipped files are < 4 kB)."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and sequences [levels] (a scenario needs 4)."""
MAX_NODES = 100_000
"""Most values a document may hold after alias expansion [-]."""
INT_MIN, INT_MAX = -(2**63), 2**63 - 1
"""Integer literals must fit an int64."""

_CORE_RESOLVERS = (
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
        "-+0123456789.",
    ),
)


class YAMLLimitError(yaml.YAMLError):
    """The document is too large, too deep or expands to too many values."""

    def __init__(self, problem: str, mark: Any = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark


def _install_core_schema(cls: type) -> None:
    cls.yaml_implicit_resolvers = {}
    for tag, pattern, first in _CORE_RESOLVERS:
        cls.add_implicit_resolver(tag, re.compile(pattern), list(first))


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema, duplicate-key refusal and size bounds."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise YAMLLimitError(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        if not isinstance(node, MappingNode):
            return super().construct_mapping(node, deep=deep)  # raises "expected a mapping node"
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:
                raise ConstructorError(None, None, "found an unhashable key", key_node.start_mark) from None
            if duplicate:
                raise ConstructorError(None, None, f"found duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: ScalarNode) -> int:
        text = str(self.construct_scalar(node))
        if text.startswith(("0o", "0x")):
            value = int(text[2:], 8 if text[1] == "o" else 16)
        elif re.fullmatch(r"[-+]?[0-9]+", text) and len(text) <= 20:
            value = int(text, 10)
        elif re.fullmatch(r"[-+]?[0-9]+", text):
            value = INT_MAX + 1
        else:  # an explicit !!int tag on something that is not an integer
            raise ConstructorError(None, None, f"{text[:40]!r} is not an integer", node.start_mark)
        if not INT_MIN <= value <= INT_MAX:
            raise ConstructorError(
                None, None, f"integer literal {text[:40]}... is out of range (int64)", node.start_mark
            )
        return value

    def construct_yaml_float(self, node: ScalarNode) -> float:
        text = str(self.construct_scalar(node))
        lowered = text.lower().lstrip("+-")
        try:
            value = float(text) if lowered not in (".inf", ".nan") else float(text.replace(".", "", 1))
        except ValueError:
            raise ConstructorError(None, None, f"{text[:40]!r} is not a number", node.start_mark) from None
        if math.isinf(value) and lowered != ".inf":
            raise ConstructorError(
                None, None, f"float literal {text[:40]} is outside the double range", node.start_mark
            )
        return value


StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
StrictLoader.add_constructor("tag:yaml.org,2002:float", StrictLoader.construct_yaml_float)
_install_core_schema(StrictLoader)


class StrictDumper(yaml.SafeDumper):
    """SafeDumper that quotes every string the YAML 1.2 core schema would read as another type."""


_install_core_schema(StrictDumper)


def _expanded_size(node: Node, memo: dict[int, int]) -> int:
    """Number of nodes of ``node`` with every alias expanded (memoised on shared nodes)."""
    key = id(node)
    if key not in memo:
        if isinstance(node, SequenceNode):
            children = node.value
        elif isinstance(node, MappingNode):
            children = [n for pair in node.value for n in pair]
        else:
            children = []
        memo[key] = 1 + sum(_expanded_size(child, memo) for child in children)
    return memo[key]


def load(text: str) -> Any:
    """Parse one YAML document by the rules of this module.

    Raises:
        yaml.YAMLError: syntax errors, duplicate keys, out-of-range literals and
            :class:`YAMLLimitError` (size, depth, alias expansion).
    """
    if len(text.encode("utf-8", "surrogatepass")) > MAX_INPUT_BYTES:
        raise YAMLLimitError(f"is larger than {MAX_INPUT_BYTES} bytes")
    loader = StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = _expanded_size(node, {})
        if size > MAX_NODES:
            raise YAMLLimitError(f"expands to more than {MAX_NODES} values through aliases", node.start_mark)
        try:
            return loader.construct_document(node)
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as err:
            # a safe constructor that chokes on an explicit tag (``!!timestamp x``, ``!!bool 7``)
            raise ConstructorError(
                None, None, f"cannot build a value ({type(err).__name__}: {str(err)[:60]})", None
            ) from None
    finally:
        loader.dispose()


def dump(data: Any) -> str:
    """YAML text of plain data that :func:`load` reads back to the same values."""
    return yaml.dump(data, Dumper=StrictDumper, sort_keys=False, allow_unicode=True)
