"""The experts on the benchmark's own test episodes: #10's bar, measured where the policies are measured.

The goal's bars come from the datasets' README (Walker2d: return 4,433, 49/50 episodes survive; pen:
87/100 reach the goal), recorded in a float64 gym loop on the dataset's own reset seeds. The
policies are scored by lerobot-eval (float32 observations and actions) on the reset seeds
TEST_SEED_BASE + s + i of training seed s. This runs the expert actors through that same eval loop on
those same episodes (seeds x episodes, as djfm-bench does), then asks of archived djfm-bench runs:
do the policies fail where the expert fails (initial states hard for anyone), or elsewhere?

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/expert_bar.py --experts-dir /work/shared/experts \
        --seeds 0 1 2 3 4 --episodes 100 --walker-runs docs/results/ens5_120k_walker2d \
        --pen-runs docs/results/sc025_pen_30k --out docs/results/expert_bar

`--experts-from FILE` reuses the expert episodes of an earlier results.json instead of rolling out again.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from datetime import UTC, datetime
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table
from check_experts import run_expert
from fall_analysis import load_cells, phi

from lerobot_djfm.bench.runner import TEST_SEED_BASE
from lerobot_djfm.bench.stats import mcnemar_p, wilson_ci95

# which experts stand for which task, the first the one the goal names
TASK_EXPERTS = {"walker2d": ("walker",), "pen": ("pen_stochastic", "pen")}
GOAL = {"walker2d": "survival >= 98% and return >= 4,340", "pen": "success >= 87%"}


def expert_episodes(name: str, experts_dir: Path, seeds: list[int], episodes: int, batch_size: int) -> list[dict]:
    """The expert's episodes on each seed's test episodes: {seed, reset_seed, success, return, length}."""
    rows = []
    for seed in seeds:
        start = TEST_SEED_BASE + seed
        info = run_expert(name, experts_dir, episodes, batch_size, start)
        records = info["per_task"][0]["metrics"]["djfm_episodes"]
        if len(records) != episodes:
            raise RuntimeError(f"{name} seed {seed}: {len(records)} episode records, expected {episodes}")
        rows += [
            {"seed": seed, "reset_seed": start + i, "success": bool(r["success"]),
             "return": float(r["return"]), "length": int(r["length"])}
            for i, r in enumerate(records)
        ]
        print(f"{name} seed {seed}: {sum(r['success'] for r in records)}/{episodes} ({info['wall_s']} s)", flush=True)
    return rows


def rate(successes: int, trials: int) -> str:
    lo, hi = wilson_ci95(successes, trials)
    return f"{100 * successes / trials:.1f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


def expert_summary(name: str, rows: list[dict]) -> dict:
    per_seed = {}
    for r in rows:
        per_seed.setdefault(r["seed"], []).append(r["success"])
    return {
        "expert": name,
        "episodes": len(rows),
        "successes": sum(r["success"] for r in rows),
        "mean_return": sum(r["return"] for r in rows) / len(rows),
        "per_seed_pct": {s: 100 * sum(v) / len(v) for s, v in sorted(per_seed.items())},
    }


def compare(run: Path, expert: str, expert_rows: list[dict]) -> list[dict]:
    """Per (solver, N) of the run: its success, the expert's on the same episodes, and where they differ."""
    by_episode = {(r["seed"], r["reset_seed"]): r["success"] for r in expert_rows}
    cells = {}
    for cell in load_cells(run):
        cells.setdefault((cell.solver, cell.n), []).append(cell)
    out = []
    for (solver, n), group in sorted(cells.items()):
        policy_ok, expert_ok = [], []
        for cell in group:
            for reset_seed, fell in zip(cell.reset_seeds, cell.fell):
                key = (cell.seed, reset_seed)
                if key not in by_episode:
                    raise SystemExit(
                        f"error: {run} seed {cell.seed} has test episode {reset_seed}, which the expert run "
                        f"lacks; run the experts with --seeds including {cell.seed} and enough --episodes"
                    )
                policy_ok.append(not fell)
                expert_ok.append(by_episode[key])
        pairs = list(zip(policy_ok, expert_ok))
        saved = sum(1 for p, e in pairs if p and not e)  # the discordant pairs, one way and the other
        lost = sum(1 for p, e in pairs if e and not p)
        out.append({
            "run": run.name, "expert": expert, "solver": solver, "n": n, "episodes": len(pairs),
            "policy_successes": sum(policy_ok), "expert_successes": sum(expert_ok),
            "expert_failed": sum(1 for _, e in pairs if not e), "policy_ok_where_expert_failed": saved,
            "expert_ok": sum(1 for _, e in pairs if e), "policy_failed_where_expert_ok": lost,
            "phi_failures": phi([not p for p in policy_ok], [not e for e in expert_ok]),
            "paired_p": mcnemar_p(saved, lost),
        })
    return out


