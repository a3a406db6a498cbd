"""Reading and writing JSON lines fast without changing what they mean.

orjson parses several times faster than the standard library, but reads integers past the
64-bit range as floats and refuses NaN tokens, both of which ``json`` reads exactly. A line is
therefore handed to orjson only when it holds no run of 19 or more digits, and any line orjson
refuses goes to ``json``, whose values and error messages stay the reference.

Writing, orjson is about three times faster than ``json.dumps``; its output is compact (no
space after ``,`` and ``:``) and holds the same values. `orjson_line` refuses whatever orjson
would write otherwise than ``json`` or not at all, so its callers fall back to ``json`` there.
"""

from __future__ import annotations

import json
from typing import Any

import orjson

__all__ = ["NOT_READ", "loads_line", "orjson_line", "orjson_read"]

_DIGITS_TO_ZERO = bytes.maketrans(b"123456789", b"000000000")
_LONG_RUN = b"0" * 19


#: What `orjson_read` returns for a line it leaves to ``json``.
NOT_READ = object()


def orjson_read(raw: bytes) -> Any:
    """The value of ``raw`` when orjson reads it exactly as json would, else `NOT_READ`."""
    if raw.translate(_DIGITS_TO_ZERO).find(_LONG_RUN) < 0:
        try:
            return orjson.loads(raw)
        except orjson.JSONDecodeError:
            pass
    return NOT_READ


def loads_line(raw: bytes) -> Any:
    """``json.loads(raw.decode("utf-8"))``, answered by orjson when it reads ``raw`` the same way.

    Raises what json raises: ``json.JSONDecodeError`` (a ValueError) for bad JSON,
    ``UnicodeDecodeError`` for bytes that are not UTF-8, RecursionError for deep nesting."""
    value = orjson_read(raw)
    return value if value is not NOT_READ else json.loads(raw.decode("utf-8"))


#: Types orjson would write although ``json`` writes them otherwise (subclasses of built-in
#: types, e.g. NumPy scalars) or refuses them (dataclasses, datetimes): left to ``json``.
_WRITE_OPTIONS = orjson.OPT_PASSTHROUGH_SUBCLASS | orjson.OPT_PASSTHROUGH_DATACLASS | orjson.OPT_PASSTHROUGH_DATETIME


def orjson_line(value: Any) -> bytes | None:
    """``value`` as one compact line of UTF-8 JSON, NaN and infinities written as ``null``; None
    when orjson cannot write it as ``json`` would (integers past 64 bits, keys that are not
    strings, subclasses of built-in types, lone surrogates): the caller then uses ``json``."""
    try:
        return orjson.dumps(value, option=_WRITE_OPTIONS)
    except orjson.JSONEncodeError:  # a TypeError
        return None
