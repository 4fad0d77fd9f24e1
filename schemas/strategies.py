"""Hypothesis strategies for every wire message, built from the ``.msg`` definitions.

For tests only (hypothesis is a test dependency): ``message_strategy(type_name)``
draws arbitrary valid messages: integers over their full range, floats
representable in their width (NaN and infinities included unless
``allow_nan=False``), strings of any non-NUL characters, short sequences.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from schemas.definitions import message_def
from schemas.messages import MESSAGE_CLASSES
from schemas.msgdef import PRIMITIVES, FieldDef, normalize_type_name

_INT_BITS = {"int8": 8, "int16": 16, "int32": 32, "int64": 64}
_UINT_BITS = {"byte": 8, "char": 8, "uint8": 8, "uint16": 16, "uint32": 32, "uint64": 64}

TEXT = st.text(st.characters(exclude_categories=("Cs",), exclude_characters="\x00"), max_size=12)


def _scalar(type_name: str, allow_nan: bool) -> st.SearchStrategy[Any]:
    if type_name == "bool":
        return st.booleans()
    if type_name == "string":
        return TEXT
    if type_name in _INT_BITS:
        bits = _INT_BITS[type_name]
        return st.integers(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    if type_name in _UINT_BITS:
        return st.integers(0, 2 ** _UINT_BITS[type_name] - 1)
    width = 32 if type_name == "float32" else 64
    return st.floats(width=width, allow_nan=allow_nan, allow_infinity=allow_nan)


def _field(fd: FieldDef, allow_nan: bool, max_len: int) -> st.SearchStrategy[Any]:
    if fd.is_message:
        item = message_strategy(fd.type, allow_nan=allow_nan, max_len=max_len)
    else:
        item = _scalar(fd.type, allow_nan)
    if not fd.is_array:
        return item
    size = fd.array_size or None
    n_max = size if size else min(max_len, fd.sequence_bound or max_len)
    items = st.lists(item, min_size=size or 0, max_size=n_max)
    if fd.is_primitive:
        code = PRIMITIVES[fd.type][0]
        dtype = np.dtype(code if fd.type != "bool" else bool)
        return items.map(lambda xs: np.array(xs, dtype=dtype))
    return items


def message_strategy(
    type_name: str, *, allow_nan: bool = True, max_len: int = 6
) -> st.SearchStrategy[Any]:
    """Arbitrary messages of ``type_name``; sequences hold at most ``max_len`` items."""
    full = normalize_type_name(type_name)
    cls = MESSAGE_CLASSES[full]
    fields = {fd.name: _field(fd, allow_nan, max_len) for fd in message_def(full).fields}
    return st.builds(cls, **fields)
