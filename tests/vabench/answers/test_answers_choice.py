"""Choice answers: `parse` delegates to `metrics.match_choice` and turns None into a status."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vabench.answers import parse

CHOICES = ("left of the bowl", "right of the bowl", "behind the bowl")


@pytest.fixture
def calls(monkeypatch):
    """A stand-in `metrics.match_choice` that records what it was given."""
    seen: list[tuple] = []

    def match_choice(response, choices, letters=None):
        seen.append((response, tuple(choices), letters))
        return "B" if "right" in response else None

    import vabench.metrics

    monkeypatch.setattr(vabench.metrics, "match_choice", match_choice)
    return seen


def _choice(text, **kw):
    args = {"syntax": "choice", "convention": "pixel", "width": 640, "height": 480, "task": "choice"} | kw
    return parse(text, choices=CHOICES, **args)


def test_delegates_with_choices_and_letters(calls):
    ans = _choice("It is to the right.", letters=("A", "B", "C"))
    assert ans.status == "ok" and ans.choice == "B"
    assert calls == [("It is to the right.", CHOICES, ("A", "B", "C"))]


def test_answer_section_and_think_are_removed_before_matching(calls):
    ans = _choice("<think>left? right?</think><Description>..</Description><Answer>right</Answer>")
    assert ans.choice == "B"
    assert calls[-1][0] == "right"


def test_choice_task_with_a_coordinate_syntax_still_reads_a_choice(calls):
    assert _choice("right", syntax="fsd").choice == "B"


def test_choice_needs_no_image_size(calls):
    assert _choice("right", width=0, height=0).choice == "B"


@pytest.mark.parametrize(
    ("text", "status"),
    [("", "empty"), ("<think>hmm", "empty"), ("I cannot tell from this image.", "refused"), ("maybe", "malformed")],
)
def test_no_option_named_gives_a_status(calls, text, status):
    ans = _choice(text)
    assert ans.status == status and ans.choice is None and ans.reason


def test_real_match_choice():
    assert _choice("The answer is (B).").choice == "B"
    assert _choice("<think>A or C?</think>C").choice == "C"
    assert _choice("A or B, hard to say.").status == "malformed"


@given(st.text(max_size=120) | st.sampled_from(["(B)", "<Answer>C</Answer>", "<think>", "A B C"]))
def test_real_match_choice_path_never_raises(text):
    ans = _choice(text)
    assert ans.status in {"ok", "empty", "malformed", "refused"}
    assert (ans.choice is not None) == ans.ok
