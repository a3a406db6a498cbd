"""docs/python-api.md: its python blocks run as written, in order, in an empty folder."""

from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).parents[3] / "docs" / "python-api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def test_the_worked_example_runs(tmp_path, monkeypatch):
    blocks = _blocks()
    assert len(blocks) >= 5 and any("score_sample" in b for b in blocks) and any("samples_df" in b for b in blocks)
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "python_api_doc"}
    for i, code in enumerate(blocks):
        exec(compile(code, f"{DOC}:block{i + 1}", "exec"), namespace)
    assert (tmp_path / "runs" / "center" / "run.json").is_file() and (tmp_path / "runs" / "center-er1").is_dir()


def test_the_cli_line_it_names_resumes_the_python_run(tmp_path, monkeypatch):
    import subprocess
    import sys

    line = re.search(r"`(vabench run --model center [^`]*)`", DOC.read_text(encoding="utf-8")).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(_blocks()[0], f"{DOC}:block1", "exec"), {"__name__": "python_api_doc"})
    before = (tmp_path / "runs" / "center" / "samples.jsonl").read_text()
    proc = subprocess.run([sys.executable, "-m", "vabench", *line.split()[1:], "--quiet"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "runs" / "center" / "samples.jsonl").read_text() == before
