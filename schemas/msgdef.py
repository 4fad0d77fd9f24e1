"""Parse ROS 2 ``.msg`` text into field lists.

Only what the wire format needs is kept: field names, types, array shape and
bounds, and default values. Constants are parsed and kept apart (they are not on
the wire). ``wstring`` is not supported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: primitive type -> (struct code, size in bytes); the CDR alignment equals the size.
PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("?", 1),
    "byte": ("B", 1),
    "char": ("B", 1),
    "int8": ("b", 1),
    "uint8": ("B", 1),
    "int16": ("h", 2),
    "uint16": ("H", 2),
    "int32": ("i", 4),
    "uint32": ("I", 4),
    "int64": ("q", 8),
    "uint64": ("Q", 8),
    "float32": ("f", 4),
    "float64": ("d", 8),
}

_FIELD_RE = re.compile(
    r"^(?P<type>[A-Za-z_][\w/]*)"
    r"(?P<strbound><=\d+)?"
    r"(?P<array>\[(?P<bounded><=)?(?P<size>\d*)\])?"
    r"\s+(?P<name>[A-Za-z_]\w*)"
    r"(?:\s*=\s*(?P<const>.+?)|\s+(?P<default>.+?))?\s*$"
)


class MsgDefError(ValueError):
    """A ``.msg`` text that cannot be parsed; the message names the type and line."""


@dataclass(frozen=True, slots=True)
class FieldDef:
    """One field of a message.

    ``type`` is a primitive name, ``"string"``, or a full message type name
    (``"pkg/msg/Type"``). ``array_size`` is ``None`` for a scalar, ``0`` for an
    unbounded or bounded sequence, ``N`` for a fixed array ``T[N]``.
    """

    name: str
    type: str
    array_size: int | None = None
    sequence_bound: int | None = None
    string_bound: int | None = None
    default: str | None = None

    @property
    def is_array(self) -> bool:
        return self.array_size is not None

    @property
    def is_sequence(self) -> bool:
        """Variable length (``T[]`` or ``T[<=N]``): a uint32 count precedes the elements."""
        return self.array_size == 0

    @property
    def is_primitive(self) -> bool:
        return self.type in PRIMITIVES

    @property
    def is_message(self) -> bool:
        return "/" in self.type


@dataclass(frozen=True, slots=True)
class MessageDef:
    """A parsed message type: its full name (``"pkg/msg/Type"``), fields and constants."""

    name: str
    fields: tuple[FieldDef, ...]
    constants: tuple[tuple[str, str, str], ...] = ()

    @property
    def package(self) -> str:
        return self.name.split("/")[0]

    def dependencies(self) -> tuple[str, ...]:
        """Full names of the message types this one's fields use directly, in field order."""
        seen: dict[str, None] = {}
        for f in self.fields:
            if f.is_message:
                seen.setdefault(f.type)
        return tuple(seen)


def normalize_type_name(name: str) -> str:
    """``"pkg/Type"`` or ``"pkg/msg/Type"`` -> ``"pkg/msg/Type"``.

    Raises ``ValueError`` for anything else.
    """
    parts = name.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg" and parts[0] and parts[2]:
        return name
    raise ValueError(f"{name!r} is not a message type name; write it as 'pkg/msg/Type'")


def short_type_name(name: str) -> str:
    """``"pkg/msg/Type"`` -> ``"pkg/Type"`` (the form used in ``MSG:`` lines)."""
    pkg, _, typ = normalize_type_name(name).split("/")
    return f"{pkg}/{typ}"


def _resolve(type_token: str, package: str) -> str:
    if type_token in PRIMITIVES or type_token == "string":
        return type_token
    if type_token == "wstring":
        raise ValueError("wstring is not supported")
    if type_token in ("time", "duration"):  # ROS 1 spellings, seen in old definitions
        return f"builtin_interfaces/msg/{type_token.capitalize()}"
    if "/" in type_token:
        return normalize_type_name(type_token)
    if type_token == "Header":
        return "std_msgs/msg/Header"
    return f"{package}/msg/{type_token}"


def parse_msg(type_name: str, text: str) -> MessageDef:
    """Parse the ``.msg`` text of ``type_name`` (``"pkg/msg/Type"`` or ``"pkg/Type"``)."""
    full = normalize_type_name(type_name)
    package = full.split("/")[0]
    fields: list[FieldDef] = []
    constants: list[tuple[str, str, str]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if not line:
            continue
        m = _FIELD_RE.match(line)
        if m is None:
            raise MsgDefError(f"{full} line {lineno}: cannot parse {raw.strip()!r}")
        try:
            ftype = _resolve(m["type"], package)
        except ValueError as exc:
            raise MsgDefError(f"{full} line {lineno}: {exc}") from None
        if m["const"] is not None:
            constants.append((ftype, m["name"], m["const"]))
            continue
        array_size = None
        bound = None
        if m["array"]:
            if m["bounded"]:
                array_size, bound = 0, int(m["size"])
            else:
                array_size = int(m["size"]) if m["size"] else 0
                if m["size"] and array_size == 0:
                    raise MsgDefError(f"{full} line {lineno}: a fixed array needs a size > 0")
        string_bound = int(m["strbound"][2:]) if m["strbound"] else None
        fields.append(FieldDef(m["name"], ftype, array_size, bound, string_bound, m["default"]))
    if not fields:
        raise MsgDefError(f"{full}: a message needs at least one field")
    return MessageDef(full, tuple(fields), tuple(constants))


def _strip_comment(line: str) -> str:
    """Drop a ``#`` comment, leaving ``#`` inside quoted string defaults alone."""
    quote = ""
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line
