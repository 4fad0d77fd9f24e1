"""Generate CDR encode/decode functions from parsed ``.msg`` definitions.

For each message type this writes Python source for one encoder and one decoder,
with nested messages inlined, runs of fixed-size fields merged into one
precompiled ``struct.Struct`` (padding included wherever the alignment is known
when generating), numeric sequences moved with numpy, and every length checked
against the bytes left before anything is allocated. Only ``schemas.codec`` uses
this module.

Layout rules (classic CDR / XCDR1, little-endian, as rmw writes it): each
primitive is aligned to its size, counted from the end of the 4-byte
encapsulation header; strings are a uint32 byte count including the NUL, the
bytes, then the NUL; sequences are a uint32 element count, then the elements,
aligned to the element size only when there is at least one element.
"""

from __future__ import annotations

import itertools
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from schemas.msgdef import PRIMITIVES, FieldDef, MessageDef

#: Bytes before the CDR body; alignment is counted from here.
ORIGIN = 4

EncodeFn = Callable[[Any], bytes]
DecodeFn = Callable[[Any], Any]


class Malformed(Exception):  # noqa: N818 - internal signal, turned into DecodeError
    """Raised by generated decoders; ``schemas.codec`` turns it into ``DecodeError``."""


class Unencodable(Exception):  # noqa: N818 - internal signal, turned into EncodeError
    """Raised by generated encoders' helpers; turned into ``EncodeError``."""


_ZEROS = bytes(8)
_U32 = struct.Struct("<I")


def _enc_str(value: Any, bound: int | None = None) -> bytes:
    if not isinstance(value, str):
        raise Unencodable(f"expected a str, got {type(value).__name__}")
    if "\0" in value:
        raise Unencodable("a string cannot contain NUL characters")
    data = value.encode("utf-8")
    if bound is not None and len(data) > bound:
        raise Unencodable(f"string of {len(data)} bytes is longer than its bound {bound}")
    return data


def _enc_array(value: Any, dtype: np.dtype, size: int, bound: int | None) -> np.ndarray:
    """``value`` as a 1-D array of ``dtype``; ``size`` 0 means any length."""
    arr = np.asarray(value, dtype=dtype)
    if arr.ndim != 1:
        raise Unencodable(f"expected a 1-D array, got shape {arr.shape}; flatten it (.ravel())")
    if size and arr.shape[0] != size:
        raise Unencodable(f"expected exactly {size} elements, got {arr.shape[0]}")
    if bound is not None and arr.shape[0] > bound:
        raise Unencodable(f"{arr.shape[0]} elements exceed the bound {bound}")
    return arr


def _enc_list(value: Any, size: int, bound: int | None) -> Any:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise Unencodable(f"expected a list, got {type(value).__name__}")
    if size and len(value) != size:
        raise Unencodable(f"expected exactly {size} elements, got {len(value)}")
    if bound is not None and len(value) > bound:
        raise Unencodable(f"{len(value)} elements exceed the bound {bound}")
    return value


def _dec_str(data: Any, pos: int, end: int, bound: int | None = None) -> tuple[str, int]:
    """Read one string (count aligned by the caller); return it and the position after."""
    if pos + 4 > end:
        raise Malformed("data ends inside a string length")
    (n,) = _U32.unpack_from(data, pos)
    pos += 4
    return _dec_str_body(data, pos, end, n, bound), pos + n


def _dec_str_body(data: Any, pos: int, end: int, n: int, bound: int | None) -> str:
    if n > end - pos:
        raise Malformed(f"string of {n} bytes does not fit in the {end - pos} bytes left")
    if n == 0:
        return ""
    if data[pos + n - 1] != 0:
        raise Malformed("string is not NUL-terminated")
    if bound is not None and n - 1 > bound:
        raise Malformed(f"string of {n - 1} bytes is longer than its bound {bound}")
    try:
        return str(data[pos : pos + n - 1], "utf-8")
    except UnicodeDecodeError as exc:
        raise Malformed(f"string is not valid UTF-8 ({exc.reason} at byte {exc.start})") from None


