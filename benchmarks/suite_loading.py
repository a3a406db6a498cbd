"""Loading a large vabench suite folder, against a bare parse of its lines in the same run.

Builds folder suites of 10,000 and 100,000 records by replicating the bundled mini-trace (same
images, new ids) in a temporary folder, then times

- reference: ``json.loads`` of every line of annotations.jsonl (what any loader must do);
- ``vabench.suites.load_folder`` (schema check, paths, images' presence, samples, content hash).

The full load is timed with the suite cache off (``VABENCH_NO_CACHE=1``); a load from the
cache (the suite loaded once before, its files older than a second) is printed beside it.

Targets (issue 15): 10,000 records in <= 4x the bare parse, and no super-linear step (the
100,000-record ratio within 1.5x of the 10,000-record one), both for the full load. Exits 1
when missed.

Run: ``python benchmarks/suite_loading.py`` (``--sizes 10000`` for one size)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from _timing import best  # benchmarks/ is on sys.path when a script runs

from vabench.suites import load_folder
from vabench.suites._common import repo_annotations


def build(dest: Path, n: int) -> Path:
    src = repo_annotations() / "mini" / "mini-trace"
    dest.mkdir(parents=True)
    for sub in ("images", "depth"):
        shutil.copytree(src / sub, dest / sub)
    shutil.copy(src / "suite.json", dest / "suite.json")
    records = [json.loads(line) for line in (src / "annotations.jsonl").read_text().splitlines() if line.strip()]
    with open(dest / "annotations.jsonl", "w", encoding="utf-8") as fh:
        for i in range(n):
            rec = dict(records[i % len(records)])
            rec["id"] = f"r{i:07d}"
            fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
    return dest


def settled(folder: Path, age_s: float = 10.0) -> None:
    """Date every file of ``folder`` ``age_s`` seconds back, as a suite that has been on disk
    a while (the suite cache skips files modified in the last second)."""
    then = time.time() - age_s
    for path in [folder, *folder.rglob("*")]:
        os.utime(path, (then, then))


def bare_parse(folder: Path) -> int:
    with open(folder / "annotations.jsonl", encoding="utf-8") as fh:
        return sum(1 for line in fh if line.strip() and json.loads(line) is not None)



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    ratios: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            folder = build(Path(tmp) / f"suite-{n}", n)
            settled(folder)
            t_ref = best(lambda f=folder: bare_parse(f), args.repeat)
            os.environ["VABENCH_NO_CACHE"] = "1"
            assert len(load_folder(folder)) == n
            t_load = best(lambda f=folder: load_folder(f), args.repeat)
            del os.environ["VABENCH_NO_CACHE"]
            assert len(load_folder(folder)) == n  # writes the cache entry
            t_cached = best(lambda f=folder: load_folder(f), args.repeat)
            ratios[n] = t_load / t_ref
            print(f"{n:>7,} records: bare json.loads {t_ref:7.3f} s, load_folder {t_load:7.3f} s, "
                  f"ratio {ratios[n]:5.2f}x (target <= 4x); from the cache {t_cached:7.3f} s, "
                  f"{t_cached / t_ref:5.2f}x")
    ok = all(r <= 4.0 for r in ratios.values())
    if len(ratios) > 1:
        small, large = ratios[min(ratios)], ratios[max(ratios)]
        linear = large <= 1.5 * small
        print(f"scaling {min(ratios):,} -> {max(ratios):,}: ratio {small:.2f}x -> {large:.2f}x "
              f"({'linear' if linear else 'SUPER-LINEAR'})")
        ok &= linear
    if not ok:
        print("a suite-loading target was missed")
        sys.exit(1)


if __name__ == "__main__":
    main()
