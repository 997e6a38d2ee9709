"""Pools the evaluations of djfm-bench runs that differ only in their seeds into one run folder, and
writes its report (table, CSV/JSON, plot): e.g. seeds 0-4 run in one session and 5-9 in another.

    python benchmarks/pool_seeds.py RUN RUN [RUN ...] --out runs/NAME
    python benchmarks/pool_seeds.py RUN [RUN ...] --seeds 0 1 2 3 --out runs/NAME   # only these seeds

`--seeds` keeps only the listed seeds of the runs (one run is then enough): the table of a longer run's
first seeds, to set beside another run trained on those seeds only.

Each RUN is a djfm-bench folder (or its archive under docs/results) with plan.json and
eval/<model>_seed<k>/<solver>_N<n>/eval_info.json. The plans must agree on everything but the seeds
and the dataset folder (task, frames, steps, batch, models, solvers, N, eval episodes, train and
eval arguments), and no seed may be in two runs; with `--per-seed-data` each run may train on a dataset of
its own size (e.g. `djfm-prep --rollouts` of that seed's model: self-imitation), and the pooled plan lists
each seed's data under `per_seed`. Only eval_info.json files are copied (no videos,
no models). `--out` must not exist: the folder is written under a temporary name and renamed.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lerobot_djfm.bench.report import write_report  # noqa: E402

# plan keys that may differ between pooled runs: the seeds (pooled), where each run's data lay and the CPU
# (its episodes would not all repeat on another kind; the statistics are comparable)
POOLED_KEYS = ("seeds", "dataset", "cpu")
# ... and, with --per-seed-data, what a dataset of its own size changes
PER_SEED_DATA_KEYS = ("train_frames", "epochs", "checkpoint_every_steps")


def read_plan(run: Path) -> dict:
    path = run / "plan.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run} has no plan.json: not a djfm-bench run folder")
    return json.loads(path.read_text())


def pooled_plan(runs: list[Path], plans: list[dict] | None = None, per_seed_data: bool = False) -> dict:
    """The first run's plan with every run's seeds; refuses runs whose plans differ otherwise (with
    `per_seed_data`, but for their data's size, listed per seed)."""
    plans = plans if plans is not None else [read_plan(run) for run in runs]
    first = plans[0]
    may_differ = POOLED_KEYS + (PER_SEED_DATA_KEYS if per_seed_data else ())
    for run, plan in zip(runs[1:], plans[1:], strict=True):
        for key in sorted(set(first) | set(plan)):
            if key not in may_differ and first.get(key) != plan.get(key):
                why = (" (package versions: the simulator changes the episodes; a plan without them predates "
                       "their recording)" if key == "versions" else "")
                raise ValueError(
                    f"{run} differs from {runs[0]} in its plan's {key!r}{why}: {plan.get(key)!r} against "
                    f"{first.get(key)!r}; only runs that differ in their seeds can be pooled"
                )
    seen: dict[int, Path] = {}
    for run, plan in zip(runs, plans, strict=True):
        for seed in plan["seeds"]:
            if seed in seen:
                raise ValueError(f"seed {seed} is in both {seen[seed]} and {run}; each seed must come from one run")
            seen[seed] = run
    cpus = sorted({plan["cpu"] for plan in plans if "cpu" in plan})
    pooled = {**first, "seeds": sorted(seen), "pooled_from": [str(run) for run in runs],
              **({"cpu": " + ".join(cpus)} if cpus else {})}
    if per_seed_data:
        keys = ("dataset", *PER_SEED_DATA_KEYS)
        pooled["per_seed"] = {str(seed): {k: plan.get(k) for k in keys} for plan in plans for seed in plan["seeds"]}
        for key in ("train_frames", "epochs"):  # one value, or the range over the runs for the report
            values = [plan[key] for plan in plans]
            pooled[key] = f"{min(values)}-{max(values)}" if min(values) != max(values) else values[0]
    return pooled


def kept_seeds(runs: list[Path], plans: list[dict], seeds: list[int]) -> list[dict]:
    """The plans with only `seeds` (each must be in one of them); a run left without a seed keeps an empty list."""
    have = {s for plan in plans for s in plan["seeds"]}
    missing = sorted(set(seeds) - have)
    if missing:
        raise ValueError(f"--seeds {missing} are in none of {[str(r) for r in runs]} (they have seeds {sorted(have)})")
    return [{**plan, "seeds": [s for s in plan["seeds"] if s in seeds]} for plan in plans]


def pool(runs: list[Path], out: Path, seeds: list[int] | None = None, per_seed_data: bool = False) -> dict[str, Path]:
    """Writes the pooled folder (of `seeds` only, if given) and its report; returns the report's paths."""
    if out.exists():
        raise FileExistsError(f"{out} exists; pick a new --out (nothing is overwritten)")
    plans = [read_plan(run) for run in runs]
    if seeds is not None:
        plans = kept_seeds(runs, plans, seeds)
        runs, plans = [r for r, pl in zip(runs, plans, strict=True) if pl["seeds"]], [pl for pl in plans if pl["seeds"]]
    plan = pooled_plan(runs, plans, per_seed_data)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for run, run_seeds in ((run, run_plan["seeds"]) for run, run_plan in zip(runs, plans, strict=True)):
            infos = sorted((run / "eval").glob("*/*/eval_info.json"))
            kept = [p for p in infos if any(p.parent.parent.name.endswith(f"_seed{s}") for s in run_seeds)]
            if not kept:
                raise FileNotFoundError(f"{run} has no eval_info.json for its seeds {run_seeds}")
            for path in kept:
                target = tmp / path.relative_to(run)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(path, target)
        (tmp / "plan.json").write_text(json.dumps(plan, indent=2) + "\n")
        write_report(tmp, plan["task"], plan["n_values"])
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {name: out / name for name in ("results.csv", "results.json", "table.md", "plot.png")}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seeds", type=int, nargs="+", help="keep only these seeds (then one run is enough)")
    p.add_argument("--per-seed-data", action="store_true",
                   help="the runs trained on datasets of their own size (one per seed); listed per seed")
    args = p.parse_args(argv)
    if len(args.runs) < 2 and args.seeds is None:
        p.error("give at least two runs to pool, or --seeds to keep some seeds of one")
    try:
        paths = pool(args.runs, args.out, args.seeds, args.per_seed_data)
    except (ValueError, FileNotFoundError, FileExistsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(paths["table.md"].read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
