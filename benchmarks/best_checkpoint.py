"""The paper's checkpoint rule: the best checkpoint by validation rollouts, then the benchmark grid on it.

    python benchmarks/best_checkpoint.py --bench runs/walker2d_full --task walker2d --metric return \\
        --every 5 --episodes 20 --jobs 2 --out runs/best_walker2d_full

The paper saves a checkpoint every 100 epochs and reports the best one by validation; djfm-bench's table
reports the last. For every trained djfm model of a djfm-bench folder (train/<model>_seed<s>/):
  1. every --every-th numbered checkpoint, counted back from the last (the last is always a candidate), is
     scored on --episodes validation episodes (seeds 900000 + i, the same episodes for every checkpoint,
     apart from the test seeds 100000 + s + i) with each --select cell (default: Euler and dense-jump at
     N = 4, so neither solver's rows are favoured); its score is the mean over those cells;
  2. the highest score wins (ties: the later checkpoint); one checkpoint serves both solvers' rows, as
     one trained model does in the bench;
  3. the chosen checkpoint gets the bench's whole grid (solvers x N) on the bench's test episodes; when it
     is the last checkpoint the bench's own cells are copied.
Then out/ is a djfm-bench folder (table.md, plot.png, results.csv/json from the same report code), plus
selection.md / selection.json / selection.png: each model's validation score over training and its choice.
Finished cells are skipped on a rerun.
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine  # noqa: E402
from tune_rollouts import is_djfm, last_checkpoint  # noqa: E402

from lerobot_djfm.analysis.rollouts import METRIC_KEYS, scores  # noqa: E402
from lerobot_djfm.bench.report import write_report  # noqa: E402
from lerobot_djfm.bench.runner import (  # noqa: E402
    VALIDATION_SEED_BASE, BenchPlan, eval_one, finished_cell, lerobot_eval_command, numbered_checkpoints, run_cell,
    solver_args,
)
from lerobot_djfm.bench.tasks import SOLVERS, TASKS  # noqa: E402

log = logging.getLogger("best_checkpoint")


def parse_select(text: str) -> tuple[str, int]:
    """'dense_jump:4' -> ('dense_jump', 4)."""
    solver, _, n = text.partition(":")
    if solver not in SOLVERS or not n.isdigit() or int(n) < 1:
        raise argparse.ArgumentTypeError(f"--select {text!r}: expected SOLVER:N with SOLVER one of {' / '.join(SOLVERS)} and N >= 1")
    return solver, int(n)


def candidates(train_dir: Path, every: int) -> list[Path]:
    """Every `every`-th numbered checkpoint folder counted back from the last (the last included), oldest first."""
    return numbered_checkpoints(train_dir)[::-1][::every][::-1]


def choose(scores_by_step: dict[int, float]) -> int:
    """The step with the highest validation score; ties go to the later step (less selection, more training)."""
    return max(scores_by_step, key=lambda step: (scores_by_step[step], step))


def validation_cell(ckpt_dir: Path, model: str, task: str, solver: str, n: int, episodes: int, out: Path, extra=()) -> dict:
    """One lerobot-eval of a checkpoint on the validation episodes (with the bench's own extra eval flags);
    a finished cell of as many episodes is read back."""
    info = finished_cell(out, lambda info: info["overall"]["n_episodes"] == episodes)
    if info is None:  # never run, interrupted, or of another episode count
        cmd = lerobot_eval_command(ckpt_dir / "pretrained_model", TASKS[task], solver_args(model, solver, n), episodes, 10,
                                   VALIDATION_SEED_BASE, out, extra=extra)
        info = run_cell(cmd, out, out.with_suffix(".log"))
    return info["overall"]


def copy_cells(src: Path, dest: Path) -> None:
    for info in src.glob("*/eval_info.json"):
        (dest / info.parent.name).mkdir(parents=True, exist_ok=True)
        shutil.copy2(info, dest / info.parent.name / "eval_info.json")


def drop_stale_cell(cell: Path, checkpoint: Path) -> None:
    """Removes a test cell made from another checkpoint (a rerun that chose differently), so it is run again."""
    info = cell / "eval_info.json"
    if info.is_file() and json.loads(info.read_text()).get("djfm_bench", {}).get("checkpoint") != str(checkpoint):
        shutil.rmtree(cell)


def plot_selection(rows: list[dict], metric: str, select_text: str, steps_per_epoch: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    colors = {"uniform": "tab:blue", "beta": "tab:orange"}
    styles = ("-", "--", ":", "-.", (0, (5, 1)))
    for r in rows:
        steps = sorted(int(s) for s in r["validation"])
        epochs = [s / steps_per_epoch for s in steps]
        ax.plot(epochs, [r["validation"][str(s)] for s in steps], marker=".", alpha=0.8, color=colors.get(r["model"]),
                linestyle=styles[r["seed"] % len(styles)], label=f"{r['model']} seed {r['seed']}")
        ax.plot(r["chosen_step"] / steps_per_epoch, r["validation"][str(r["chosen_step"])], "k*", markersize=10)
    ax.set_xlabel("epoch")
    ax.set_ylabel(f"validation {'success %' if metric == 'success' else 'mean return'}")
    ax.set_title(f"mean of {select_text} over training (star: the chosen checkpoint)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", type=Path, required=True, help="a djfm-bench folder whose train/ keeps the intermediate checkpoints")
    p.add_argument("--task", choices=sorted(TASKS), required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--metric", choices=tuple(METRIC_KEYS), default="success")
    p.add_argument("--every", type=int, default=1, help="score every k-th checkpoint, counted back from the last (default 1: all)")
    p.add_argument("--episodes", type=int, default=20, help="validation episodes per cell (default 20)")
    p.add_argument("--select", type=parse_select, nargs="+", default=[("euler", 4), ("dense_jump", 4)],
                   help="validation cells SOLVER:N whose mean score picks the checkpoint (default euler:4 dense_jump:4)")
    p.add_argument("--models", nargs="+", default=None, help="train/ folder names (default: all finished djfm ones)")
    p.add_argument("--jobs", type=int, default=1)
    args = p.parse_args(argv)
    if args.every < 1 or args.episodes < 1 or args.jobs < 1:
        p.error(f"--every, --episodes and --jobs must be >= 1 (got {args.every}, {args.episodes}, {args.jobs})")
    # LeRobot's imports may have configured the root logger already: force ours for progress lines.
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", force=True)
    plan_path = args.bench / "plan.json"
    if not plan_path.is_file():
        raise SystemExit(f"error: {plan_path} is missing: --bench must be a finished djfm-bench folder")
    plan = json.loads(plan_path.read_text())
    key = METRIC_KEYS[args.metric]
    for name in args.models or ():
        if not (args.bench / "train" / name / "checkpoints").is_dir():
            raise SystemExit(f"error: --models {name}: {args.bench / 'train' / name / 'checkpoints'} does not exist")
    if not (args.bench / "train").is_dir():
        raise SystemExit(f"error: {args.bench / 'train'} is missing: --bench must keep its trained models")
    names = args.models or sorted(d.name for d in (args.bench / "train").iterdir() if (d / "DONE").is_file()
                                  and is_djfm(last_checkpoint(d)))
    models = {name: candidates(args.bench / "train" / name, args.every) for name in names}
    for name, ckpts in models.items():
        if len(ckpts) < 2:
            raise SystemExit(f"error: {args.bench / 'train' / name} keeps {len(ckpts)} checkpoint(s) at --every "
                             f"{args.every}: nothing to choose from (the bench's intermediate checkpoints are needed)")
    jobs = [(name, ck, solver, n) for name, ckpts in models.items() for ck in ckpts for solver, n in args.select]
    log.info("%d models, %d validation cells of %d episodes", len(models), len(jobs), args.episodes)

    def run_validation(job):
        name, ck, solver, n = job
        out = args.out / "validation" / name / ck.name / f"{solver}_N{n}"
        model = name.rsplit("_seed", 1)[0]
        score = scores(validation_cell(ck, model, args.task, solver, n, args.episodes, out, plan.get("eval_args", ())))[key]
        log.info("validation %s step %s %s N=%d: %s %.4g", name, ck.name, solver, n, args.metric, score)
        return job, score

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        validation = dict(pool.map(run_validation, jobs))
    bench_plan = BenchPlan(task=TASKS[args.task], out=args.out, seeds=(), models=(), solvers=plan["solvers"],
                           n_values=plan["n_values"], eval_episodes=int(plan["eval_episodes"]),
                           episodes=int(plan["train_episodes"]), eval_args=plan.get("eval_args", ()))
    rows, test_jobs = [], []
    for name, ckpts in models.items():
        model, seed = name.rsplit("_seed", 1)
        by_step = {int(ck.name): sum(validation[(name, ck, s, n)] for s, n in args.select) / len(args.select) for ck in ckpts}
        step = choose(by_step)
        rows.append({"model": model, "seed": int(seed), "chosen_step": step, "last_step": int(ckpts[-1].name),
                     "validation": {str(k): v for k, v in by_step.items()}})
        if step == int(ckpts[-1].name):
            copy_cells(args.bench / "eval" / name, args.out / "eval" / name)
        else:
            ck = args.bench / "train" / name / "checkpoints" / f"{step:06d}" / "pretrained_model"
            for solver in plan["solvers"]:
                for n in plan["n_values"]:
                    drop_stale_cell(bench_plan.eval_dir(model, int(seed), solver, n), ck)
                    test_jobs.append((ck, model, int(seed), solver, n))
    log.info("%d test cells (finished ones are read back; %d models kept their last checkpoint)", len(test_jobs),
             sum(r["chosen_step"] == r["last_step"] for r in rows))
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        list(pool.map(lambda j: eval_one(bench_plan, *j), test_jobs))

    steps_per_epoch = plan["steps"] / plan["epochs"]
    select_text = " and ".join(f"{s} N={n}" for s, n in args.select)
    rule = (f"best of {len(next(iter(models.values())))} checkpoints (every {args.every * plan['checkpoint_every_steps']} steps) by "
            f"{args.episodes} validation episodes (seeds from {VALIDATION_SEED_BASE}), mean {args.metric} of {select_text}")
    (args.out / "plan.json").write_text(json.dumps({**plan, "checkpoint": rule}, indent=2))
    write_report(args.out, args.task, plan["n_values"])
    command = " ".join(["python", "benchmarks/best_checkpoint.py", *(argv if argv is not None else sys.argv[1:])])
    summary = {"bench": str(args.bench), "task": args.task, "rule": rule, "rows": rows, "command": command,
               "machine": machine(), "git": git_rev()}
    (args.out / "selection.json").write_text(json.dumps(summary, indent=2))
    plot_selection(rows, args.metric, select_text, steps_per_epoch, args.out / "selection.png")
    fmt = "{:.1f}" if args.metric == "success" else "{:,.0f}"
    lines = [f"Checkpoint rule: {rule}.", "",
             "| model | chosen epoch | validation at chosen | validation at last | range over candidates |", "|---|---|---|---|---|"]
    for r in rows:
        v = r["validation"]
        lines.append(f"| {r['model']} seed {r['seed']} | {r['chosen_step'] / steps_per_epoch:,.0f} | {fmt.format(v[str(r['chosen_step'])])} | "
                     f"{fmt.format(v[str(r['last_step'])])} | {fmt.format(min(v.values()))} to {fmt.format(max(v.values()))} |")
    lines += ["", f"Command: `{command}`", f"Machine: {summary['machine']}; git {summary['git']}"]
    (args.out / "selection.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
