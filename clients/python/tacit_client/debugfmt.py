"""The notation of the `means` lines in docs/protocol-vectors.txt, which is Rust's `{:?}`:
`Name { field: value, ... }`, `Variant(value)`, `[a, b]`, `Some(x)`, `None`, and f32 values as the
shortest decimal that reads back as the same f32 (`0.73333335`, `1.0`, `NaN`, `inf`), and strings in
double quotes with Rust's escapes (`"k_f_mps"`, `""`)."""

import math
import re
import struct
from dataclasses import dataclass


def _to_f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def shortest_f32_digits(x: float) -> tuple[str, int]:
    """(digits, exponent) of the shortest decimal d.ddd x 10^exp that reads back as the f32 `x`
    (finite, non-zero, positive)."""
    for p in range(1, 10):
        s = f"{x:.{p - 1}e}"
        if _to_f32(float(s)) == x:
            mant, exp = s.split("e")
            return mant.replace(".", "").rstrip("0") or "0", int(exp)
    raise AssertionError(f"no f32 round trip for {x!r}")


def fmt_f32(x: float) -> str:
    """Rust's `{:?}` of an f32: NaN, inf, -inf; otherwise the shortest round-trip digits, in plain
    notation with at least one decimal (`1.0`), or `1e-5` style below 1e-4 and from 1e16 up."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    sign = "-" if math.copysign(1.0, x) < 0 else ""
    a = abs(x)
    if a == 0.0:
        return sign + "0.0"
    digits, exp = shortest_f32_digits(a)
    # Rust compares in the float's own type: 1e-4 and 1e16 as f32.
    if a < _to_f32(1e-4) or a >= _to_f32(1e16):
        m = digits[0] + ("." + digits[1:] if len(digits) > 1 else "")
        return f"{sign}{m}e{exp}"
    point = exp + 1  # digits before the decimal point
    if point <= 0:
        return f"{sign}0.{'0' * -point}{digits}"
    if point >= len(digits):
        return f"{sign}{digits}{'0' * (point - len(digits))}.0"
    return f"{sign}{digits[:point]}.{digits[point:]}"


def fmt_number(x: float) -> str:
    """A number in a `Refusal` sentence. docs/protocol.md section 3: "the shortest decimal that reads
    back as the same f32 (`2000`, `0.5`, `1e-6`)", with no rule for when the exponent form is used.
    tacit itself prints the mobile follower's gain bound 2e37 as `20000000000000000000000000000000000000`
    (tests/test_refusal.py, against `tacit check`), so large numbers are written out in full; below
    1e-4 (Rust's `{:?}` threshold, a guess: no refusal tacit sends has so small a bound) the exponent
    form of the document's `1e-6`. Whole numbers have no `.0`."""
    x = _to_f32(x)
    if math.isnan(x) or math.isinf(x) or x == 0.0:
        text = fmt_f32(x)
    elif abs(x) < _to_f32(1e-4):
        text = fmt_f32(x)  # `1e-6`
    else:
        digits, exp = shortest_f32_digits(abs(x))
        sign = "-" if x < 0 else ""
        point = exp + 1
        if point <= 0:
            text = f"{sign}0.{'0' * -point}{digits}"
        elif point >= len(digits):
            text = f"{sign}{digits}{'0' * (point - len(digits))}"
        else:
            text = f"{sign}{digits[:point]}.{digits[point:]}"
    return text[:-2] if text.endswith(".0") else text


_STR_ESCAPES = {"\t": "\\t", "\r": "\\r", "\n": "\\n", "\\": "\\\\", '"': '\\"', "\0": "\\0"}


def fmt_str(s: str) -> str:
    r"""Rust's `{:?}` of a `str`: in double quotes, `\\`, `\"`, `\t`, `\r`, `\n`, `\0` escaped, other
    unprintable characters as `\u{hex}`."""
    out = []
    for c in s:
        if c in _STR_ESCAPES:
            out.append(_STR_ESCAPES[c])
        elif not c.isprintable():
            out.append(f"\\u{{{ord(c):x}}}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


_UNESCAPE = re.compile(r'\\(u\{([0-9a-fA-F]{1,6})\}|.)')


def unquote(literal: str) -> str:
    r"""The text of a `{:?}` string literal (the inverse of `fmt_str`)."""
    simple = {"t": "\t", "r": "\r", "n": "\n", "\\": "\\", '"': '"', "'": "'", "0": "\0"}

    def one(m):
        if m.group(2):
            return chr(int(m.group(2), 16))
        if m.group(1) not in simple:
            raise ValueError(f"unknown escape \\{m.group(1)} in {literal}")
        return simple[m.group(1)]

    return _UNESCAPE.sub(one, literal[1:-1])


# --- reading it back ------------------------------------------------------------------------------


@dataclass
class Num:
    text: str

    def as_float(self) -> float:
        return {"NaN": math.nan, "inf": math.inf, "-inf": -math.inf}.get(self.text) or float(self.text)

    def as_int(self) -> int:
        return int(self.text)


@dataclass
class Str:
    """A string literal; `text` is its value (escapes resolved)."""

    text: str


@dataclass
class Ident:
    name: str


@dataclass
class Call:
    """`Name(value)`: a newtype variant, `Some(x)`, or a message wrapper such as `Sensors(...)`."""

    name: str
    args: list


@dataclass
class Record:
    """`Name { field: value, ... }`: a struct or a struct-like variant."""

    name: str
    fields: list  # [(name, value)]

    def get(self, name):
        for n, v in self.fields:
            if n == name:
                return v
        raise KeyError(name)


@dataclass
class Seq:
    items: list


_TOKEN = re.compile(r"\s*(\"(?:[^\"\\]|\\.)*\"|(?:-?inf|NaN)\b|-?\d+(?:\.\d+)?(?:e-?\d+)?|[A-Za-z_][A-Za-z_0-9]*|[{}()\[\]:,])")


def _tokens(text: str) -> list[str]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise ValueError(f"cannot read {text[pos:pos + 20]!r} in {text!r}")
        out.append(m.group(1))
        pos = m.end()
    return out


def parse(text: str):
    """One value in `{:?}` notation."""
    toks = _tokens(text)
    v, i = _value(toks, 0)
    if i != len(toks):
        raise ValueError(f"trailing {toks[i:]} in {text!r}")
    return v


def _value(t: list[str], i: int):
    tok = t[i]
    if tok[0] == '"':
        return Str(unquote(tok)), i + 1
    if tok == "[":
        items, i = _list(t, i + 1, "]")
        return Seq(items), i
    if tok[0].isdigit() or tok[0] == "-" or tok in ("NaN", "inf"):
        return Num(tok), i + 1
    name = tok
    i += 1
    if i < len(t) and t[i] == "(":
        args, i = _list(t, i + 1, ")")
        return Call(name, args), i
    if i < len(t) and t[i] == "{":
        i += 1
        fields = []
        while t[i] != "}":
            fname = t[i]
            if t[i + 1] != ":":
                raise ValueError(f"expected ':' after field {fname}")
            v, i = _value(t, i + 2)
            fields.append((fname, v))
            if t[i] == ",":
                i += 1
        return Record(name, fields), i + 1
    return Ident(name), i


def _list(t: list[str], i: int, close: str):
    items = []
    while t[i] != close:
        v, i = _value(t, i)
        items.append(v)
        if t[i] == ",":
            i += 1
    return items, i + 1
