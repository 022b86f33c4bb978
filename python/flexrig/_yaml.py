# SPDX-License-Identifier: GPL-3.0-or-later
"""A reader of the YAML that flexrig itself writes (a run's config.yaml).

config.yaml is what `flexrig check` prints: block mappings by indentation,
sequences of mappings (``- key: value``), flow sequences (``[0, 1]``),
double-quoted strings, plain scalars and ``#`` comments.  That subset is
read here with the standard library alone; anything outside it is a
ValueError, not a guess.  This is not a general YAML parser.

Numbers follow flexrig export's rule: a plain scalar made only of digits,
signs, dots and exponents that reads as a finite number is a number (an
int when it is a whole-number literal, else a float); ``true`` and
``false`` are booleans; ``~``, ``null`` and an empty value are None;
everything else is a string.
"""

import math
import re

_NUMBER_CHARS = re.compile(r"^[0-9+\-.eE]+$")
_INTEGER = re.compile(r"^[+-]?[0-9]+$")
_ESCAPES = {'"': '"', "\\": "\\", "/": "/", "n": "\n", "t": "\t", "r": "\r", "0": "\0",
            "a": "\a", "b": "\b", "e": "\x1b", "f": "\f", "v": "\v", " ": " "}


class _Line:
    __slots__ = ("indent", "text", "lineno")

    def __init__(self, indent, text, lineno):
        self.indent, self.text, self.lineno = indent, text, lineno


def _error(lineno, what):
    return ValueError(f"config.yaml:{lineno}: {what} (not the YAML flexrig writes)")


def _strip_comment(s):
    """s without a trailing `# comment` (one outside quotes)."""
    quote = None
    i = 0
    while i < len(s):
        c = s[i]
        if quote == '"' and c == "\\":
            i += 2
            continue
        if quote:
            if c == quote:
                if quote == "'" and s[i + 1:i + 2] == "'":
                    i += 2
                    continue
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "#" and (i == 0 or s[i - 1] in " \t"):
            return s[:i].rstrip()
        i += 1
    return s.rstrip()


def _double_quoted(s, lineno):
    """The string of a double-quoted scalar s (quotes included); its end index."""
    out = []
    i = 1
    while i < len(s):
        c = s[i]
        if c == '"':
            return "".join(out), i + 1
        if c == "\\":
            e = s[i + 1:i + 2]
            if e == "x":
                out.append(chr(int(s[i + 2:i + 4], 16)))
                i += 4
                continue
            if e == "u":
                out.append(chr(int(s[i + 2:i + 6], 16)))
                i += 6
                continue
            if e not in _ESCAPES:
                raise _error(lineno, f"unknown escape \\{e}")
            out.append(_ESCAPES[e])
            i += 2
            continue
        out.append(c)
        i += 1
    raise _error(lineno, "a string without its closing quote")


def _single_quoted(s, lineno):
    out = []
    i = 1
    while i < len(s):
        if s[i] == "'":
            if s[i + 1:i + 2] == "'":
                out.append("'")
                i += 2
                continue
            return "".join(out), i + 1
        out.append(s[i])
        i += 1
    raise _error(lineno, "a string without its closing quote")


def plain_scalar(s):
    """A plain (unquoted) scalar's value: None, an int, a float or a str."""
    if s in ("", "~", "null", "Null", "NULL"):
        return None
    if s in ("true", "True", "TRUE", "false", "False", "FALSE"):
        return s[0] in "tT"
    if _NUMBER_CHARS.match(s):
        try:
            v = float(s)
        except ValueError:
            return s
        if math.isfinite(v):
            return int(s) if _INTEGER.match(s) else v
    return s


def _flow(s, i, lineno):
    """A flow sequence or scalar starting at s[i]; (value, index after it)."""
    while i < len(s) and s[i] == " ":
        i += 1
    if i < len(s) and s[i] == "[":
        items = []
        i += 1
        while True:
            while i < len(s) and s[i] == " ":
                i += 1
            if i < len(s) and s[i] == "]":
                return items, i + 1
            v, i = _flow(s, i, lineno)
            items.append(v)
            while i < len(s) and s[i] == " ":
                i += 1
            if i < len(s) and s[i] == ",":
                i += 1
            elif i < len(s) and s[i] == "]":
                return items, i + 1
            else:
                raise _error(lineno, "a flow sequence without its closing ]")
    if i < len(s) and s[i] == '"':
        v, n = _double_quoted(s[i:], lineno)
        return v, i + n
    if i < len(s) and s[i] == "'":
        v, n = _single_quoted(s[i:], lineno)
        return v, i + n
    if i < len(s) and s[i] == "{":
        return _flow_map(s, i + 1, lineno)
    j = i
    while j < len(s) and s[j] not in ",]}":
        j += 1
    return plain_scalar(s[i:j].strip()), j


