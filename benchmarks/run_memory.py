"""Peak memory of a 100,000-sample run, and of loading its suite alone.

Builds a folder suite of 100,000 records by replicating the bundled mini-trace (same images,
new ids; ``suite_loading.build``) in a temporary folder, writes a replay answer file with the
ground-truth trace of each record, then measures, each in a fresh child process, the child's
peak resident set size (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``):

- reference: ``python -c "import vabench.cli"`` (the interpreter and the CLI's imports);
- ``vabench.suites.load_folder`` of the suite, samples kept (the suite load alone: a full
  load that also writes the suite's cache entry, the costlier case);
- ``vabench run --model replay`` on the suite (load from the cache, answer, score, write the
  run log).

Targets (issue 15): the whole run below 1 GB, the suite load alone below 500 MB. Exits 1 when
either is missed.

Run: ``python benchmarks/run_memory.py [--n 100000]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from suite_loading import build, settled  # noqa: E402

MB = 1e6
RUN_TARGET = 1000 * MB
LOAD_TARGET = 500 * MB


def answers(suite: Path, dest: Path) -> Path:
    """A replay file answering every record with its own ground-truth trace (JSON, pixels)."""
    with open(suite / "annotations.jsonl", encoding="utf-8") as src, open(dest, "w", encoding="utf-8") as out:
        for line in src:
            if line.strip():
                rec = json.loads(line)
                out.write(json.dumps({"id": rec["id"], "text": json.dumps(rec["trace"])}) + "\n")
    return dest


def peak_rss(cmd: list[str]) -> float:
    """Peak RSS in bytes of ``cmd`` run alone in a child process (Linux reports KiB).

    ``ru_maxrss`` of RUSAGE_CHILDREN is the largest of all waited-for children so far, so each
    measurement runs in a fresh grandchild behind a small Python parent that reports it."""
    probe = ("import resource, subprocess, sys\n"
             "res = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
             "if res.returncode:\n"
             "    sys.exit(f'{sys.argv[1:]} failed ({res.returncode}):\\n{res.stdout[-2000:]}{res.stderr[-2000:]}')\n"
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    res = subprocess.run([sys.executable, "-c", probe, *cmd], capture_output=True, text=True)
    if res.returncode:
        raise SystemExit(res.stderr[-4000:])
    kib = int(res.stdout.split()[-1])
    return kib * (1 if sys.platform == "darwin" else 1024)  # macOS reports bytes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100_000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["VABENCH_CACHE_DIR"] = str(Path(tmp) / "cache")  # the suite cache's entries go with the folder
        suite = build(Path(tmp) / "suite", args.n)
        settled(suite)  # on disk a while: the load below also writes its suite-cache entry, the run reads it
        replay = answers(suite, Path(tmp) / "answers.jsonl")
        base = peak_rss([sys.executable, "-c", "import vabench.cli"])
        load = peak_rss([sys.executable, "-c",
                         "from vabench.suites import load_folder\n"
                         f"s = load_folder({str(suite)!r}); assert len(s) == {args.n}, len(s)"])
        run = peak_rss([sys.executable, "-m", "vabench", "run", "--model", "replay",
                        "--model-arg", f"path={replay}", "--model-arg", "syntax=json",
                        "--model-arg", "convention=pixel", "--suite", str(suite),
                        "--out", str(Path(tmp) / "run"), "--quiet"])
    print(f"{args.n:,}-record suite (mini-trace replicated); peak RSS of each child process:")
    print(f"  reference (import vabench.cli)   {base / MB:7.0f} MB")
    ok = True
    for label, rss, target in (("suite load (load_folder)", load, LOAD_TARGET),
                               ("run (vabench run --model replay)", run, RUN_TARGET)):
        hit = rss < target
        ok &= hit
        print(f"  {label:<32} {rss / MB:7.0f} MB   {rss / target:5.2f} of the target "
              f"(< {target / MB:.0f} MB){'' if hit else '  MISSED'}")
    if not ok:
        print("a memory target was missed")
        sys.exit(1)


if __name__ == "__main__":
    main()
