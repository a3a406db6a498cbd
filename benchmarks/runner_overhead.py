"""How much the runner adds over merely loading, parsing and scoring the same samples.

Writes a synthetic suite of a few thousand items (point items with boxes, trace items), runs
``vabench run --model oracle`` on it, and times a plain loop that loads the suite, asks the
oracle, parses and scores every answer. Each is run five times, alternately, each time in a new
interpreter, and the best of each is compared: on a shared machine a single timing moves by a
fifth or more between tries. Prints samples/s of both and the overhead of the runner's
model-and-scoring phase over the loop (target, issue 15: at most 10 %); exits 1 above it. For
context it also times the loop that saves what it scored, one line per sample written with
``json.dumps`` (id, raw text, parsed answer, metrics), as a user's own script would keep its
results: informational, the target is against the bare loop. ``--layers`` also adds the runner's steps to the loop one at a
time, in this process (best of five each): building the record, writing its line to a
``SampleLog``, and answering through the runner's `Session`, so the overhead can be read
step by step. ``--instructions`` instead counts, under ``valgrind --tool=callgrind``, the
instructions of the bare loop, of the saving loop and of the same samples answered through the
runner's `Session` (1,000 samples, each step in its own process after the same loading and
warm-up; only the step itself is counted, run under ``eval`` with callgrind collecting inside
``builtin_eval`` alone, and with a fixed hash seed): a figure that does not move with a shared
host's state (two invocations agree to a thousand instructions per sample), for telling
changes of a few percent apart.
Usage: python benchmarks/runner_overhead.py [N] [--layers] [--repeat R (5)] [--instructions]
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image


def write_suite(root: Path, n: int) -> Path:
    """``n`` items (half point, half trace) in the vabench format, all on one 640x480 image."""
    rng = np.random.default_rng(0)
    (root / "images").mkdir(parents=True)
    Image.new("RGB", (640, 480), (100, 100, 100)).save(root / "images" / "scene.png")
    (root / "suite.json").write_text(json.dumps({"name": "synthetic", "version": "1", "task": "mixed",
                                                 "description": "runner benchmark", "license": "CC0-1.0",
                                                 "source": "benchmarks/runner_overhead.py"}))
    with open(root / "annotations.jsonl", "w") as fh:
        for i in range(n):
            rec = {"id": f"s{i:05d}", "image": "images/scene.png", "width": 640, "height": 480,
                   "instruction": "put the cup on the mat"}
            if i % 2 == 0:
                x, y = rng.uniform(0, 500), rng.uniform(0, 380)
                rec |= {"task": "point", "region": {"boxes": [[round(x, 1), round(y, 1), round(x + 100, 1), round(y + 80, 1)]]}}
            else:
                pts = np.cumsum(rng.uniform(5, 60, size=(8, 2)), axis=0).clip(0, 470).round(2)
                rec |= {"task": "trace", "trace": pts.tolist()}
            fh.write(json.dumps(rec) + "\n")
    return root


def ask_parse_score(samples, oracle, proto, save=None) -> None:
    """The plain loop: ask the oracle, parse and score every sample (what the runner is measured
    against); with ``save`` (an open text file), also write one JSON line per sample."""
    from vabench import answers
    from vabench.scoring import score_sample

    for s in samples:
        text = oracle.answer_text(s)
        fmt = oracle.output_format(s)
        ans = answers.parse(text, syntax=fmt.syntax, convention=fmt.convention, width=s.width, height=s.height,
                            task=s.task)
        scored = score_sample(s, ans, proto, raw=text)
        if save is not None:
            save.write(json.dumps({"id": s.id, "raw": text, "parsed": ans.to_json(), "metrics": scored.metrics}) + "\n")


def reference_loop(folder: Path, save: Path | None = None) -> tuple[float, float]:
    """(seconds to load the suite, seconds to ask the oracle, parse and score every sample, and
    write its line to ``save`` when given)."""
    from vabench.adapters.baselines import OracleAdapter

    from vabench.protocols import get_protocol
    from vabench.suites import load_suite

    t0 = time.perf_counter()
    suite = load_suite(str(folder))
    loaded = time.perf_counter()
    with open(save, "w") if save is not None else contextlib.nullcontext() as fh:
        ask_parse_score(suite.samples, OracleAdapter(), get_protocol("fsd-paper"), fh)
    return loaded - t0, time.perf_counter() - loaded


class _NoBar:
    """The progress bar a `Session` is given, doing nothing."""

    def update(self, n: int) -> None: ...
    def set_postfix_str(self, *args: object, **kwargs: object) -> None: ...


def through_session(samples, oracle, proto, log: Path) -> None:
    """Answer ``samples`` through the runner's `Session`, logging to ``log``, every answer
    written before it returns (what `vabench run` does for the oracle, less the set-up)."""
    import asyncio

    from vabench.runlog import SampleLog
    from vabench.runner._session import Session

    sample_log = SampleLog(log)
    session = Session(oracle, proto, sample_log, {}, _NoBar())

    async def go() -> None:
        for s in samples:
            await session.answer([s])
        session.close()

    asyncio.run(go())
    sample_log.close()


def layers(folder: Path, tmp: Path, repeat: int = 5) -> list[tuple[str, float]]:
    """Seconds per sample of the loop, then with each of the runner's steps added (best of ``repeat``)."""

    from vabench.adapters.baselines import OracleAdapter

    from vabench.protocols import get_protocol
    from vabench.runlog import SampleLog
    from vabench.runner._score import score_record
    from vabench.suites import load_suite

    samples = load_suite(str(folder)).samples
    oracle, proto = OracleAdapter(), get_protocol("fsd-paper")

    def scored(s):  # the record the runner builds for the oracle's answer
        return score_record(s, oracle.answer_text(s), proto, output_format=oracle.output_format(s), latency_s=0.0,
                            usage=None, cached=False)

    def loop() -> None:
        ask_parse_score(samples, oracle, proto)

    def record() -> None:
        for s in samples:
            scored(s)

    def logged() -> None:
        log = SampleLog(tmp / "layers.jsonl")
        for s in samples:
            log.append_all([scored(s)])
        log.close()

    def session() -> None:
        through_session(samples, oracle, proto, tmp / "layers-session.jsonl")

    steps = [("loop: ask, parse, score", loop), ("+ build the record", record), ("+ write its line", logged),
             ("+ the runner's session", session)]
    best = {name: float("inf") for name, _ in steps}
    for _ in range(repeat):  # interleaved, so a slow spell of the machine touches every step
        for name, fn in steps:
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return [(name, best[name] / len(samples)) for name, _ in steps]


