"""CDR encoding of the wire messages, byte for byte what ROS 2 (rmw) puts on the wire.

``encode(msg) -> bytes``: little-endian CDR behind the encapsulation header
``00 01 00 00``. ``decode(cls_or_type_name, data) -> msg``: the inverse. Malformed
data (wrong header, truncated, absurd lengths, strings that are not NUL-terminated
UTF-8) raises ``DecodeError`` and nothing else; lengths are checked against the
bytes present before anything is allocated. Bytes after the message are ignored.

The encoder and decoder of each type are generated from its ``.msg`` definition
on first use (see ``schemas._cdrgen``) and cached.
"""

from __future__ import annotations

from typing import Any, TypeVar, overload

from schemas import _cdrgen
from schemas.definitions import ALL_TYPES, message_def
from schemas.messages import MESSAGE_CLASSES
from schemas.msgdef import MessageDef, normalize_type_name

#: The encapsulation header of little-endian classic CDR (``CDR_LE``), options zero.
CDR_LE_HEADER = b"\x00\x01\x00\x00"

_T = TypeVar("_T")


class DecodeError(ValueError):
    """Bytes that are not a valid encoding of the requested type.

    ``type_name``, ``field`` (dotted path, may be empty) and ``offset`` (byte
    position in the data, header included) say where decoding stopped.
    """

    def __init__(self, type_name: str, field: str, offset: int, what: str) -> None:
        where = f" in field {field!r}" if field else ""
        super().__init__(f"cannot decode {type_name}{where} at byte {offset}: {what}")
        self.type_name, self.field, self.offset = type_name, field, offset


class EncodeError(ValueError):
    """A message whose field values cannot be encoded (wrong type, range or length)."""

    def __init__(self, type_name: str, field: str, cause: BaseException) -> None:
        where = f" field {field!r}" if field else ""
        super().__init__(f"cannot encode {type_name}{where}: {cause}")
        self.type_name, self.field = type_name, field


def _defs() -> dict[str, MessageDef]:
    return {name: message_def(name) for name in ALL_TYPES}


_ENCODERS: dict[type, _cdrgen.EncodeFn] = {}
_DECODERS: dict[Any, _cdrgen.DecodeFn] = {}


def _encoder(cls: type) -> _cdrgen.EncodeFn:
    fn = _ENCODERS.get(cls)
    if fn is None:
        msgtype = resolve_class(cls).__msgtype__
        fn = _cdrgen.make_encoder(msgtype, _defs(), MESSAGE_CLASSES, error=EncodeError)
        _ENCODERS[cls] = fn
    return fn


def _decoder(key: Any) -> _cdrgen.DecodeFn:
    fn = _DECODERS.get(key)
    if fn is None:
        cls = resolve_class(key)
        fn = _DECODERS.get(cls)
        if fn is None:
            fn = _cdrgen.make_decoder(cls.__msgtype__, _defs(), MESSAGE_CLASSES, error=DecodeError)
            _DECODERS[cls] = fn
        _DECODERS[key] = fn
    return fn


def resolve_class(cls_or_type_name: type | str) -> type:
    """The message class for a class or a type name (``"pkg/msg/Type"`` or ``"pkg/Type"``)."""
    if isinstance(cls_or_type_name, str):
        cls = MESSAGE_CLASSES.get(normalize_type_name(cls_or_type_name))
        if cls is None:
            raise KeyError(
                f"unknown message type {cls_or_type_name!r}; known: {', '.join(ALL_TYPES)}"
            )
        return cls
    if MESSAGE_CLASSES.get(getattr(cls_or_type_name, "__msgtype__", None)) is cls_or_type_name:
        return cls_or_type_name
    raise TypeError(
        f"{cls_or_type_name!r} is not a wire message: only the classes of schemas.messages are"
    )


def encode(msg: Any) -> bytes:
    """``msg`` (an instance of a ``schemas.messages`` class) as CDR bytes with header.

    Raises ``EncodeError`` naming the field if a value has the wrong type, is out of
    range for its integer type, or an array has the wrong length or shape.
    """
    return _encoder(type(msg))(msg)


@overload
def decode(cls_or_type_name: type[_T], data: Any) -> _T: ...
@overload
def decode(cls_or_type_name: str, data: Any) -> Any: ...
def decode(cls_or_type_name: Any, data: Any) -> Any:
    """Decode CDR ``data`` (with its 4-byte header) as the given type.

    ``data`` is bytes, bytearray, memoryview, or a ``zenoh.ZBytes`` payload.

    Raises ``DecodeError`` for malformed data, ``KeyError``/``TypeError`` for an
    unknown type or data that is not bytes-like.
    """
    fn = _DECODERS.get(cls_or_type_name) or _decoder(cls_or_type_name)
    if not isinstance(data, (bytes, bytearray, memoryview)):
        to_bytes = getattr(data, "to_bytes", None)  # a zenoh.ZBytes payload
        if to_bytes is None or isinstance(data, int):
            raise TypeError(f"decode needs bytes, got {type(data).__name__}")
        data = to_bytes()
    if len(data) < 4 or data[:2] != CDR_LE_HEADER[:2]:
        name = resolve_class(cls_or_type_name).__msgtype__
        raise DecodeError(name, "", 0, _header_problem(bytes(data[:4])))
    return fn(data)


def _header_problem(head: bytes) -> str:
    if len(head) < 4:
        return f"only {len(head)} bytes, shorter than the 4-byte CDR encapsulation header"
    if head[:2] == b"\x00\x00":
        return "big-endian CDR (header 00 00) is not supported; expected 00 01 (CDR_LE)"
    return f"encapsulation header {head.hex(' ')} is not CDR little-endian (00 01 xx xx)"