def fraction(k: int, m: int) -> str:
    return f"{k}/{m} ({100 * k / m:.0f}%)" if m else "0/0"


def write_outputs(experts: dict, rows: list[dict], out: Path, meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    summaries = [expert_summary(name, eps) for name, eps in experts.items()]
    lines = [table(
        ["expert", "episodes", "success % [95% Wilson]", "mean return", "per seed (%)"],
        [[s["expert"], s["episodes"], rate(s["successes"], s["episodes"]), f"{s['mean_return']:,.2f}",
          " / ".join(f"{v:.0f}" for v in s["per_seed_pct"].values())] for s in summaries],
    )]
    if rows:
        lines += ["", table(
            ["run", "expert", "cell", "policy success", "expert success", "policy succeeds where the expert fails",
             "policy fails where the expert succeeds", "phi of the failures", "paired p"],
            [[r["run"], r["expert"], f"{r['solver']} N={r['n']}", rate(r["policy_successes"], r["episodes"]),
              rate(r["expert_successes"], r["episodes"]),
              fraction(r["policy_ok_where_expert_failed"], r["expert_failed"]),
              fraction(r["policy_failed_where_expert_ok"], r["expert_ok"]), f"{r['phi_failures']:.2f}",
              f"{r['paired_p']:.2g}"]
             for r in rows],
        )]
    lines += [
        "",
        ("Success on Walker2d: the episode lasts 1,000 steps; on pen: the goal is reached. Episodes are matched "
         "by training seed and reset seed; phi is the correlation of the policy's and the expert's failures "
         "over those episodes (0: unrelated, 1: the same episodes fail); paired p: the exact McNemar test "
         "of policy against expert on those pairs (the discordant episodes of the two columns before phi)."),
        "",
        f"Command: `{meta['command']}`",
        f"Date: {meta['date']}; machine: {meta['machine']}; git {meta['git']}",
    ]
    rollouts = meta["rollouts"]
    if rollouts["command"] != meta["command"]:
        lines.append(f"Expert episodes rolled out by `{rollouts['command']}` on {rollouts['date']}; "
                     f"machine: {rollouts['machine']}; git {rollouts['git']}")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(
        json.dumps({"meta": meta, "experts": experts, "summaries": summaries, "rows": rows}, indent=1) + "\n"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4], help="training seeds")
    parser.add_argument("--episodes", type=int, default=100, help="test episodes per seed")
    parser.add_argument("--batch-size", type=int, default=10)
    parser.add_argument("--walker-runs", nargs="*", type=Path, default=[], help="Walker2d bench folders")
    parser.add_argument("--pen-runs", nargs="*", type=Path, default=[], help="pen bench folders")
    parser.add_argument("--experts-from", type=Path, help="an earlier results.json: its expert episodes")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.experts_from is not None:
        if not args.experts_from.is_file():
            parser.error(f"--experts-from {args.experts_from} does not exist")
        earlier = json.loads(args.experts_from.read_text())
        experts, rollouts = earlier["experts"], earlier["meta"].get("rollouts", earlier["meta"])
    else:
        missing = [f for f in ("walker2d_tqc.npz", "pen_dapg.npz") if not (args.experts_dir / f).is_file()]
        if missing:
            parser.error(f"--experts-dir {args.experts_dir} lacks {', '.join(missing)} (the expert actors' weights)")
        experts = {
            name: expert_episodes(name, args.experts_dir, args.seeds, args.episodes, args.batch_size)
            for names in TASK_EXPERTS.values() for name in names
        }
        rollouts = None
    rows = []
    for task, runs in (("walker2d", args.walker_runs), ("pen", args.pen_runs)):
        for run in runs:
            rows += compare(run, TASK_EXPERTS[task][0], experts[TASK_EXPERTS[task][0]])
    meta = {
        "command": shlex.join(["python", "benchmarks/expert_bar.py", *(argv if argv is not None else sys.argv[1:])]),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "git": git_rev(),
        "goal": GOAL,
    }
    # where the expert episodes were rolled out: this run, or the one --experts-from read them from
    meta["rollouts"] = {k: meta[k] for k in ("command", "date", "machine", "git")} if rollouts is None else rollouts
    write_outputs(experts, rows, args.out, meta)
    print((args.out / "table.md").read_text())


if __name__ == "__main__":
    main()