def _counted_step(folder: Path, step: str, log: Path) -> None:
    """One step of `instructions`, in the process valgrind counts: load and warm up, then
    ``step``: ``none``, ``loop`` (the bare loop), ``saving`` (the loop that saves a line per
    sample) or ``session`` (through the runner's `Session`)."""
    from vabench.adapters.baselines import OracleAdapter

    from vabench.protocols import get_protocol
    from vabench.suites import load_suite

    samples = load_suite(str(folder)).samples
    oracle, proto = OracleAdapter(), get_protocol("fsd-paper")
    # every module imported and every code path warm, the same in each step
    ask_parse_score(samples[:50], oracle, proto)
    through_session(samples[:50], oracle, proto, log.with_name(log.stem + "-warm.jsonl"))

    def counted() -> None:
        if step == "loop":
            ask_parse_score(samples, oracle, proto)
        elif step == "saving":
            with open(log, "w") as fh:
                ask_parse_score(samples, oracle, proto, fh)
        elif step == "session":
            through_session(samples, oracle, proto, log)

    eval("counted()", {"counted": counted})  # what `instructions` counts: the calls inside eval()


def instructions(tmp: Path, n: int = 1000) -> dict[str, int]:
    """Instructions (callgrind's ``Ir``) of each step of `_counted_step` on ``n`` samples."""
    import re
    import shutil

    if shutil.which("valgrind") is None:
        raise SystemExit("--instructions needs valgrind (Debian: apt-get install valgrind)")
    folder = write_suite(tmp / "counted", n)
    # a fixed hash seed: string hashing (so set and dict probing) the same in every counted process
    env = {**os.environ, "VABENCH_CACHE_DIR": str(tmp / "counted-cache"), "PYTHONHASHSEED": "0"}
    subprocess.run([sys.executable, __file__, "--counted", str(folder), "none", str(tmp / "warm.jsonl")],
                   check=True, env=env)  # writes the suite-cache entry, so every counted step reads it
    counts = {}
    for step in ("none", "loop", "saving", "session"):
        res = subprocess.run(["valgrind", "--tool=callgrind", "--collect-atstart=no", "--toggle-collect=builtin_eval",
                              f"--callgrind-out-file={tmp / ('cg.' + step)}",
                              sys.executable, __file__, "--counted", str(folder), step, str(tmp / f"{step}.jsonl")],
                             env=env, capture_output=True, text=True, check=True)
        found = re.search(r"Collected : (\d+)", res.stderr)
        if found is None:
            raise SystemExit(f"valgrind printed no instruction count:\n{res.stderr[-2000:]}")
        counts[step] = int(found.group(1))
    return counts


