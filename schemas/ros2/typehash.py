"""REP 2011 type descriptions and RIHS01 type hashes, computed from the shipped ``.msg`` files.

ROS 2 (``rosidl_generator_type_description``) describes a type as a JSON object
``{"type_description": {...}, "referenced_type_descriptions": [...]}``: the type's fields
(name, type id, capacity, string capacity, nested type name) and every type it uses,
transitively, sorted by name. The RIHS01 hash is ``"RIHS01_"`` + the SHA-256 (hex) of that
JSON without the fields' default values, written with ``", "`` and ``": "`` separators, keys
in that order, ASCII only. Comments and constants are not part of it, so the hash depends
only on the wire layout and the field names.
"""

from __future__ import annotations

import hashlib
import json
from functools import cache
from typing import Any

from schemas.definitions import dependencies, message_def
from schemas.msgdef import FieldDef, normalize_type_name

RIHS01_PREFIX = "RIHS01_"

#: .msg primitive -> type id of type_description_interfaces/msg/FieldType (scalar form);
#: .msg ``char`` is IDL ``uint8`` and ``byte`` is IDL ``octet``, as rosidl_adapter maps them.
_SCALAR_TYPE_ID: dict[str, int] = {
    "int8": 2,
    "uint8": 3,
    "char": 3,
    "int16": 4,
    "uint16": 5,
    "int32": 6,
    "uint32": 7,
    "int64": 8,
    "uint64": 9,
    "float32": 10,
    "float64": 11,
    "bool": 15,
    "byte": 16,
    "string": 17,
}
_NESTED_TYPE_ID = 1
_BOUNDED_STRING_TYPE_ID = 21
#: added to the scalar id for T[N], T[<=N] and T[]
_ARRAY_OFFSET, _BOUNDED_SEQUENCE_OFFSET, _SEQUENCE_OFFSET = 48, 96, 144


def field_type_id(f: FieldDef) -> int:
    """The ``FieldType.type_id`` of one field (e.g. ``float32[]`` -> 154)."""
    if f.is_message:
        base = _NESTED_TYPE_ID
    elif f.type == "string" and f.string_bound is not None:
        base = _BOUNDED_STRING_TYPE_ID
    else:
        base = _SCALAR_TYPE_ID[f.type]
    if f.array_size is None:
        return base
    if f.array_size > 0:
        return base + _ARRAY_OFFSET
    return base + (_BOUNDED_SEQUENCE_OFFSET if f.sequence_bound is not None else _SEQUENCE_OFFSET)


def _field(f: FieldDef) -> dict[str, Any]:
    if f.array_size:
        capacity = f.array_size
    elif f.sequence_bound is not None:
        capacity = f.sequence_bound
    else:
        capacity = 0
    return {
        "name": f.name,
        "type": {
            "type_id": field_type_id(f),
            "capacity": capacity,
            "string_capacity": f.string_bound or 0,
            "nested_type_name": f.type if f.is_message else "",
        },
        "default_value": f.default or "",
    }


def individual_type_description(type_name: str) -> dict[str, Any]:
    """One type's own description: ``{"type_name": "pkg/msg/Type", "fields": [...]}``."""
    full = normalize_type_name(type_name)
    return {"type_name": full, "fields": [_field(f) for f in message_def(full).fields]}


def type_description(type_name: str) -> dict[str, Any]:
    """The full REP 2011 description of a shipped type, default values included."""
    full = normalize_type_name(type_name)
    return {
        "type_description": individual_type_description(full),
        "referenced_type_descriptions": [
            individual_type_description(d) for d in sorted(dependencies(full))
        ],
    }


def hash_input(type_name: str) -> str:
    """The exact text RIHS01 hashes: the description without default values, as ROS writes it."""
    desc = type_description(type_name)
    for td in [desc["type_description"], *desc["referenced_type_descriptions"]]:
        for f in td["fields"]:
            del f["default_value"]
    return json.dumps(desc, ensure_ascii=True, allow_nan=False, separators=(", ", ": "))


@cache
def type_hash(type_name: str) -> str:
    """``"RIHS01_<64 hex>"`` of a shipped type (``"pkg/msg/Type"`` or ``"pkg/Type"``).

    Raises ``KeyError`` for a type that has no ``.msg`` file in ``schemas/msg``.
    """
    return RIHS01_PREFIX + hashlib.sha256(hash_input(type_name).encode("utf-8")).hexdigest()
