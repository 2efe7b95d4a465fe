"""The schema files, docs/protocol-schema/<task>-<role>.txt.

- `fnv1a32`: the 32-bit FNV-1a hash each image reports as `Identity.schema` (section 3).
- `Schema`: the file read as a grammar of types, and a generic postcard codec driven by it, so that
  every message of every image can be decoded (and re-encoded from the vectors' `means` text) from
  the published text alone.

The notation, as the files use it (docs/protocol.md does not define it; see clients/python/README.md):

    line      := Root::Message#tag [ "(" type ")" ]   |   Name " = " alternatives   |   header lines
    type      := u8 | u16 | u32 | f32 | bool | str   (str: a varint length, then UTF-8; protocol 3)
               | "[" type "; " N "]"      fixed array, N elements, no length
               | "[" type "]"             bounded list: varint length, then the elements
               | "Option<" type ">"
               | Name " { " field ": " type, ... " }"          struct
               | Enum::Variant#tag [ "(" type ")" | " { " fields " }" ]
                                          an enum-typed value; the variant shown is one of the enum's
                                          (all of them are collected from every line of the file)
    codes     := Struct.field " = " NAME " " n [" | " NAME " " n ...]
                                          the named values of an integer field (protocol 3's
                                          `Refusal.rule = NOT_FINITE 0 | ...`)
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from .postcard import DecodeError, Reader, Writer
from . import debugfmt as dbg

FNV_OFFSET = 0x811C9DC5
FNV_PRIME = 0x01000193


def fnv1a32(data: bytes) -> int:
    h = FNV_OFFSET
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & 0xFFFFFFFF
    return h


def schema_dir() -> Path:
    """docs/protocol-schema of the checkout this package sits in."""
    return Path(__file__).resolve().parents[3] / "docs" / "protocol-schema"


def schema_hash(task: str, role: str, directory: Path | None = None) -> int:
    return fnv1a32((directory or schema_dir()).joinpath(f"{task}-{role}.txt").read_bytes())


# --- the type grammar ---------------------------------------------------------------------------

PRIMS = ("u8", "u16", "u32", "f32", "bool", "str")


@dataclass
class Prim:
    name: str


@dataclass
class Arr:
    elem: object
    n: int


@dataclass
class List:
    elem: object


@dataclass
class Option:
    elem: object


@dataclass
class StructT:
    name: str
    fields: list  # [(name, type)]


@dataclass
class EnumRef:
    """An enum-typed value; `shown` is the variant the line happened to name."""

    enum: str
    shown: str


@dataclass
class Variant:
    name: str
    tag: int
    style: str  # "unit" | "newtype" | "struct"
    payload: object = None  # type (newtype) or [(name, type)] (struct)


# Names are Rust identifiers, except that a variant may be spelled as the scenario files spell it,
# in lower case with hyphens (`Integration::euler-previous#2`; docs/protocol.md, "notation").
_TOK = re.compile(r"\s*(::|[A-Za-z_][A-Za-z_0-9]*(?:-[A-Za-z_0-9]+)*|\d+|[#{}()\[\];:,<>])")


def _folded(name: str) -> str:
    """A variant name without case or hyphens: `euler-previous` and `EulerPrevious` are one."""
    return name.replace("-", "").lower()


class _Parser:
    def __init__(self, text: str, enums: dict):
        self.t = []
        pos = 0
        text = text.rstrip()
        while pos < len(text):
            m = _TOK.match(text, pos)
            if not m:
                raise ValueError(f"schema: cannot read {text[pos:pos + 30]!r}")
            self.t.append(m.group(1))
            pos = m.end()
        self.i = 0
        self.enums = enums

    def peek(self, k=0):
        return self.t[self.i + k] if self.i + k < len(self.t) else None

    def take(self, want=None):
        tok = self.t[self.i]
        if want is not None and tok != want:
            raise ValueError(f"schema: expected {want!r}, found {tok!r} at token {self.i} of {' '.join(self.t)}")
        self.i += 1
        return tok

    def done(self):
        return self.i == len(self.t)

    def variant(self):
        """`Enum::Variant#tag` with its payload; registers the variant, returns (enum, Variant)."""
        enum = self.take()
        self.take("::")
        name = self.take()
        self.take("#")
        tag = int(self.take())
        if self.peek() == "(":
            self.take("(")
            v = Variant(name, tag, "newtype", self.type_())
            self.take(")")
        elif self.peek() == "{":
            v = Variant(name, tag, "struct", self.fields())
        else:
            v = Variant(name, tag, "unit")
        known = self.enums.setdefault(enum, {})
        if tag in known and known[tag].name != name:
            raise ValueError(f"schema: {enum} tag {tag} is both {known[tag].name} and {name}")
        known.setdefault(tag, v)
        return enum, v

    def fields(self):
        self.take("{")
        out = []
        while self.peek() != "}":
            fname = self.take()
            self.take(":")
            out.append((fname, self.type_()))
            if self.peek() == ",":
                self.take(",")
        self.take("}")
        return out

    def type_(self):
        tok = self.peek()
        if tok in PRIMS:
            self.take()
            return Prim(tok)
        if tok == "[":
            self.take("[")
            elem = self.type_()
            if self.peek() == ";":
                self.take(";")
                n = int(self.take())
                self.take("]")
                return Arr(elem, n)
            self.take("]")
            return List(elem)
        if tok == "Option":
            self.take()
            self.take("<")
            elem = self.type_()
            self.take(">")
            return Option(elem)
        if self.peek(1) == "::":
            enum, v = self.variant()
            return EnumRef(enum, v.name)
        name = self.take()
        return StructT(name, self.fields())


@dataclass
class Schema:
    text: str
    protocol: int = 0  # the version on the file's first line
    task: str = ""
    role: str = ""
    enums: dict = field(default_factory=dict)  # enum name -> {tag: Variant}; includes ToRobot, FromRobot
    flags: dict = field(default_factory=dict)  # name -> bit
    frame_errors: dict = field(default_factory=dict)  # tag -> kind name
    capacities: dict = field(default_factory=dict)  # "Struct.field" -> most elements
    codes: dict = field(default_factory=dict)  # "Struct.field" -> {value: name} (`Refusal.rule = ...`)
    header: list = field(default_factory=list)

    @property
    def hash(self) -> int:
        return fnv1a32(self.text.encode())

    @classmethod
    def load(cls, path: Path) -> "Schema":
        return cls.parse(Path(path).read_text())

    @classmethod
    def parse(cls, text: str) -> "Schema":
        s = cls(text)
        lines = text.split("\n")
        m = re.fullmatch(r"tacit protocol (\d+): (\w+) (\w+)", lines[0])
        if not m:
            raise ValueError(f"schema: unexpected first line {lines[0]!r}")
        s.protocol, s.task, s.role = int(m.group(1)), m.group(2), m.group(3)
        s.header = lines[:2]
        for line in lines[2:]:
            if not line:
                continue
            if line.startswith(("ToRobot::", "FromRobot::")):
                p = _Parser(line, s.enums)
                p.variant()
                if not p.done():
                    raise ValueError(f"schema: trailing text in {line!r}")
            elif line.startswith("flags = "):
                for alt in line[len("flags = ") :].split(" | "):
                    name, bit = alt.split()
                    s.flags[name] = int(bit, 16)
            elif line.startswith("FrameError = "):
                for alt in line[len("FrameError = ") :].split(" | "):
                    name, tag = alt.rsplit("#", 1)
                    s.frame_errors[int(tag)] = name
            elif line.startswith("capacity: "):
                # Bounded lists: "Struct.field <= N, ..." (docs/protocol.md §2).
                for item in line[len("capacity: ") :].split(", "):
                    field, cap = item.split(" <= ")
                    s.capacities[field] = int(cap)
            elif re.fullmatch(r"\w+\.\w+ = \w+ \d+( \| \w+ \d+)*", line):
                # An integer field's named values: "Refusal.rule = NOT_FINITE 0 | NOT_POSITIVE 1 | ...".
                name, alts = line.split(" = ", 1)
                codes = s.codes.setdefault(name, {})
                for alt in alts.split(" | "):
                    code_name, value = alt.split()
                    if int(value) in codes:
                        raise ValueError(f"schema: {name} value {value} is named twice")
                    codes[int(value)] = code_name
            elif " = " in line:
                name, alts = line.split(" = ", 1)
                for alt in alts.split(" | "):
                    p = _Parser(alt, s.enums)
                    enum, _ = p.variant()
                    if enum != name or not p.done():
                        raise ValueError(f"schema: odd alternative {alt!r} of {name}")
            else:
                raise ValueError(f"schema: cannot read line {line!r}")
        return s

    def variant(self, enum: str, tag: int) -> Variant:
        try:
            return self.enums[enum][tag]
        except KeyError:
            raise DecodeError(f"the schema lists no variant #{tag} of {enum}") from None

    def variant_named(self, enum: str, name: str) -> Variant:
        for v in self.enums.get(enum, {}).values():
            # The files spell some variants as the scenario files do, in lower case with hyphens
            # (`Integration::euler-previous#2`) where `{:?}` writes `EulerPrevious`.
            if _folded(v.name) == _folded(name):
                return v
        raise KeyError(f"the schema lists no variant {name} of {enum}")

    # --- generic decoding: values as plain Python (dicts for structs, (variant, payload) for enums)

    def decode_message(self, root: str, r: Reader):
        v = self.variant(root, r.u32())
        return v.name, self._payload(v, r)

    def _payload(self, v: Variant, r: Reader):
        if v.style == "unit":
            return None
        if v.style == "newtype":
            return self.decode(v.payload, r)
        return {n: self.decode(t, r) for n, t in v.payload}

    def decode(self, t, r: Reader):
        if isinstance(t, Prim):
            return getattr(r, t.name)()
        if isinstance(t, Arr):
            return [self.decode(t.elem, r) for _ in range(t.n)]
        if isinstance(t, List):
            return [self.decode(t.elem, r) for _ in range(r.u32())]
        if isinstance(t, Option):
            return r.option(lambda: self.decode(t.elem, r))
        if isinstance(t, StructT):
            return {n: self.decode(ft, r) for n, ft in t.fields}
        if isinstance(t, EnumRef):
            v = self.variant(t.enum, r.u32())
            return (v.name, self._payload(v, r))
        raise TypeError(t)

    # --- generic encoding of a `means` value (debugfmt tree) -------------------------------------

    def encode_message(self, root: str, value) -> bytes:
        """`value` is `Hello`, `Tick` (Ident) or `Sensors(...)`, `Command(...)`, ... (Call)."""
        w = Writer()
        name = value.name
        v = self.variant_named(root, name)
        w.u32(v.tag)
        self._put_payload(w, v, value)
        return w.bytes()

    def _put_payload(self, w: Writer, v: Variant, value) -> None:
        if v.style == "unit":
            if not isinstance(value, dbg.Ident):
                raise ValueError(f"{v.name} takes no payload, got {value}")
        elif v.style == "newtype":
            if not isinstance(value, dbg.Call) or len(value.args) != 1:
                raise ValueError(f"{v.name}(..) expected, got {value}")
            self.encode(w, v.payload, value.args[0])
        else:
            self._put_fields(w, v.name, v.payload, value)

    def _put_fields(self, w: Writer, name: str, fields_: list, value) -> None:
        if not isinstance(value, dbg.Record) or value.name != name:
            raise ValueError(f"{name} {{ .. }} expected, got {value}")
        got = [n for n, _ in value.fields]
        want = [n for n, _ in fields_]
        if got != want:
            raise ValueError(f"{name}: fields {got} where the schema has {want}")
        for (_, t), (_, fv) in zip(fields_, value.fields):
            self.encode(w, t, fv)

    def encode(self, w: Writer, t, value) -> None:
        if isinstance(t, Prim):
            if t.name == "f32":
                w.f32(value.as_float())
            elif t.name == "str":
                if not isinstance(value, dbg.Str):
                    raise ValueError(f"string expected, got {value}")
                w.str(value.text)
            elif t.name == "bool":
                if value.name not in ("true", "false"):
                    raise ValueError(f"bool expected, got {value}")
                w.bool(value.name == "true")
            else:
                getattr(w, t.name)(value.as_int())
        elif isinstance(t, (Arr, List)):
            items = value.items
            if isinstance(t, Arr) and len(items) == 1 and t.n != 1 and isinstance(items[0], dbg.Seq):
                # nalgebra's SVector prints as a column matrix: [[a, b, c]]
                items = items[0].items
            if isinstance(t, Arr):
                if len(items) != t.n:
                    raise ValueError(f"[T; {t.n}] expected, got {len(items)} items")
            else:
                w.u32(len(items))
            for x in items:
                self.encode(w, t.elem, x)
        elif isinstance(t, Option):
            if isinstance(value, dbg.Ident) and value.name == "None":
                w.u8(0)
            elif isinstance(value, dbg.Call) and value.name == "Some":
                w.u8(1)
                self.encode(w, t.elem, value.args[0])
            else:
                raise ValueError(f"Option expected, got {value}")
        elif isinstance(t, StructT):
            self._put_fields(w, t.name, t.fields, value)
        elif isinstance(t, EnumRef):
            v = self.variant_named(t.enum, value.name)
            w.u32(v.tag)
            self._put_payload(w, v, value)
        else:
            raise TypeError(t)