def runner(folder: Path, out: Path, concurrency: int) -> tuple[float, float]:
    """(wall seconds of the whole command, duration_s of its model-and-scoring phase)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "vabench", "run", "--model", "oracle", "--suite", str(folder),
                    "--out", str(out), "--overwrite", "--quiet", "--concurrency", str(concurrency)],
                   check=True, capture_output=True)
    wall = time.perf_counter() - t0
    return wall, json.loads((out / "run.json").read_text())["duration_s"]


def reference(folder: Path, save: Path | None = None) -> tuple[float, float]:
    """`reference_loop` in a new interpreter, as the runner gets one: (load seconds, loop seconds)."""
    out = subprocess.run([sys.executable, __file__, "--reference", str(folder), *([str(save)] if save else [])],
                         check=True, capture_output=True, text=True).stdout
    load, loop = json.loads(out)
    return load, loop


def main() -> None:
    if sys.argv[1:2] == ["--reference"]:  # the reference loop's own process (see `reference`)
        print(json.dumps(reference_loop(Path(sys.argv[2]), Path(sys.argv[3]) if len(sys.argv) > 3 else None)))
        return
    if sys.argv[1:2] == ["--counted"]:  # one step counted by valgrind (see `instructions`)
        _counted_step(Path(sys.argv[2]), sys.argv[3], Path(sys.argv[4]))
        return
    if "--instructions" in sys.argv[1:]:
        with tempfile.TemporaryDirectory() as tmp:
            c = instructions(Path(tmp))
        loop, saving, session = (c[k] - c["none"] for k in ("loop", "saving", "session"))
        print("instructions under callgrind, 1,000 samples (half point, half trace), the measured step only:")
        print(f"  bare loop        {loop / 1e9:7.3f} G   ({loop / 1000 / 1e3:.0f} k per sample)")
        print(f"  saving loop      {saving / 1e9:7.3f} G   ({saving / 1000 / 1e3:.0f} k per sample)   "
              f"{100 * (saving / loop - 1):+.1f} % over the loop")
        print(f"  runner session   {session / 1e9:7.3f} G   ({session / 1000 / 1e3:.0f} k per sample)   "
              f"{100 * (session / loop - 1):+.1f} % over the loop (informational)")
        return
    args = [a for a in sys.argv[1:] if a != "--layers"]
    repeat = 5
    if "--repeat" in args:
        i = args.index("--repeat")
        repeat = int(args[i + 1])
        del args[i : i + 2]
    n = int(args[0]) if args else 3000
    by_layer: list[tuple[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["VABENCH_CACHE_DIR"] = str(Path(tmp) / "cache")  # the suite cache's entries go with the folder
        folder = write_suite(Path(tmp) / "suite", n)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import vabench.cli.run, vabench.runner, vabench.adapters.baselines"],
                       check=True)
        startup = time.perf_counter() - start
        refs, saving, runs = [], [], []
        for _ in range(repeat):  # interleaved, each in a new process: a slow spell of the machine touches all
            refs.append(reference(folder))
            runs.append(runner(folder, Path(tmp) / "run", 4))
            saving.append(reference(folder, Path(tmp) / "saved.jsonl")[1])
        load, loop = min(r[0] for r in refs), min(r[1] for r in refs)
        saved = min(saving)
        ref = load + loop
        wall = min(r[0] for r in runs)
        phase = min(r[1] for r in runs)
        if "--layers" in sys.argv[1:]:
            by_layer = layers(folder, Path(tmp))
    print(f"samples: {n} (half point, half trace); best of {repeat} runs of each, alternately, each in a new process")
    print(f"reference: load {load:.2f} s + ask/parse/score loop {loop:.2f} s")
    print(f"  loop only:             {loop:6.2f} s  {n / loop:8.0f} samples/s")
    print("vabench run, its model-and-scoring phase (duration_s) vs the loop:")
    print(f"                         {phase:6.2f} s  {n / phase:8.0f} samples/s   overhead {100 * (phase / loop - 1):+.1f} %")
    print(f"  for context, the loop saving a json.dumps line per sample: {saved:.2f} s ({100 * (saved / loop - 1):+.1f} % "
          f"over the loop); the runner's phase over it: {100 * (phase / saved - 1):+.1f} %")
    full = startup + ref
    print(f"whole command vs interpreter start ({startup:.2f} s) + load + loop ({full:.2f} s):")
    print(f"                         {wall:6.2f} s  {n / wall:8.0f} samples/s   overhead {100 * (wall / full - 1):+.1f} %"
          "  (the command also writes the log and computes bootstrap intervals)")
    if by_layer:
        print("the runner's steps added to the loop one at a time, in this process (best of 5):")
        base = by_layer[0][1]
        for name, per in by_layer:
            print(f"  {name:28s} {per * 1e6:7.1f} µs/sample  ({(per - base) * 1e6:+6.1f})")
    overhead = phase / loop - 1
    print(f"target: the runner's phase adds at most 10 % over the loop: {100 * overhead:+.1f} % "
          f"{'ok' if overhead <= 0.10 else 'MISSED'}")
    if overhead > 0.10:
        sys.exit(1)


if __name__ == "__main__":
    main()
