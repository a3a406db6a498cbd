"""The two worked examples of docs/bring-your-own-model.md, run as written on that page."""

from __future__ import annotations

import asyncio
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _helpers import fake_server_module
from PIL import Image

from vabench import ImageRef, Sample, registry

DOC = Path(__file__).parents[2] / "docs" / "bring-your-own-model.md"


def _doc_files() -> dict[str, str]:
    """``{filename: text}`` of every fenced block whose first line is ``# file: NAME``."""
    blocks = re.findall(r"```[a-z]*\n# file: (\S+)\n(.*?)```", DOC.read_text(), flags=re.S)
    return {name: body for name, body in blocks}


def _doc_command(word: str) -> list[str]:
    """The shell command of the page's bash block that contains ``word``, as argv."""
    for block in re.findall(r"```bash\n(.*?)```", DOC.read_text(), flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            if word in line:
                return line.split("#")[0].split()
    raise AssertionError(f"no bash block with {word!r} in {DOC}")


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    """The page's files in a temp folder on sys.path, with a dist-info declaring the entry point."""
    files = _doc_files()
    assert {"my_presets.py", "brightest.py", "pyproject.toml"} <= set(files)
    for name in ("my_presets.py", "brightest.py"):
        (tmp_path / name).write_text(files[name])
    entry = re.search(r'\[project.entry-points."vabench.adapters"\]\n(.*?)$', files["pyproject.toml"], re.S).group(1)
    info = tmp_path / "my_vabench_plugin-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-vabench-plugin\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text('[vabench.adapters]\n' + entry.replace('"', "").strip() + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry._plugins_loaded.discard("adapter")
    yield tmp_path
    registry._REGISTRY["adapter"].pop("brightest", None)
    registry._plugins_loaded.discard("adapter")
    for mod in ("my_presets", "brightest"):
        sys.modules.pop(mod, None)


def _scene(w, h, bright):
    im = Image.new("RGB", (w, h), (20, 20, 20))
    im.putpixel(bright, (255, 255, 255))
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return Sample(id="b", suite="t", task="point", images=(ImageRef(data=buf.getvalue()),), width=w, height=h,
                  instruction="put the cup on the free space.")


def test_preset_example(plugin_dir):
    reply = "[(0.25, 0.5), (0.3, 0.5)]"
    with fake_server_module().FakeOpenAIServer(reply=reply) as srv:
        a = registry.build("adapter", "openai", preset="my_presets:POINTER", base_url=srv.url, model="my-pointer")
        s = _scene(40, 30, (3, 4))

        async def go():
            try:
                return await a.predict(s)
            finally:
                await a.aclose()

        pred = asyncio.run(go())
    assert a.tasks == frozenset({"point", "choice"})
    text = srv.requests[0].body["messages"][-1]["content"][-1]["text"]
    assert text.startswith("put the cup on the free space. Point to free space") and "between 0 and 1" in text
    fmt = a.output_format(s)
    assert (fmt.syntax, fmt.convention.name) == ("tuples", "unit") and pred.text == reply
    from vabench.answers import parse

    parsed = parse(pred.text, syntax=fmt.syntax, convention=fmt.convention, width=40, height=30, task="point")
    np.testing.assert_allclose(parsed.points, [[10, 15], [12, 15]])


def test_entry_point_adapter_example(plugin_dir):
    assert "brightest" in registry.names("adapter")
    a = registry.build("adapter", "brightest", steps=5)
    assert a.spec.args == {"steps": 5}
    s = _scene(40, 30, (31, 7))
    pred = asyncio.run(a.predict(s))
    np.testing.assert_allclose(pred.answer.points, [[31.5, 7.5]])
    trace_sample = Sample(id="t", suite="t", task="trace", images=s.images, width=40, height=30, instruction="go")
    trace = asyncio.run(a.predict(trace_sample)).answer.trace
    assert trace.shape == (5, 2)
    np.testing.assert_allclose(trace[[0, -1]], [[20, 15], [31.5, 7.5]])


def test_entry_point_adapter_runs_through_the_cli(plugin_dir, tmp_path):
    argv = _doc_command("--model brightest")
    assert argv[:2] == ["vabench", "run"]
    cmd = [sys.executable, "-m", "vabench", *argv[1:], "--limit", "3", "--out", str(tmp_path / "run"), "--quiet"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_dir), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    recs = [json.loads(x) for x in (tmp_path / "run" / "samples.jsonl").read_text().splitlines()]
    assert len(recs) == 3 and all(r["parsed"]["status"] == "ok" for r in recs)
    header = json.loads((tmp_path / "run" / "run.json").read_text())
    assert header["adapter"]["name"] == "brightest" and header["adapter"]["args"]["steps"] == 8