def _check_count(n: int, item_size: int, end: int, pos: int, bound: int | None) -> None:
    if bound is not None and n > bound:
        raise Malformed(f"sequence of {n} elements exceeds its bound {bound}")
    if n * item_size > end - pos:
        raise Malformed(
            f"sequence of {n} elements needs at least {n * item_size} bytes,"
            f" only {end - pos} are left"
        )


class _Align:
    """What is known when generating about the position: ``pos - ORIGIN == res (mod mod)``."""

    __slots__ = ("mod", "res")

    def __init__(self, mod: int = 8, res: int = 0) -> None:
        self.mod, self.res = mod, res

    def static_pad(self, a: int) -> int | None:
        """Padding needed to align to ``a`` if known now, else ``None``."""
        if a <= self.mod:
            return (-self.res) % a
        return None

    def advance(self, n: int) -> None:
        self.res = (self.res + n) % self.mod

    def aligned(self, a: int) -> None:
        if a > self.mod:
            self.mod, self.res = a, 0

    def forget(self, mod: int = 1) -> None:
        self.mod, self.res = mod, 0


class _Shared:
    """What every generator of one type shares: the namespace, a name counter, sub-functions."""

    def __init__(self, error: Callable[..., Exception]) -> None:
        self.counter = itertools.count()
        self.subs: dict[str, str] = {}  # message type -> generated function
        self.ns: dict[str, Any] = {
            "np": np,
            "_Z": _ZEROS,
            "_U32": _U32,
            "_enc_str": _enc_str,
            "_enc_array": _enc_array,
            "_enc_list": _enc_list,
            "_dec_str": _dec_str,
            "_dec_str_body": _dec_str_body,
            "_check_count": _check_count,
            "Malformed": Malformed,
            "Unencodable": Unencodable,
            "struct_error": struct.error,
            "Error": error,
        }


class _Gen:
    """One generated function: its lines, and what is known about the alignment."""

    def __init__(
        self, defs: dict[str, MessageDef], classes: dict[str, type], shared: _Shared, al: _Align
    ) -> None:
        self.defs = defs
        self.classes = classes
        self.shared = shared
        self.ns = shared.ns
        self.al = al
        self.lines: list[str] = []
        self.indent = 1
        self.fmt: list[str] = []
        self.run: list[str] = []  # fields in the pending struct run, for error messages
        self.top = True  # generating the top-level function (not a sequence element's)
        self._where = ""

    def name(self, prefix: str) -> str:
        return f"{prefix}{next(self.shared.counter)}"

    def flush(self) -> None:
        """Emit the pending struct run."""
        raise NotImplementedError

    def pad_line(self, a: int) -> str:
        """Code that aligns the position to ``a`` at run time."""
        raise NotImplementedError

    def align(self, a: int) -> None:
        """Align to ``a`` bytes: as padding in the struct run if known now, else at run time."""
        if a <= 1:
            return
        pad = self.al.static_pad(a)
        if pad is None:
            self.flush()
            self.emit(self.pad_line(a))
            self.al.aligned(a)
        elif pad:
            self.fmt.append(f"{pad}x")
            self.al.advance(pad)

    def const(self, prefix: str, value: Any) -> str:
        n = self.name(prefix)
        self.ns[n] = value
        return n

    def emit(self, line: str) -> None:
        self.lines.append("    " * self.indent + line)

    def where(self, path: str) -> None:
        """Name the field being worked on, for the error message of the top-level function.

        Sub-functions (one element of a sequence of messages) leave it alone: an error there
        names the sequence field.
        """
        if self.top and path != self._where:
            self.emit(f"fld = {path!r}")
            self._where = path

    def min_size(self, msgtype: str) -> int:
        """A lower bound of the encoded size of ``msgtype`` (>= 1), for count checks."""
        total = 0
        for f in self.defs[msgtype].fields:
            n = f.array_size if f.array_size else 1
            if f.is_sequence:
                total += 4
            elif f.type == "string":
                total += 4 * n
            elif f.is_message:
                total += self.min_size(f.type) * n
            else:
                total += PRIMITIVES[f.type][1] * n
        return max(total, 1)


