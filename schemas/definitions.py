"""The message definitions shipped in ``schemas/msg/<package>/<Type>.msg``.

``ALL_TYPES`` lists every type (``"pkg/msg/Type"``); ``msg_text`` gives one
type's own ``.msg`` text, ``message_def`` its parsed fields, and
``ros2msg_definition`` the full text an MCAP ``ros2msg`` schema carries.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from schemas.msgdef import MessageDef, normalize_type_name, parse_msg, short_type_name

MSG_DIR = Path(__file__).resolve().parent / "msg"

#: The separator rosbag2 writes between the definitions in a ``ros2msg`` schema.
SEPARATOR = "=" * 80


def _scan() -> dict[str, Path]:
    return {f"{p.parent.name}/msg/{p.stem}": p for p in sorted(MSG_DIR.glob("*/*.msg"))}


_FILES: dict[str, Path] = _scan()

#: Every message type shipped, as ``"pkg/msg/Type"``, sorted.
ALL_TYPES: list[str] = sorted(_FILES)


@cache
def msg_text(type_name: str) -> str:
    """The ``.msg`` text of one type (``"pkg/msg/Type"`` or ``"pkg/Type"``)."""
    full = normalize_type_name(type_name)
    path = _FILES.get(full)
    if path is None:
        raise KeyError(f"unknown message type {type_name!r}; known types: {', '.join(ALL_TYPES)}")
    return path.read_text(encoding="utf-8")


@cache
def message_def(type_name: str) -> MessageDef:
    """The parsed definition of one shipped type."""
    return parse_msg(normalize_type_name(type_name), msg_text(type_name))


def dependencies(type_name: str) -> list[str]:
    """Every type ``type_name`` uses, transitively, depth first in field order, each once."""
    out: dict[str, None] = {}

    def visit(name: str) -> None:
        for dep in message_def(name).dependencies():
            if dep not in out:
                out[dep] = None
                visit(dep)

    visit(normalize_type_name(type_name))
    return list(out)


@cache
def ros2msg_definition(type_name: str) -> str:
    """The full ``ros2msg`` schema text for MCAP, as rosbag2 writes it.

    The type's own text, then for each dependency a separator line of 80 ``=``,
    ``MSG: pkg/Type`` and that type's text.
    """
    parts = [msg_text(type_name).rstrip("\n")]
    for dep in dependencies(type_name):
        parts.append(f"{SEPARATOR}\nMSG: {short_type_name(dep)}\n{msg_text(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"
