"""`vabench._json.orjson_line`: orjson writes a line only where it holds the values json writes
(NaN and infinities as null), and refuses what it would write otherwise."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vabench._json import orjson_line


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


JSONISH = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**63 - 1) | st.floats() | st.text(),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=20,
)


@given(JSONISH)
def test_a_line_holds_the_values_json_would_write(value):
    line = orjson_line(value)
    assert line is not None and b"\n" not in line
    reference = json.dumps(_finite(value), ensure_ascii=False, allow_nan=False)
    assert json.loads(line.decode("utf-8")) == json.loads(reference)


def test_lines_are_compact_utf8():
    assert orjson_line({"id": "é", "m": [1.5, float("nan"), float("inf")]}) == '{"id":"é","m":[1.5,null,null]}'.encode()


@pytest.mark.parametrize("value", [
    {"n": 2**64},  # json writes it exactly; orjson cannot
    {1: "a"},  # json turns the key into "1"
    {"x": np.float64(0.1)},  # a float subclass: json writes it with float's repr
    {"s": "\ud800"},  # a lone surrogate is not UTF-8
    {"when": __import__("datetime").date(2026, 1, 1)},  # json refuses it; so must the line
])
def test_what_orjson_would_write_otherwise_is_left_to_json(value):
    assert orjson_line(value) is None
