"""The wire kinds the messages are made of (`F32`, `U16`, `Array`, `Opt`, `Union`, ...), the
`Struct` base every message struct derives from, and the generic encode, decode, `{:?}` and
inverse-of-`{:?}` (`from_debug`) of a value of a kind.

A struct is a dataclass whose fields carry their wire type (`wire(F32)`, ...); it encodes as its
fields in declaration order."""

from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import ClassVar

from ..debugfmt import fmt_f32, fmt_str
from ..postcard import DecodeError, Reader, Writer

# --- wire kinds ---------------------------------------------------------------------------------

F32 = "f32"
U8 = "u8"
U16 = "u16"
U32 = "u32"
BOOL = "bool"
STR = "str"


@dataclass(frozen=True)
class Array:
    """`[T; N]` (and `SVector<f32, N>`): N elements, no length."""

    kind: object
    n: int


@dataclass(frozen=True)
class Opt:
    kind: object


@dataclass(frozen=True)
class Union:
    """An enum whose variants are newtypes of distinct structs: `LeaderParams::ClosedLoop#1(ClosedLoopParams {...})`.
    The Python value is the payload struct; its class picks the tag."""

    name: str
    variants: tuple  # ((tag, variant name, struct class), ...)

    def tag_of(self, value) -> tuple[int, str]:
        for tag, name, cls in self.variants:
            if type(value) is cls:
                return tag, name
        raise TypeError(f"{type(value).__name__} is no variant of {self.name}")

    def by_tag(self, tag: int):
        for t, name, cls in self.variants:
            if t == tag:
                return name, cls
        raise DecodeError(f"{self.name}: unknown variant tag {tag}")


def wire(kind):
    return field(metadata={"wire": kind})


def put(w: Writer, kind, v) -> None:
    if kind == F32:
        w.f32(v)
    elif kind == U8:
        w.u8(v)
    elif kind == U16:
        w.u16(v)
    elif kind == U32:
        w.u32(v)
    elif kind == BOOL:
        w.bool(v)
    elif kind == STR:
        w.str(v)
    elif isinstance(kind, Array):
        if len(v) != kind.n:
            raise ValueError(f"array of {len(v)}, expected {kind.n}")
        for x in v:
            put(w, kind.kind, x)
    elif isinstance(kind, Opt):
        w.option(v, lambda x: put(w, kind.kind, x))
    elif isinstance(kind, Union):
        tag, _ = kind.tag_of(v)
        w.u32(tag)
        v.encode_into(w)
    elif isinstance(kind, type) and issubclass(kind, IntEnum):
        w.u32(int(v))
    elif isinstance(kind, type) and issubclass(kind, Struct):
        v.encode_into(w)
    else:
        raise TypeError(f"unknown wire kind {kind!r}")


def get(r: Reader, kind):
    if kind == F32:
        return r.f32()
    if kind == U8:
        return r.u8()
    if kind == U16:
        return r.u16()
    if kind == U32:
        return r.u32()
    if kind == BOOL:
        return r.bool()
    if kind == STR:
        return r.str()
    if isinstance(kind, Array):
        return [get(r, kind.kind) for _ in range(kind.n)]
    if isinstance(kind, Opt):
        return r.option(lambda: get(r, kind.kind))
    if isinstance(kind, Union):
        _, cls = kind.by_tag(r.u32())
        return cls.decode_from(r)
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        tag = r.u32()
        try:
            return kind(tag)
        except ValueError:
            raise DecodeError(f"{kind.__name__}: unknown variant tag {tag}") from None
    if isinstance(kind, type) and issubclass(kind, Struct):
        return kind.decode_from(r)
    raise TypeError(f"unknown wire kind {kind!r}")


def debug(kind, v) -> str:
    """Rust's `{:?}` of a value of this kind (the vectors' notation)."""
    if kind == F32:
        return fmt_f32(v)
    if kind in (U8, U16, U32):
        return str(v)
    if kind == BOOL:
        return "true" if v else "false"
    if kind == STR:
        return fmt_str(v)
    if isinstance(kind, Array):
        return "[" + ", ".join(debug(kind.kind, x) for x in v) + "]"
    if isinstance(kind, Opt):
        return "None" if v is None else f"Some({debug(kind.kind, v)})"
    if isinstance(kind, Union):
        _, name = kind.tag_of(v)
        return f"{name}({v.debug()})"
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        return v.name
    if isinstance(kind, type) and issubclass(kind, Struct):
        return v.debug()
    raise TypeError(f"unknown wire kind {kind!r}")


class Struct:
    """Base of the message structs: fields in declaration order, each with `wire(kind)`."""

    DEBUG_NAME: ClassVar[str | None] = None

    @classmethod
    def layout(cls) -> list[tuple[str, object]]:
        return [(f.name, f.metadata["wire"]) for f in fields(cls)]

    def encode_into(self, w: Writer) -> None:
        for name, kind in self.layout():
            put(w, kind, getattr(self, name))

    def encode(self) -> bytes:
        w = Writer()
        self.encode_into(w)
        return w.bytes()

    @classmethod
    def decode_from(cls, r: Reader):
        return cls(**{name: get(r, kind) for name, kind in cls.layout()})

    def debug(self) -> str:
        name = self.DEBUG_NAME or type(self).__name__
        parts = [f"{n}: {debug(k, getattr(self, n))}" for n, k in self.layout()]
        return f"{name} {{ {', '.join(parts)} }}"


# --- building messages from the vectors' `means` text (debugfmt trees) ----------------------------


def from_debug(kind, v):
    """The value of `kind` that the `{:?}` tree `v` shows (the inverse of `debug`)."""
    from .. import debugfmt as dbg

    if kind == F32:
        return v.as_float()
    if kind in (U8, U16, U32):
        return v.as_int()
    if kind == BOOL:
        if v.name not in ("true", "false"):
            raise ValueError(f"bool expected, got {v}")
        return v.name == "true"
    if kind == STR:
        if not isinstance(v, dbg.Str):
            raise ValueError(f"string expected, got {v}")
        return v.text
    if isinstance(kind, Array):
        if not isinstance(v, dbg.Seq) or len(v.items) != kind.n:
            raise ValueError(f"[_; {kind.n}] expected, got {v}")
        return [from_debug(kind.kind, x) for x in v.items]
    if isinstance(kind, Opt):
        if isinstance(v, dbg.Ident) and v.name == "None":
            return None
        if isinstance(v, dbg.Call) and v.name == "Some" and len(v.args) == 1:
            return from_debug(kind.kind, v.args[0])
        raise ValueError(f"Option expected, got {v}")
    if isinstance(kind, Union):
        if not isinstance(v, dbg.Call) or len(v.args) != 1:
            raise ValueError(f"{kind.name} variant expected, got {v}")
        for _, name, cls in kind.variants:
            if name == v.name:
                return from_debug(cls, v.args[0])
        raise ValueError(f"{kind.name} has no variant {v.name}")
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        return kind[v.name]
    if isinstance(kind, type) and issubclass(kind, Struct):
        name = kind.DEBUG_NAME or kind.__name__
        if not isinstance(v, dbg.Record) or v.name != name:
            raise ValueError(f"{name} {{ .. }} expected, got {v}")
        layout = kind.layout()
        if [n for n, _ in v.fields] != [n for n, _ in layout]:
            raise ValueError(f"{name}: fields {[n for n, _ in v.fields]}, expected {[n for n, _ in layout]}")
        return kind(**{n: from_debug(k, fv) for (n, k), (_, fv) in zip(layout, v.fields)})
    raise TypeError(f"unknown wire kind {kind!r}")
