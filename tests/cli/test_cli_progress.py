"""Long steps say what they do (and roughly how long) before they start; the wording a user
reads at the end of judge, run --execute and bad arguments."""

from __future__ import annotations

import json

import pytest
from _cli_fixtures import trace_suite

from vabench.cli import main


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_synth_says_what_it_generates_and_roughly_how_long(tmp_path, capsys):
    code, out, err = _cli(capsys, "synth", "--kind", "trace", "--n", "3", "--out", str(tmp_path / "s"))
    assert code == 0
    assert err.startswith(f"generating 3 trace items into {tmp_path / 's'} (rendering synthetic scenes; a few seconds)")


@pytest.fixture
def trace_run(tmp_path, capsys):
    suite = trace_suite(tmp_path / "t", n=3)
    answers = tmp_path / "answers.jsonl"
    answers.write_text("".join(json.dumps({"id": f"t{i:03d}", "text": "[[5, 5], [30, 20], [60, 40]]"}) + "\n"
                               for i in range(3)))
    code, _, _ = _cli(capsys, "run", "--model", "replay", "--model-arg", f"path={answers}", "--model-arg",
                      "syntax=json", "--model-arg", "convention=pixel", "--suite", str(suite),
                      "--out", str(tmp_path / "run"), "--quiet")
    assert code == 0
    return tmp_path / "run"


def test_judge_announces_its_work_and_reads_well(trace_run, capsys):
    import fake_openai_server

    with fake_openai_server.FakeOpenAIServer(reply=lambda body: "Score: 6") as srv:
        code, out, err = _cli(capsys, "judge", str(trace_run), "--judge", "judge-model",
                              "--judge-arg", f"base_url={srv.url}", "--judge-arg", "max_retries=0")
    assert code == 0
    assert "judging 3 trace(s) of t-trace with judge-model (a reply per trace, 4 request(s) in flight)" in err
    assert "1 reply per trace)" in out and "reply/trace" not in out


def test_judge_without_a_key_points_at_a_local_judge_too(trace_run, capsys, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    code, _, err = _cli(capsys, "judge", str(trace_run), "--judge", "gpt-4.1")
    assert code == 2
    assert "OPENAI_API_KEY" in err and "--judge-arg base_url=http://HOST:PORT/v1" in err


def test_leaderboard_announces_the_gallery(trace_run, tmp_path, capsys):
    code, _, err = _cli(capsys, "leaderboard", str(trace_run), "--out", str(tmp_path / "rep"), "--gallery", "2",
                        "--no-reported")
    assert code == 0
    assert "rendering the gallery: up to 2 image(s) for each of 1 run and suite pair(s)" in err


def test_run_execute_prints_the_exec_summary(tmp_path, capsys):
    code, out, _ = _cli(capsys, "run", "--model", "oracle", "--suite", "mini-point", "--limit", "2", "--execute",
                        "--out", str(tmp_path / "run"), "--quiet")
    assert code == 0
    assert "success = end point within 0.05 m of the goal" in out
    table = out.split("success = ")[0]
    assert "mini-point" in table and "end_error_m" in table


def test_a_bad_model_arg_does_not_suggest_another_models_argument(tmp_path, capsys):
    code, _, err = _cli(capsys, "run", "--model", "center", "--model-arg", "seed", "--suite", "mini-point")
    assert code == 2 and "path=answers.jsonl" not in err and "`vabench models`" in err