def _flow_map(s, i, lineno):
    """A flow mapping after its {: {} or {key: value, ...}; (dict, index after the })."""
    d = {}
    while True:
        while i < len(s) and s[i] == " ":
            i += 1
        if i < len(s) and s[i] == "}":
            return d, i + 1
        if i < len(s) and s[i] in "\"'":
            key, n = (_double_quoted if s[i] == '"' else _single_quoted)(s[i:], lineno)
            i += n
        else:
            j = i
            while j < len(s) and s[j] not in ":,}":
                j += 1
            key, i = s[i:j].strip(), j
        if i >= len(s) or s[i] != ":":
            raise _error(lineno, "a flow mapping's key without its colon")
        v, i = _flow(s, i + 1, lineno)
        d[key] = v
        while i < len(s) and s[i] == " ":
            i += 1
        if i < len(s) and s[i] == ",":
            i += 1
        elif i < len(s) and s[i] == "}":
            return d, i + 1
        else:
            raise _error(lineno, "a flow mapping without its closing }")


def _value(s, lineno):
    """The value after `key:` or `- ` on one line."""
    v, i = _flow(s, 0, lineno)
    if s[i:].strip():
        raise _error(lineno, f"unexpected text after a value: {s[i:].strip()!r}")
    return v


def _split_key(text, lineno):
    """`key: value` or `key:` -> (key, value text or None)."""
    if text.startswith(('"', "'")):
        key, n = (_double_quoted if text[0] == '"' else _single_quoted)(text, lineno)
        rest = text[n:]
        if not rest.startswith(":"):
            raise _error(lineno, "a quoted key without its colon")
        rest = rest[1:]
    else:
        m = re.match(r"^([^:]*?):(?: (.*)|)$", text)
        if not m:
            return None, None
        key, rest = m.group(1), m.group(2) or ""
    rest = rest.strip()
    return key, (rest if rest else None)


def _is_mapping_item(rest, lineno):
    """Is the text after `- ` a `key: value` (a mapping) rather than a value?"""
    if rest[0] == "[":
        return False
    if rest[0] in "\"'":
        _, n = (_double_quoted if rest[0] == '"' else _single_quoted)(rest, lineno)
        return rest[n:n + 1] == ":"
    return _split_key(rest, lineno)[0] is not None


def _is_item(text):
    return text == "-" or text.startswith("- ")


def _parse_node(lines, i, indent):
    if _is_item(lines[i].text):
        return _parse_seq(lines, i, indent)
    return _parse_map(lines, i, indent)


def _parse_map(lines, i, indent):
    d = {}
    while i < len(lines) and lines[i].indent == indent and not _is_item(lines[i].text):
        ln = lines[i]
        key, rest = _split_key(ln.text, ln.lineno)
        if key is None:
            raise _error(ln.lineno, f"expected `key: value`, got {ln.text!r}")
        if key in d:
            raise _error(ln.lineno, f"the key {key!r} twice")
        i += 1
        if rest is not None:
            d[key] = _value(rest, ln.lineno)
        elif i < len(lines) and lines[i].indent > indent:
            d[key], i = _parse_node(lines, i, lines[i].indent)
        elif i < len(lines) and lines[i].indent == indent and _is_item(lines[i].text):
            d[key], i = _parse_seq(lines, i, indent)
        else:
            d[key] = None
    if i < len(lines) and lines[i].indent > indent:
        raise _error(lines[i].lineno, "a line indented deeper than its mapping")
    return d, i


def _parse_seq(lines, i, indent):
    items = []
    while i < len(lines) and lines[i].indent == indent and _is_item(lines[i].text):
        ln = lines[i]
        rest = ln.text[2:].strip() if ln.text != "-" else ""
        if not rest:
            i += 1
            if i < len(lines) and lines[i].indent > indent:
                v, i = _parse_node(lines, i, lines[i].indent)
                items.append(v)
            else:
                items.append(None)
            continue
        if _is_mapping_item(rest, ln.lineno):
            # `- key: value`: a mapping whose keys line up two columns in
            lines[i] = _Line(indent + 2, rest, ln.lineno)
            v, i = _parse_map(lines, i, indent + 2)
            items.append(v)
        else:
            items.append(_value(rest, ln.lineno))
            i += 1
    return items, i


def loads(text):
    """The value of the YAML document in text (a dict for a config.yaml)."""
    lines = []
    for n, raw in enumerate(text.splitlines(), 1):
        if "\t" in raw[:len(raw) - len(raw.lstrip())]:
            raise _error(n, "a tab in the indentation")
        body = _strip_comment(raw)
        if not body.strip():
            continue
        stripped = body.lstrip(" ")
        if stripped in ("---", "..."):
            continue
        lines.append(_Line(len(body) - len(stripped), stripped, n))
    if not lines:
        return None
    v, i = _parse_node(lines, 0, lines[0].indent)
    if i != len(lines):
        raise _error(lines[i].lineno, "a line outside the document's structure")
    return v
