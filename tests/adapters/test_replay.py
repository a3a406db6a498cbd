"""Replay: answers from a JSONL file, matched by id; required arguments; clear errors."""

from __future__ import annotations

import asyncio
import json

import pytest
from vabench.adapters.replay import ReplayAdapter

from vabench import ImageRef, Region, Sample
from vabench.adapter import AdapterError


def sample(sid, suite="s", **meta):
    return Sample(id=sid, suite=suite, task="point", images=(ImageRef(data=b"-"),), width=640, height=480,
                  instruction="i", region=Region(boxes=[0, 0, 1, 1]), meta=meta)


def write(tmp_path, lines):
    path = tmp_path / "answers.jsonl"
    path.write_text("".join((json.dumps(x) if not isinstance(x, str) else x) + "\n" for x in lines))
    return str(path)


def text(adapter, s):
    return asyncio.run(adapter.predict(s)).text


def test_missing_arguments_are_listed():
    with pytest.raises(ValueError) as info:
        ReplayAdapter(syntax="tuples")
    msg = str(info.value)
    assert "--model-arg path=" in msg and "--model-arg convention=" in msg and "syntax=…" not in msg
    assert "padded999" in msg and "tuples" in msg


def test_bad_syntax_convention_and_file(tmp_path):
    path = write(tmp_path, [{"id": 1, "text": "x"}])
    with pytest.raises(ValueError, match="unknown answer syntax .xml.; known syntaxes: .*tuples"):
        ReplayAdapter(path=path, syntax="xml", convention="unit")
    with pytest.raises(ValueError, match="known conventions"):
        ReplayAdapter(path=path, syntax="tuples", convention="inches")
    with pytest.raises(ValueError, match="does not exist"):
        ReplayAdapter(path=str(tmp_path / "nope.jsonl"), syntax="tuples", convention="unit")


def test_robopoint_answer_file_replays_as_is(tmp_path):
    # RoboPoint's model_vqa output: question_id, prompt, text, answer_id, model_id, metadata.
    path = write(tmp_path, [
        {"question_id": 0, "prompt": "p", "text": "[(0.5, 0.5)]", "answer_id": "a", "model_id": "rp", "metadata": {}},
        {"question_id": 1, "prompt": "p", "text": "[(0.1, 0.2)]", "answer_id": "b", "model_id": "rp", "metadata": {}},
    ])
    r = ReplayAdapter(path=path, syntax="tuples", convention="unit")
    assert len(r) == 2 and text(r, sample("1")) == "[(0.1, 0.2)]"
    assert r.output_format(sample("1")).convention.name == "unit"
    # A sample whose id differs but which records the question id is still found.
    assert text(r, sample("w2p-0", question_id=0)) == "[(0.5, 0.5)]"


@pytest.mark.parametrize("key", ["text", "answer", "prediction", "response"])
def test_answer_keys(tmp_path, key):
    r = ReplayAdapter(path=write(tmp_path, [{"id": "a", key: "ans"}]), syntax="json", convention="pixel")
    assert text(r, sample("a")) == "ans"


def test_suite_field_disambiguates_and_duplicates_are_refused(tmp_path):
    path = write(tmp_path, [{"id": "a", "suite": "s1", "text": "one"}, {"id": "a", "suite": "s2", "text": "two"}])
    r = ReplayAdapter(path=path, syntax="json", convention="pixel")
    assert text(r, sample("a", suite="s2")) == "two"
    dup = write(tmp_path, [{"id": "a", "text": "one"}, {"id": "a", "text": "two"}])
    with pytest.raises(ValueError, match="line 1"):
        ReplayAdapter(path=dup, syntax="json", convention="pixel")


def test_bad_lines_name_file_and_line(tmp_path):
    with pytest.raises(ValueError, match=r"answers.jsonl:2: not a JSON line"):
        ReplayAdapter(path=write(tmp_path, [{"id": 1, "text": "x"}, "{oops"]), syntax="json", convention="pixel")
    with pytest.raises(ValueError, match=r":1: the line has no answer text \(text, answer"):
        ReplayAdapter(path=write(tmp_path, [{"id": 1, "score": 3}]), syntax="json", convention="pixel")
    with pytest.raises(ValueError, match=r"no id \(id or question_id\)"):
        ReplayAdapter(path=write(tmp_path, [{"text": "x"}]), syntax="json", convention="pixel")


def test_unanswered_sample_is_an_error(tmp_path):
    r = ReplayAdapter(path=write(tmp_path, [{"id": "a", "text": "x"}]), syntax="json", convention="pixel")
    with pytest.raises(AdapterError, match="no answer in "):
        text(r, sample("b"))
