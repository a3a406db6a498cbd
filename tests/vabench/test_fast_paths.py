"""The fast paths of the per-answer work (issue 15) give exactly what the general code gives."""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vabench._gc import gc_frozen
from vabench.answer import Answer, _rounded
from vabench.answers import _scan
from vabench.conventions import Convention
from vabench.runlog import Record

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _general_rounding(arr: np.ndarray) -> list:
    """What `Answer.to_json` wrote before its fast path: numpy's rounding with huge values kept."""
    with np.errstate(over="ignore", invalid="ignore"):
        rounded = np.round(arr, 3)
    return np.where(np.isfinite(rounded), rounded, arr).tolist()


def _same_floats(a, b) -> bool:
    """Equal nested lists, NaN equal to NaN and 0.0 told apart from -0.0."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(_same_floats(x, y) for x, y in zip(a, b, strict=True))
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))


@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2, max_side=9), elements=ANY_FLOAT))
def test_rounding_for_the_log_matches_numpys_with_huge_values_kept(arr):
    assert _same_floats(_rounded(arr), _general_rounding(arr))


def test_rounding_huge_values_warns_nothing():
    with np.errstate(all="raise"):
        assert _rounded(np.array([[1e306, 2.00049]])) == [[1e306, 2.0]]
        assert _same_floats(_rounded(np.array([np.nan, 1e306, -np.inf])), [math.nan, 1e306, -math.inf])


def test_answer_json_rounds_every_aid():
    ans = Answer(points=[[1.23456, -0.0001]], box=[1.0005, 2, 3, 4], trace=[[0.1234567, 9.9999]])
    assert ans.to_json() == {"status": "ok", "points": [[1.235, -0.0]], "box": [1.0, 2.0, 3.0, 4.0],
                             "trace": [[0.123, 10.0]]}


NUMBER = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans())
NESTED = st.recursive(st.lists(NUMBER, max_size=5), lambda inner: st.lists(inner, max_size=5), max_leaves=30)


def _leaves_level_by_level(value, depth=1):
    """`_scan._leaves` without the one-pass shortcut for lists of number lists."""
    if depth > _scan._MAX_DEPTH or type(value) is not list:
        return None
    if not value:
        return []
    kinds = set(map(type, value))
    if kinds <= _scan._NUMBER_TYPES:
        leaf = tuple(map(float, value))
        return [leaf] if math.isfinite(sum(leaf)) else None
    if kinds != {list}:
        return None
    out = []
    for v in value:
        inner = _leaves_level_by_level(v, depth + 1)
        if inner is None:
            return None
        out.extend(inner)
    return out


@given(st.one_of(NESTED, st.lists(st.lists(NUMBER, max_size=4), max_size=8)))
def test_the_pairs_shortcut_reads_lists_as_the_general_walk_does(value):
    assert _scan._leaves(value) == _leaves_level_by_level(value)


@given(hnp.arrays(np.float64, st.tuples(st.integers(0, 6), st.just(2)), elements=ANY_FLOAT))
def test_pixel_decoding_is_the_identity_bit_for_bit(xy):
    pixel = Convention.named("pixel")
    with np.errstate(all="ignore"):
        out = pixel.decode(xy, 640, 480)
        general = np.asarray(xy, dtype=np.float64) * (1.0, 1.0) - (0.0, 0.0)
    assert out.tobytes() == general.tobytes()
    assert out is not xy and not np.shares_memory(out, xy)  # callers may keep or change either


def test_a_built_record_is_the_constructed_one():
    fields = {"suite": "s", "id": "1", "task": "trace", "status": "ok", "raw": "[[1, 2]]",
              "metrics": {"mae": 1.0}, "latency_s": 0.5}
    built, made = Record.build(fields), Record(**fields)
    assert built == made and built.to_json() == made.to_json()
    assert built.extra == {} and built.extra is not Record.build(fields).extra
    with pytest.raises(TypeError, match="needs suite, id, task, status"):
        Record.build({"suite": "s", "id": "1", "task": "trace"})
    with pytest.raises(TypeError, match="takes only its fields"):
        Record.build({**fields, "colour": "red"})


FIELD_ORDER = ["suite", "id", "task", "status", "reason", "raw", "format", "parsed", "metrics", "counted", "group",
               "subtask", "latency_s", "usage", "cached"]


def _field_by_field(rec: Record) -> dict:
    """What `Record.to_json` wrote before its fast path: each field read in turn, then ``extra``."""
    return {**{k: getattr(rec, k) for k in FIELD_ORDER}, **rec.extra}


def test_every_way_of_making_a_record_writes_its_fields_in_the_declared_order():
    fields = {"suite": "s", "id": "1", "task": "point", "status": "ok", "raw": "(1, 2)",
              "parsed": {"status": "ok", "points": [[1.0, 2.0]]}, "metrics": {"accuracy": 100.0}, "latency_s": 0.5}
    made = Record(**fields, extra={"request": {"prompt": "p"}})
    full = {k: getattr(made, k) for k in FIELD_ORDER} | {"extra": made.extra}
    shuffled = dict(reversed(list(full.items())))
    records = {
        "constructor": made,
        "build, some fields": Record.build({**fields, "extra": made.extra}),
        "build, every field shuffled": Record.build(shuffled),
        "from_fields": Record.from_fields(dict(full)),
        "from_json": Record.from_json(dict(reversed(list(made.to_json().items())))),
        "replace": made.replace(reason=""),
        "summary_only": made.summary_only(),
    }
    for how, rec in records.items():
        out = rec.to_json()
        assert list(out) == [*FIELD_ORDER, "request"], how
        assert out == _field_by_field(rec), how
    assert all(rec == made for how, rec in records.items() if how != "summary_only")


def test_a_record_carrying_more_than_its_fields_writes_its_fields_only():
    rec = Record("s", "1", "trace", "ok", metrics={"mae": 1.0}, extra={"stage": "x"})
    object.__setattr__(rec, "note", "not a field")  # e.g. a subclass's own attribute
    assert rec.to_json() == _field_by_field(rec) and "note" not in rec.to_json()
    empty = Record("s", "2", "trace", "ok")
    assert "extra" not in empty.to_json() and empty.to_json() == _field_by_field(empty)


def test_from_fields_wants_every_field():
    with pytest.raises(TypeError, match="all 16 fields"):
        Record.from_fields({"suite": "s", "id": "1", "task": "trace", "status": "ok"})


def test_the_summary_copy_drops_the_answer_only():
    rec = Record("s", "1", "point", "ok", raw="(1, 2)", format={"syntax": "tuples", "convention": "pixel"},
                 parsed={"status": "ok", "points": [[1.0, 2.0]]}, metrics={"accuracy": 100.0}, usage={"tokens": 3},
                 subtask="left", extra={"stage": "x"})
    slim = rec.summary_only()
    assert (slim.raw, slim.format, slim.parsed, slim.usage) == (None, None, None, None)
    assert slim.replace(raw=rec.raw, format=rec.format, parsed=rec.parsed, usage=rec.usage) == rec
    assert rec.raw == "(1, 2)", "the full record is untouched"


def test_gc_frozen_leaves_others_freezes_alone_and_restores():
    assert gc.get_freeze_count() == 0
    with gc_frozen():
        assert gc.get_freeze_count() > 0
    assert gc.get_freeze_count() == 0
    gc.freeze()
    try:
        before = gc.get_freeze_count()
        with gc_frozen():
            pass
        assert gc.get_freeze_count() == before, "a freeze made by someone else stays"
    finally:
        gc.unfreeze()


@given(st.one_of(
    st.dictionaries(st.text(max_size=5),
                    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=5)), max_size=5),
    st.dictionaries(st.text(max_size=3), st.one_of(st.tuples(st.integers()), st.lists(st.floats(), max_size=2),
                                                    st.just(b"x"), st.integers()), max_size=3),
))
def test_jsonable_of_a_plain_dict_is_what_the_json_round_trip_gives(value):
    import json

    from vabench.runner._session import jsonable

    got = jsonable(value)
    assert got is not value
    reference = json.loads(json.dumps(value, default=str))
    assert json.dumps(got, sort_keys=True) == json.dumps(reference, sort_keys=True)
    assert [type(v) for v in got.values()] == [type(v) for v in reference.values()]


_COORD = st.one_of(st.floats(-50, 700), st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 640.0, 480.0]))


@given(st.lists(st.tuples(_COORD, _COORD), min_size=1, max_size=12),
       st.lists(st.tuples(_COORD, _COORD, _COORD, _COORD), min_size=1, max_size=4),
       st.sampled_from([None, (640, 480), (1, 1)]))
def test_a_boxes_only_region_answers_few_points_as_the_array_path_does(pts, boxes, size):
    from vabench import region as region_module
    from vabench.region import Region

    region = Region(boxes=boxes, size=size)
    fast = region.contains(pts)
    saved = region_module._FEW
    region_module._FEW = -1  # every call takes the array path
    try:
        general = region.contains(pts)
    finally:
        region_module._FEW = saved
    assert fast.dtype == general.dtype == bool
    assert fast.tolist() == general.tolist()
