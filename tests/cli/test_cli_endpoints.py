"""`vabench run` against endpoints that fail: fast, bounded, named, and nothing secret on disk.

Each test drives the CLI in a subprocess against the loopback server (127.0.0.1 only).
"""

from __future__ import annotations

import json
import socket

import _cli_fixtures as F
import fake_openai_server
import pytest

SUITE = ["--suite", "mini-point", "--limit", "8", "--concurrency", "4", "--quiet"]


def _run(tmp_path, url, *extra, check=None, timeout=90):
    return F.vabench("run", "--model", "openai", "--model-arg", "model=m", "--model-arg", f"base_url={url}",
                     *SUITE, "--out", str(tmp_path / "run"), *extra, cwd=tmp_path, check=check, timeout=timeout)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again on exit: nothing listens there


def test_unreachable_endpoint_stops_before_the_run_naming_cause_and_url(tmp_path):
    port = _closed_port()
    proc = _run(tmp_path, f"http://127.0.0.1:{port}/v1", check=1)
    err = proc.stderr.strip()
    assert err.startswith("vabench run: error: cannot reach the model server")
    assert f"127.0.0.1:{port}" in err and "connection refused" in err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()  # no empty run folder is left behind


def test_server_that_always_fails_ends_with_the_cause_and_a_bounded_number_of_requests(tmp_path):
    with fake_openai_server.FakeOpenAIServer(faults=lambda body, n: "500") as srv:
        proc = _run(tmp_path, srv.url, "--model-arg", "give_up_after=1.5", "--model-arg", "breaker_cooldown=0.2",
                    "--model-arg", "backoff_base=0.05", check=1)
        sent = len(srv.requests)
    recs = F.lines(tmp_path / "run")
    assert len(recs) == 8 and all(r["status"] == "error" for r in recs)
    # the pool was given up: later samples fail at once instead of cycling through cool-downs
    assert any("no endpoint has answered" in r["reason"] for r in recs)
    assert all("HTTP 500" in r["reason"] for r in recs)
    assert sent <= 8 * 8
    # the end of run names the top reasons with counts
    assert "top failure reasons:" in proc.stderr and "× " in proc.stderr and "HTTP 500" in proc.stderr


def test_a_server_asking_for_a_days_wait_ends_the_run_at_once(tmp_path):
    with fake_openai_server.FakeOpenAIServer(faults=lambda body, n: "429-retry-after", retry_after=86400) as srv:
        proc = _run(tmp_path, srv.url, check=1, timeout=60)  # default options: no knob turned
        sent = len(srv.requests)
    recs = F.lines(tmp_path / "run")
    assert len(recs) == 8 and all(r["status"] == "error" and r["retryable"] is True for r in recs)
    assert all("86400" in r["reason"] for r in recs)
    assert sent <= 4  # only the requests already in flight reached the server
    # Those that reached it were refused by max_retry_after; the breaker then closed the endpoint for the rest.
    too_long = "the server asked to wait 86400s, longer than max_retry_after=60s. Try again later (--resume) or raise max_retry_after."
    closed = "gave up: every endpoint is closed past this request's retry budget ("
    assert sum(r["reason"].endswith(too_long) for r in recs) == sent
    assert sum(r["reason"].startswith(closed) for r in recs) == 8 - sent
    assert too_long in proc.stderr and closed in proc.stderr


def test_cached_answers_are_reported_on_the_console(tmp_path):
    with fake_openai_server.FakeOpenAIServer(reply='{"points": [[500, 500]]}') as srv:
        first = _run(tmp_path, srv.url, check=0)
        assert "response cache" not in first.stdout
        second = F.vabench("run", "--model", "openai", "--model-arg", "model=m", "--model-arg", f"base_url={srv.url}",
                           *SUITE, "--out", str(tmp_path / "again"), cwd=tmp_path, check=0)
        assert len(srv.requests) == 8
    assert "8 answer(s) came from the response cache" in second.stdout


def test_credentials_in_urls_and_arguments_never_reach_the_run_folder(tmp_path):
    secret = "Hunter2SecretValue"
    with fake_openai_server.FakeOpenAIServer(reply=f'{{"points": [[500, 500]]}} {secret.upper()}') as srv:
        url = srv.url.replace("http://", f"http://alice:{secret}@") + f"?api_key={secret}"
        proc = _run(tmp_path, url, "--model-arg", f"cache_namespace=ns-{secret[:4]}", check=0)
    header = F.header(tmp_path / "run")
    assert "***" in header["command"] and "***" in json.dumps(header["adapter"]["args"])
    for path in (tmp_path / "run").iterdir():
        assert secret.lower() not in path.read_text().lower(), path.name
    assert secret.lower() not in (proc.stdout + proc.stderr).lower()


_NOT_FINITE = "backoff_base, backoff_cap, max_retry_after and retry_budget must be finite and not negative"


@pytest.mark.parametrize(("arg", "message"), [
    ("retry_budget=-1", _NOT_FINITE),
    ("give_up_after=inf", "give_up_after must be a positive number of seconds, got inf"),
    ("max_retry_after=nan", _NOT_FINITE),
])
def test_unbounded_wait_options_are_refused(tmp_path, arg, message):
    proc = _run(tmp_path, "http://127.0.0.1:9/v1", "--model-arg", arg, check=2)
    assert proc.stderr == f"vabench run: error: openai: {message}\n"  # refused as unbounded, not as unknown
