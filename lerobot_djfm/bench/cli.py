"""djfm-bench: train and evaluate the paper's grid for one task through lerobot-train / lerobot-eval.

    djfm-bench run walker2d --out runs/walker2d --seeds 0 1 2 3 4 --eval-episodes 100
    djfm-bench run walker2d --out runs/walker2d --models uniform beta ddpm   # + the Diffusion row
    djfm-bench report runs/walker2d --task walker2d

Finished cells are skipped on a rerun; an interrupted training resumes from its last checkpoint.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from lerobot_djfm.bench.runner import EVAL_BATCH_SIZE, BenchPlan, run
from lerobot_djfm.bench.report import write_report
from lerobot_djfm.bench.tasks import MODEL_KINDS, N_VALUES, SAMPLERS, SOLVERS, TASKS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="djfm-bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="convert, train and evaluate (resumable), then write the report")
    r.add_argument("task", choices=sorted(TASKS))
    r.add_argument("--out", type=Path, required=True, help="benchmark folder (reused on resume)")
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    r.add_argument("--models", nargs="+", choices=MODEL_KINDS, default=list(SAMPLERS),
                   help="what to train: djfm with uniform / beta training times (each gives an Euler and a "
                        "dense-jump row) and/or ddpm, the Diffusion baseline (default: uniform beta)")
    r.add_argument("--solvers", nargs="+", choices=SOLVERS, default=list(SOLVERS))
    r.add_argument("--n-values", type=int, nargs="+", default=list(N_VALUES))
    r.add_argument("--eval-episodes", type=int, default=100)
    r.add_argument("--eval-batch-size", type=int, default=EVAL_BATCH_SIZE, help="envs per lerobot-eval vector env")
    r.add_argument("--async-envs", action="store_true", help="lerobot-eval's AsyncVectorEnv")
    r.add_argument("--videos", action="store_true", help="let lerobot-eval render its videos (slow on CPU)")
    budget = r.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, help="optimizer steps per model (default: the paper's epochs)")
    budget.add_argument("--epochs", type=float, help="epochs over the converted data (default: the paper's)")
    r.add_argument("--batch-size", type=int, help="default: the paper's for the task")
    r.add_argument("--save-every-steps", type=int, help="default: every 100 epochs")
    r.add_argument("--episodes", type=int, help="train on the first K episodes (default: the paper's)")
    r.add_argument("--minari-id", help="Minari dataset to convert (default: the task's)")
    r.add_argument("--dataset-root", type=Path, help="an already converted LeRobotDataset (skips conversion)")
    r.add_argument("--config-dir", type=Path, help="where <task>_<model>.json train configs live")
    r.add_argument("--jobs", type=int, default=1, help="runs in parallel (each with 1 torch thread)")
    r.add_argument("--train-arg", action="append", default=[], help="extra lerobot-train flag (repeatable)")
    r.add_argument("--eval-arg", action="append", default=[], help="extra lerobot-eval flag (repeatable)")
    rep = sub.add_parser("report", help="rewrite table, CSV/JSON and plot from finished cells")
    rep.add_argument("out", type=Path)
    rep.add_argument("--task", choices=sorted(TASKS), required=True)
    rep.add_argument("--n-values", type=int, nargs="+", default=list(N_VALUES))
    return p


# lerobot-train / lerobot-eval flags djfm-bench sets itself, and the option of its own that sets each: passed again
# through --train-arg / --eval-arg they would win on the command line while plan.json and the table state the bench's value.
OWNED_TRAIN_FLAGS = {
    "--config_path": "--config-dir", "--steps": "--steps or --epochs", "--batch_size": "--batch-size", "--seed": "--seeds",
    "--save_freq": "--save-every-steps", "--output_dir": "--out", "--dataset.root": "--dataset-root",
    "--dataset.repo_id": "--episodes or --dataset-root", "--job_name": "--out (each model's job is named by the bench)",
}
OWNED_EVAL_FLAGS = {
    "--policy.path": "--out (each cell's checkpoint is the bench's)", "--policy.solver": "--solvers",
    "--policy.num_inference_steps": "--n-values", "--eval.n_episodes": "--eval-episodes",
    "--eval.batch_size": "--eval-batch-size", "--eval.use_async_envs": "--async-envs",
    "--seed": "--seeds (the test episodes are seeded from them)", "--output_dir": "--out", "--env.type": "the task",
    "--env.task": "the task",
}


def _check_not_owned(parser, option: str, extra: list[str], owned: dict[str, str]) -> None:
    for arg in extra:
        flag = arg.split("=", 1)[0].strip()
        if flag in owned:
            parser.error(f"{option}={arg}: djfm-bench sets {flag} itself; use {owned[flag]} (an override there "
                         "would train or evaluate with a value that plan.json and the table do not show)")


def _check_positive(parser, **values) -> None:
    for name, value in values.items():
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    # LeRobot's imports may have configured the root logger already: force ours for progress lines.
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", force=True)
    if args.command == "report":
        paths = write_report(args.out, args.task, args.n_values)
        print("\n".join(str(p) for p in paths.values()))
        return 0
    _check_positive(parser, steps=args.steps, eval_episodes=args.eval_episodes, episodes=args.episodes,
                    jobs=args.jobs, batch_size=args.batch_size, eval_batch_size=args.eval_batch_size,
                    save_every_steps=args.save_every_steps)
    for n in args.n_values:
        _check_positive(parser, n_values=n)
    _check_not_owned(parser, "--train-arg", args.train_arg, OWNED_TRAIN_FLAGS)
    _check_not_owned(parser, "--eval-arg", args.eval_arg, OWNED_EVAL_FLAGS)
    task = TASKS[args.task]
    plan = BenchPlan(
        task=task, out=args.out, seeds=args.seeds, models=args.models, solvers=args.solvers,
        n_values=args.n_values, eval_episodes=args.eval_episodes, episodes=args.episodes or task.episodes,
        steps=args.steps, epochs=args.epochs, batch_size=args.batch_size, save_every_steps=args.save_every_steps,
        eval_batch_size=args.eval_batch_size, async_envs=args.async_envs, videos=args.videos, jobs=args.jobs,
        dataset_root=args.dataset_root, minari_id=args.minari_id, train_args=args.train_arg, eval_args=args.eval_arg,
        **({"config_dir": args.config_dir} if args.config_dir else {}),
    )
    try:
        run(plan)
    except (RuntimeError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    paths = write_report(args.out, args.task, args.n_values)
    print(paths["table.md"].read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