# --- encoder -------------------------------------------------------------------------------


class _Encoder(_Gen):
    """Appends to ``out``, a bytearray that starts with the encapsulation header."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.args: list[str] = []

    def flush(self) -> None:
        if not self.fmt:
            return
        s = self.const("S", struct.Struct("<" + "".join(self.fmt)))
        self.where(", ".join(self.run))
        self.emit(f"out += {s}.pack({', '.join(self.args)})")
        self.fmt, self.args, self.run = [], [], []

    def pad_line(self, a: int) -> str:
        """Code that pads ``out`` to a multiple of ``a`` bytes at run time."""
        return f"out += _Z[:({ORIGIN} - len(out)) & {a - 1}]"

    def put(self, code: str, arg: str, path: str, size: int) -> None:
        """Add one item of the struct run."""
        self.fmt.append(code)
        self.args.append(arg)
        self.run.append(path)
        self.al.advance(size)

    def message(self, msgtype: str, expr: str, path: str) -> None:
        for fd in self.defs[msgtype].fields:
            self.field(fd, f"{expr}.{fd.name}", f"{path}{fd.name}")

    def field(self, fd: FieldDef, expr: str, path: str) -> None:
        if fd.is_primitive and not fd.is_sequence:
            code, size = PRIMITIVES[fd.type]
            self.align(size)
            if fd.is_array:
                dt = self.const("DT", np.dtype("<" + code))
                v = self.name("a")
                self.where(path)
                self.emit(f"{v} = _enc_array({expr}, {dt}, {fd.array_size}, None)")
                self.put(f"{fd.array_size}{code}", f"*{v}", path, size * (fd.array_size or 0))
            else:
                self.put(code, expr, path, size)
        elif fd.is_message and not fd.is_array:
            v = self.name("m")
            self.emit(f"{v} = {expr}")
            self.message(fd.type, v, f"{path}.")
        elif fd.type == "string" and not fd.is_array:
            b = self.name("b")
            self.where(path)
            self.emit(f"{b} = _enc_str({expr}, {fd.string_bound})")
            self.align(4)
            self.put("I", f"len({b}) + 1", path, 4)
            self.flush()
            self.emit(f"out += {b}")
            self.emit("out.append(0)")
            self.al.forget()
        else:
            self.array(fd, expr, path)

    def array(self, fd: FieldDef, expr: str, path: str) -> None:
        """Sequences of anything, and fixed arrays of strings or messages."""
        self.where(path)
        if fd.is_primitive:  # a sequence of numbers
            code, size = PRIMITIVES[fd.type]
            dt = self.const("DT", np.dtype("<" + code if size > 1 else code))
            v = self.name("a")
            self.emit(f"{v} = _enc_array({expr}, {dt}, 0, {fd.sequence_bound})")
            self.align(4)
            self.put("I", f"{v}.shape[0]", path, 4)
            self.flush()
            if size > 4:
                self.emit(f"if {v}.shape[0]:")
                self.emit(f"    {self.pad_line(size)}")
            self.emit(f"out += {v}.tobytes()")
            self.al.forget(min(size, 4))
            return
        v = self.name("l")
        self.emit(f"{v} = _enc_list({expr}, {fd.array_size}, {fd.sequence_bound})")
        if fd.is_sequence:
            self.align(4)
            self.put("I", f"len({v})", path, 4)
        self.flush()
        self.where(path)
        item = self.name("e")
        self.emit(f"for {item} in {v}:")
        if fd.type == "string":
            b = self.name("b")
            self.emit(f"    {b} = _enc_str({item}, {fd.string_bound})")
            self.emit(f"    {self.pad_line(4)}")
            self.emit(f"    out += _U32.pack(len({b}) + 1)")
            self.emit(f"    out += {b}")
            self.emit("    out.append(0)")
        else:
            self.emit(f"    {self.sub(fd.type)}(out, {item})")
        self.al.forget()

    def sub(self, msgtype: str) -> str:
        """Name of a generated ``fn(out, msg)`` appending one ``msgtype`` at any alignment."""
        if msgtype not in self.shared.subs:
            fn = self.shared.subs[msgtype] = self.name("enc_")
            sub = _Encoder(self.defs, self.classes, self.shared, _Align(1))
            sub.top = False
            sub.message(msgtype, "m", "")
            sub.flush()
            _define(self.ns, msgtype, [f"def {fn}(out, m):", *sub.lines])
        return self.shared.subs[msgtype]

    def build(self, msgtype: str) -> EncodeFn:
        self.indent = 2
        self.message(msgtype, "m", "")
        self.flush()
        _define(
            self.ns,
            msgtype,
            [
                "def encode(m):",
                "    fld = ''",
                "    out = bytearray(b'\\x00\\x01\\x00\\x00')",
                "    try:",
                *self.lines,
                "    except (Unencodable, struct_error, TypeError, ValueError, OverflowError,"
                " AttributeError) as exc:",
                f"        raise Error({msgtype!r}, fld, exc) from None",
                "    return bytes(out)",
            ],
        )
        return self.ns["encode"]


# --- decoder -------------------------------------------------------------------------------


class _Decoder(_Gen):
    """Reads ``data`` from ``pos`` up to ``end``; the CDR body starts at ``ORIGIN``."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.targets: list[str] = []

    def flush(self) -> None:
        if not self.fmt:
            return
        st = struct.Struct("<" + "".join(self.fmt))
        s = self.const("S", st)
        self.where(", ".join(self.run))
        if self.targets:
            self.emit(f"{', '.join(self.targets)}, = {s}.unpack_from(data, pos)")
        self.emit(f"pos += {st.size}")
        self.fmt, self.targets, self.run = [], [], []

    def pad_line(self, a: int) -> str:
        """Code that skips ``pos`` to a multiple of ``a`` bytes at run time."""
        return f"pos += ({ORIGIN} - pos) & {a - 1}"

    def take(self, code: str, path: str, size: int, count: int = 1) -> list[str]:
        """Add ``count`` items of the struct run; return the variables they land in."""
        names = [self.name("v") for _ in range(count)]
        self.fmt.append(f"{count}{code}" if count > 1 else code)
        self.targets.extend(names)
        self.run.append(path)
        self.al.advance(size * count)
        return names

    def message(self, msgtype: str, path: str) -> str:
        """Emit reads of every field; return the expression that builds the message."""
        cls = self.const("C", self.classes[msgtype])
        args = [self.field(fd, f"{path}{fd.name}") for fd in self.defs[msgtype].fields]
        return f"{cls}({', '.join(args)})"

    def field(self, fd: FieldDef, path: str) -> str:
        if fd.is_primitive and not fd.is_sequence:
            code, size = PRIMITIVES[fd.type]
            self.align(size)
            if fd.is_array:
                names = self.take(code, path, size, fd.array_size or 0)
                dt = self.const("DT", np.dtype(code))
                return f"np.array(({', '.join(names)},), {dt})"
            return self.take(code, path, size)[0]
        if fd.is_message and not fd.is_array:
            return self.message(fd.type, f"{path}.")
        if fd.type == "string" and not fd.is_array:
            self.align(4)
            (n,) = self.take("I", path, 4)
            self.flush()
            self.where(path)
            v = self.name("s")
            self.emit(f"{v} = _dec_str_body(data, pos, end, {n}, {fd.string_bound})")
            self.emit(f"pos += {n}")
            self.al.forget()
            return v
        return self.array(fd, path)

    def array(self, fd: FieldDef, path: str) -> str:
        """Sequences of anything, and fixed arrays of strings or messages."""
        if fd.is_sequence:
            self.align(4)
            (n,) = self.take("I", path, 4)
        else:
            n = str(fd.array_size)
        self.flush()
        self.where(path)
        v = self.name("a")
        if fd.is_primitive:  # a sequence of numbers
            code, size = PRIMITIVES[fd.type]
            dt = self.const("DT", np.dtype("<" + code if size > 1 else code))
            self.emit(f"if {n}:")
            if size > 4:
                self.emit(f"    {self.pad_line(size)}")
            self.emit(f"    _check_count({n}, {size}, end, pos, {fd.sequence_bound})")
            if fd.type == "bool":
                self.emit(f"    {v} = np.frombuffer(data, np.uint8, {n}, pos) != 0")
            else:
                self.emit(f"    {v} = np.frombuffer(data, {dt}, {n}, pos).copy()")
            self.emit(f"    pos += {n} * {size}")
            self.emit("else:")
            self.emit(f"    {v} = np.zeros(0, {dt})")
            self.al.forget(min(size, 4))
            return v
        item_size = 4 if fd.type == "string" else self.min_size(fd.type)
        self.emit(f"_check_count({n}, {item_size}, end, pos, {fd.sequence_bound})")
        self.emit(f"{v} = []")
        self.emit(f"for _ in range({n}):")
        if fd.type == "string":
            self.emit(f"    {self.pad_line(4)}")
            self.emit(f"    e, pos = _dec_str(data, pos, end, {fd.string_bound})")
        else:
            self.emit(f"    e, pos = {self.sub(fd.type)}(data, pos, end)")
        self.emit(f"    {v}.append(e)")
        self.al.forget()
        return v

    def sub(self, msgtype: str) -> str:
        """Name of a generated ``fn(data, pos, end) -> (msg, pos)`` at any alignment."""
        if msgtype not in self.shared.subs:
            fn = self.shared.subs[msgtype] = self.name("dec_")
            sub = _Decoder(self.defs, self.classes, self.shared, _Align(1))
            sub.top = False
            result = sub.message(msgtype, "")
            sub.flush()
            lines = [f"def {fn}(data, pos, end):", *sub.lines, f"    return {result}, pos"]
            _define(self.ns, msgtype, lines)
        return self.shared.subs[msgtype]

    def build(self, msgtype: str) -> DecodeFn:
        self.indent = 2
        result = self.message(msgtype, "")
        self.flush()
        _define(
            self.ns,
            msgtype,
            [
                "def decode(data):",
                "    fld = ''",
                f"    pos = {ORIGIN}",
                "    end = len(data)",
                "    try:",
                *self.lines,
                f"        return {result}",
                "    except Malformed as exc:",
                f"        raise Error({msgtype!r}, fld, pos, str(exc)) from None",
                "    except struct_error:",
                f"        raise Error({msgtype!r}, fld, pos, 'the data ends too early') from None",
                "    except (ValueError, IndexError, OverflowError) as exc:  # not expected",
                f"        raise Error({msgtype!r}, fld, pos, repr(exc)) from None",
            ],
        )
        return self.ns["decode"]


def _define(ns: dict[str, Any], msgtype: str, lines: list[str]) -> None:
    exec(compile("\n".join(lines), f"<cdr {msgtype}>", "exec"), ns)  # noqa: S102


def make_encoder(
    msgtype: str,
    defs: dict[str, MessageDef],
    classes: dict[str, type],
    *,
    error: Callable[[str, str, BaseException], Exception],
) -> EncodeFn:
    """``fn(msg) -> bytes`` for ``msgtype``; raises ``error(type, field, exc)`` on bad values."""
    return _Encoder(defs, classes, _Shared(error), _Align()).build(msgtype)


def make_decoder(
    msgtype: str,
    defs: dict[str, MessageDef],
    classes: dict[str, type],
    *,
    error: Callable[[str, str, int, str], Exception],
) -> DecodeFn:
    """``fn(data) -> msg`` for ``msgtype``; raises ``error(type, field, pos, what)``."""
    return _Decoder(defs, classes, _Shared(error), _Align()).build(msgtype)
