"""The grammar of a quantity text: one number, then one unit expression (``"17.3 kN"``,
``"2.8 slug*ft^2/s"``).

``parse`` checks a text against the grammar and splits it into a float and a canonical unit
expression, so that pint (``spinopt.units``) only ever resolves a unit and never evaluates
arithmetic: a text that breaks the grammar raises ``Refused`` with why and how to write it, and
``units.parse_quantity`` puts the file, the key and an example around that. Scanning is linear
in the text and the powers are bounded, so no input can misread, crash or hang the reader.
"""

from __future__ import annotations

import math
import re
import sys
import unicodedata
from dataclasses import dataclass

from .text import printable

MAX_UNIT_EXPONENT = 4  # spinopt's dimensions need powers up to 2 (kg*m^2, m/s^2, lbf*s^2/ft)

# One token of a quantity. Each alternative is a plain character class or a fixed string, so
# scanning is linear in the text (no nested quantifiers to backtrack on).
_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>(?:[^\W\d]|°)(?:\w|°)*)
  | (?P<power>\*\*|\^)
  | (?P<times>[*·])
  | (?P<per>/)
  | (?P<open>\()
  | (?P<close>\))
  | (?P<sign>[+-])
""", re.VERBOSE)
_NON_FINITE_WORDS = {"nan", "inf", "infinity"}
_DASHES = "\u2212\u2010\u2011\u2012\u2013\u2014\ufe63\uff0d"  # minus sign, hyphens, en/em dashes
_SUPERSCRIPTS = "\u00b2\u00b3\u00b9\u2070\u2071\u2074\u2075\u2076\u2077\u2078\u2079\u207a\u207b"


class Refused(Exception):
    """A quantity text that breaks the grammar; the message says why and how to write it."""


@dataclass(frozen=True)
class _Token:
    kind: str
    text: str
    spaced: bool  # white space before it


@dataclass(frozen=True)
class Reading:
    """A quantity text that passed the grammar: a float and a unit expression for pint."""

    number: float
    unit: str  # canonical: names, "*", "/", "**", parentheses ("" for a bare number)
    names: tuple[str, ...]  # the unit names as written


def _comma_fix(text: str) -> str:
    m = re.match(r"\s*([+-]?)(\d{1,3}(?:,\d{3})+)(?!\d)(.*)$", text)
    if m:  # looks like thousands separators (or a decimal comma with three decimals)
        sign, digits, rest = m.groups()
        whole, decimal = digits.replace(",", ""), digits.replace(",", ".", 1).replace(",", "")
        return (f'a comma is neither a thousands separator nor a decimal point here; write '
                f'"{sign}{whole}{rest}" (or "{sign}{decimal}{rest}" if the comma was a decimal point)')
    m = re.match(r"\s*([+-]?\d+),(\d+)(.*)$", text)
    if m:
        return f'a comma is not a decimal point; write "{m[1]}.{m[2]}{m[3]}"'
    return "a comma is not allowed in a quantity; give one number then one unit, e.g. "


def _bad_character(text: str, pos: int) -> str:
    """Why the character at ``pos`` cannot be part of a quantity, and the fix."""
    c = text[pos]
    if c == ",":
        return _comma_fix(text)
    if c in _DASHES:
        fixed = "".join("-" if ch in _DASHES else ch for ch in text)
        return f'"{c}" (U+{ord(c):04X}) is not the ASCII minus sign; write "{fixed.strip()}"'
    if c == "#":
        return ("# starts a YAML comment only outside quotes; inside a quoted value it is text: "
                f'write "{text[:pos].strip()}" and put the comment after the closing quote')
    if c == ";":
        return 'a ";" is not allowed in a quantity: give one number then one unit, e.g. '
    name = unicodedata.name(c, "a control character")
    return (f'the character "{printable(c)}" (U+{ord(c):04X}, {name.lower()}) is not allowed in a '
            "quantity: write a number then a unit of letters, *, /, ^ and parentheses, e.g. ")


def _tokens(text: str) -> list[_Token]:
    out, pos, spaced = [], 0, False
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise Refused(_bad_character(text, pos))
        if m.lastgroup == "space":
            spaced = True
        else:
            out.append(_Token(m.lastgroup, m.group(), spaced))
            spaced = False
        pos = m.end()
    return out


def parse(text: str, dimension: str) -> Reading:
    """Check ``text`` against the quantity grammar and split it into a number and a unit.

    Grammar: ``[sign] number [unit]`` where ``number`` is decimal with an optional exponent
    (``17.3``, ``.5``, ``1e3``) and ``unit`` is unit names joined by ``*``, ``/``, ``·`` or a space
    (a product), each with an optional integer power ``^n``/``**n`` (``|n| <= MAX_UNIT_EXPONENT``),
    and parentheses. Nothing else is evaluated: no arithmetic on numbers, no second number, no
    separators. pint then only ever sees the canonical unit expression built here.
    """
    superscript = next((c for c in text if c in _SUPERSCRIPTS), None)
    if superscript:
        raise Refused(f'superscript "{superscript}" is not read as a power: write ^ and a digit, '
                       'e.g. "kg*m^2"')
    if re.search(r"\d_+\d", text):
        fixed = re.sub(r"(?<=\d)_+(?=\d)", "", text)
        raise Refused(f'an underscore is not a digit separator here; write "{fixed}"')
    toks = _tokens(text)
    i = 0
    sign = ""
    if toks and toks[0].kind == "sign":
        sign, i = toks[0].text, 1
    if i == len(toks) or toks[i].kind != "number":
        first = toks[i] if i < len(toks) else None
        if first is not None and first.kind == "name" and first.text.lower() in _NON_FINITE_WORDS:
            raise Refused(f"{first.text} is not a finite number; give a finite value, e.g. ")
        if first is not None and first.kind == "open":
            raise Refused("the number must not be in parentheses (nothing is evaluated); write it "
                           "bare, then the unit, e.g. ")
        if first is not None and first.kind == "name" and any(t.kind == "number" for t in toks[i:]):
            numbers = " ".join(t.text for t in toks if t.kind in ("sign", "number"))
            names = "".join((" " if t.spaced else "") + t.text for t in toks
                            if t.kind not in ("sign", "number")).strip()
            raise Refused(f'the number comes first, then the unit: write "{numbers} {names}"')
        if first is not None and first.kind != "name":
            raise Refused(f'"{first.text}" before the number; write the number first, then the unit, e.g. ')
        raise Refused("has no number: write ")
    number_text = sign + toks[i].text
    number = float(number_text)
    if not math.isfinite(number):
        raise Refused(f"{number_text} is not a finite number (it overflows a float, whose largest "
                       f"value is {sys.float_info.max:.3g}); give a finite value, e.g. ")
    mantissa = re.split("[eE]", toks[i].text)[0]
    if (number == 0 and mantissa.strip("0.")) or (number != 0 and abs(number) < sys.float_info.min):
        raise Refused(f"{number_text} is too small to compute with (below {sys.float_info.min:.3g}); "
                       "give 0 or a representable value, e.g. ")
    i += 1
    if i == len(toks):
        return Reading(number, "", ())
    nxt = toks[i]
    if nxt.kind == "name" and not nxt.spaced:
        if number_text.lstrip("+-") == "0" and nxt.text[0] in "xXoObB":
            raise Refused(f"0{nxt.text} is not a decimal number (no hexadecimal, octal or binary); "
                           "write it in decimal, e.g. ")
        if re.fullmatch(r"[eE]\d+", nxt.text) and re.search("[eE]", toks[i - 1].text):
            raise Refused(f"{number_text}{nxt.text} is not a number (two exponents); write one "
                           "exponent, e.g. ")
    if nxt.kind == "number":
        if nxt.text.startswith(".") and not nxt.spaced:
            raise Refused(f"{number_text}{nxt.text} is not a number (more than one decimal point); "
                           "write one decimal number, e.g. ")
        if (nxt.text == "1" and i + 1 < len(toks) and toks[i + 1].kind == "per"
                and dimension == "angular_rate"):
            raise Refused("1/s (or 1/min) does not say whether radians or revolutions per second; "
                           "write rad/s, rpm, rev/s or deg/s, e.g. ")
        joined = number_text + nxt.text if nxt.spaced and re.fullmatch(r"\d{3}", nxt.text) else None
        fix = f'write "{joined} {" ".join(t.text for t in toks[i + 1:])}" if ' \
              "the space separates thousands, else " if joined else "write "
        raise Refused(f'a second number "{nxt.text}" after {number_text}: a quantity is one number '
                       f"then one unit (a space is not a thousands separator); {fix}one number then a "
                       "unit, e.g. ")
    if nxt.kind == "power" or (nxt.kind in ("per", "times") and i + 1 < len(toks)
                               and toks[i + 1].kind in ("number", "sign")):
        raise Refused("arithmetic on numbers is not evaluated (only a unit takes a power, as in "
                       'm^2); write the value as one number, e.g. "1e3 kN" for 1000 kN, or ')
    if nxt.kind in ("times", "per", "close", "sign"):
        raise Refused(f'"{nxt.text}" between the number and the unit; write the number, a space, '
                       "then the unit, e.g. ")
    parser = _UnitParser(toks, i)
    unit = parser.unit()
    if parser.i < len(toks):  # only a stray ")" stops the top-level unit early
        raise Refused('a ")" without its "("; balance the parentheses, e.g. ')
    return Reading(number, unit, tuple(parser.names))


class _UnitParser:
    """Recursive descent over the unit tokens; builds the canonical expression handed to pint."""

    def __init__(self, toks: list[_Token], i: int):
        self.toks, self.i, self.depth, self.names = toks, i, 0, []

    def peek(self) -> _Token | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def unit(self) -> str:
        out = [self.factor()]
        while (t := self.peek()) is not None and t.kind != "close":
            if t.kind in ("times", "per"):
                self.i += 1
                if self.peek() is None:
                    raise Refused(f'the unit ends with "{t.text}"; complete it, e.g. ')
                out.append("*" if t.kind == "times" else "/")
            elif t.kind in ("name", "open"):  # a space between units is a product
                prev = self.toks[self.i - 1]
                if t.kind == "name" and prev.kind == "name" and prev.text == t.text:
                    raise Refused(f"the unit {t.text} is written twice (a space between units "
                                   f"multiplies them: {t.text} {t.text} is {t.text}^2); write it once, e.g. ")
                out.append("*")
            elif t.kind == "number":
                raise Refused(f'a second number "{t.text}" inside the unit: a quantity is one '
                               "number then one unit, e.g. ")
            elif t.kind == "power":
                raise Refused("one power per unit name (a chain such as m^2^2 is not evaluated); "
                               "write e.g. ")
            else:  # a sign
                raise Refused(f'a "{t.text}" inside the unit; a sign belongs before the number, e.g. ')
            out.append(self.factor())
        return "".join(out)

    def factor(self) -> str:
        t = self.peek()
        if t is None:
            raise Refused("a unit name is missing; write e.g. ")
        if t.kind == "name":
            if t.text.lower() in _NON_FINITE_WORDS:
                raise Refused(f"{t.text} is not a unit; give one finite number then a unit, e.g. ")
            self.i += 1
            self.names.append(t.text)
            out = t.text
        elif t.kind == "open":
            self.i += 1
            self.depth += 1
            inner = self.unit()
            if self.peek() is None:
                raise Refused('a "(" without its ")"; balance the parentheses, e.g. ')
            self.i += 1
            self.depth -= 1
            out = f"({inner})"
        elif t.kind == "close":
            raise Refused('"()" or "( )" holds no unit; remove it, e.g. ' if self.toks[self.i - 1].kind == "open"
                           else 'a ")" in the wrong place; balance the parentheses, e.g. ')
        else:
            raise Refused(f'"{t.text}" where a unit name should be; write e.g. ')
        if (p := self.peek()) is not None and p.kind == "power":
            self.i += 1
            out += f"**{self.exponent()}"
        return out

    def exponent(self) -> int:
        toks, start = self.toks, self.i
        paren = self.peek() is not None and self.peek().kind == "open"
        self.i += paren
        sign = ""
        if (t := self.peek()) is not None and t.kind == "sign":
            sign = t.text
            self.i += 1
        t = self.peek()
        ok = t is not None and t.kind == "number" and t.text.isdigit() and int(t.text) <= MAX_UNIT_EXPONENT
        if ok:
            self.i += 1
            if paren:
                ok = (c := self.peek()) is not None and c.kind == "close"
                self.i += 1
        if not ok:
            got = "".join(x.text for x in toks[start:start + 3]) or "nothing"
            raise Refused(f"a unit's power must be a whole number from -{MAX_UNIT_EXPONENT} to "
                           f"{MAX_UNIT_EXPONENT}, got {got}; write e.g. ")
        return int(sign + t.text)
