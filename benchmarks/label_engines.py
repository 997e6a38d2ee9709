"""docs/results/mujoco_versions.json: the MuJoCo each archived run was made on, for runs made before
djfm-bench recorded package versions (plan.json "versions" now says it).

The rule comes from measurement (benchmarks/reproduce_cell.py, docs/results/archive_engines): pen cells
archived from 2026-12-16 to 2026-12-18 repeat episode for episode under MuJoCo 4.0.1, cells from
2026-12-20 on under 4.2.0, so a run takes the version of the day it was first archived (git), and a
pooled or seed-subset run takes its sources' (plan.json "pooled_from"; "mixed" when they differ).

    python benchmarks/label_engines.py   # rewrites docs/results/mujoco_versions.json
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import REPO

RESULTS = REPO / "docs" / "results"
OUT = RESULTS / "mujoco_versions.json"
SWITCH = "2026-12-20"  # the first day a session's setup installed MuJoCo 4.2.0 (the registry's newest)
BEFORE, AFTER = "4.0.1", "4.2.0"


def first_archived(run: Path) -> str:
    dates = subprocess.run(["git", "log", "--diff-filter=A", "--format=%aI", "--", str(run.relative_to(REPO))],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    if not dates:
        raise RuntimeError(f"{run} is not committed: commit the archive before labelling it")
    return min(dates)


def engine_of(run: Path, seen: dict[str, str]) -> str:
    if run.name in seen:
        return seen[run.name]
    plan_path = run / "plan.json"
    plan = json.loads(plan_path.read_text()) if plan_path.is_file() else {}
    if "versions" in plan:
        version = plan["versions"]["mujoco"]
    elif plan.get("pooled_from"):
        own = AFTER if first_archived(run) >= SWITCH else BEFORE
        seen[run.name] = own  # a source of the same name (a runs/ folder archived under it) is this run
        sources = {engine_of(RESULTS / Path(p).name, seen) if (RESULTS / Path(p).name).is_dir() else own
                   for p in plan["pooled_from"]}
        version = sources.pop() if len(sources) == 1 else "mixed"
    else:
        version = AFTER if first_archived(run) >= SWITCH else BEFORE
    seen[run.name] = version
    return version


def main() -> int:
    seen: dict[str, str] = {}
    runs = sorted(p for p in RESULTS.iterdir() if p.is_dir() and any(p.glob("eval/*/*/eval_info.json")))
    labels = {run.name: engine_of(run, seen) for run in runs}
    OUT.write_text(json.dumps({"rule": __doc__.split("\n\n")[1].replace("\n", " "), "runs": labels}, indent=2) + "\n")
    counts = {v: sum(x == v for x in labels.values()) for v in sorted(set(labels.values()))}
    print(f"wrote {OUT.relative_to(REPO)}: {counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
