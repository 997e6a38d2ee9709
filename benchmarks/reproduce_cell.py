"""Which MuJoCo an archived result was made on: evaluate one of its cells again under each version and
count the episodes that come out exactly as archived.

Pen's returns are sums of -0.1 steps and one goal bonus, so a cell replayed on the same physics repeats
its episodes return for return; on other physics most episodes change. (Walker2d's continuous returns
repeat only bit for bit: a cell of it says little across machines.)

    python benchmarks/reproduce_cell.py --archive docs/results/recipe_pen_noise0 \
        --model docs/results/recipe_pen_5x100/train/uniform_seed0/checkpoints/030000/pretrained_model \
        --seed 0 --n 1 --eval-arg=--policy.noise_scale=0 --mujoco 4.0.1 4.2.0

MuJoCo versions are installed as in replay_drift.py (pip --target under runs/mujoco/<v>). `--code COMMIT`
evaluates with that commit's lerobot_djfm instead of the working tree's, `--env NAME=VALUE` sets the child's
environment (e.g. ATEN_CPU_CAPABILITY=avx2, MKL_CBWR=AVX2), and `--episodes K` compares the first K episodes
only (a multiple of the eval batch, so the batches are the archived ones):

    python benchmarks/reproduce_cell.py --archive docs/results/recipe_pen_5x100 \
        --model docs/results/recipe_pen_5x100/train/uniform_seed0/checkpoints/030000/pretrained_model \
        --seed 0 --n 64 --episodes 20 --code a8032cd --mujoco 4.0.1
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

from _common import REPO
from replay_drift import env_with_mujoco

from lerobot_djfm.bench.runner import EVAL_BATCH_SIZE, TEST_SEED_BASE, lerobot_eval_command, solver_args
from lerobot_djfm.bench.tasks import TASKS
from lerobot_djfm.provenance import cpu_model


def archived_cell(archive: Path, seed: int, solver: str, n: int, model: str = "uniform") -> dict:
    path = archive / "eval" / f"{model}_seed{seed}" / f"{solver}_N{n}" / "eval_info.json"
    if not path.is_file():
        raise FileNotFoundError(f"{archive} has no cell {model} seed {seed} {solver} N={n} (expected {path})")
    return json.loads(path.read_text())


def episode_returns(info: dict) -> list[float]:
    return [float(e["return"]) for e in info["per_task"][0]["metrics"]["djfm_episodes"]]


def same_episodes(a: list[float], b: list[float], tol: float = 1e-9) -> int:
    """How many episodes of two runs on the same reset seeds have the same return."""
    if len(a) != len(b):
        raise ValueError(f"the cells have {len(a)} and {len(b)} episodes; they must cover the same resets")
    return sum(abs(x - y) < tol for x, y in zip(a, b))


def code_tree(commit: str, dest: Path) -> Path:
    """`commit`'s lerobot_djfm package extracted under dest (git archive), to import instead of the working tree's."""
    listed = subprocess.run(["git", "archive", commit, "lerobot_djfm"], cwd=REPO, capture_output=True, check=False)
    if listed.returncode != 0:
        raise ValueError(f"--code {commit}: git archive failed: {listed.stderr.decode().strip()}")
    dest.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=listed.stdout, check=True)
    return dest


def evaluate(version: str, root: Path, checkpoint: Path, task: str, solver: str, n: int, seed: int, episodes: int,
             eval_args: list[str], out: Path, code: Path | None = None, extra_env: dict | None = None) -> dict:
    """lerobot-eval of the checkpoint with MuJoCo `version` first on PYTHONPATH (and `code`'s lerobot_djfm before
    the working tree's); its eval_info.json."""
    env = env_with_mujoco(version, root)
    if code is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(code), env["PYTHONPATH"]])
    env.setdefault("MUJOCO_GL", "egl")
    env.update(extra_env or {})
    cmd = lerobot_eval_command(checkpoint, TASKS[task], solver_args("uniform", solver, n), episodes, EVAL_BATCH_SIZE,
                               TEST_SEED_BASE + seed, out, extra=eval_args)
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"lerobot-eval under MuJoCo {version} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads((out / "eval_info.json").read_text())


def cell_row(args: argparse.Namespace, version: str, archived: list[float], info: dict, cell: dict,
             extra_env: dict) -> dict:
    """One evaluation against the archived cell, as the --out rows record it."""
    return {"archive": args.archive.name, "seed": args.seed, "solver": args.solver, "n": args.n,
            "eval_args": args.eval_arg, "mujoco": version, "episodes": len(archived),
            "same_as_archived": same_episodes(episode_returns(info), archived),
            "success": sum(e["success"] for e in info["per_task"][0]["metrics"]["djfm_episodes"]),
            "cpu": cpu_model(), "archived_cpu": cell.get("djfm_bench", {}).get("cpu"),
            "code": args.code or "working tree", "env": extra_env}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--archive", type=Path, required=True, help="a djfm-bench run folder or its archive")
    parser.add_argument("--model", type=Path, required=True, help="the checkpoint the cell was made with")
    parser.add_argument("--seed", type=int, required=True, help="its training seed (the test episodes follow)")
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--solver", default="dense_jump")
    parser.add_argument("--eval-arg", action="append", default=[], help="the run's own eval flags")
    parser.add_argument("--mujoco", nargs="+", required=True)
    parser.add_argument("--install-root", type=Path, default=REPO / "runs" / "mujoco")
    parser.add_argument("--episodes", type=int, help=f"compare the first K episodes only (a multiple of {EVAL_BATCH_SIZE})")
    parser.add_argument("--code", help="a commit whose lerobot_djfm evaluates (default: the working tree's)")
    parser.add_argument("--env", action="append", default=[], metavar="NAME=VALUE", help="the child's environment")
    parser.add_argument("--out", type=Path, help="a JSON file for the rows (appended to when it exists)")
    args = parser.parse_args(argv)
    if args.episodes is not None and (args.episodes <= 0 or args.episodes % EVAL_BATCH_SIZE):
        parser.error(f"--episodes {args.episodes}: expected a positive multiple of {EVAL_BATCH_SIZE} (the eval batch)")
    bad_env = [item for item in args.env if "=" not in item or item.startswith("=")]
    if bad_env:
        parser.error(f"--env {bad_env[0]!r}: expected NAME=VALUE")
    extra_env = dict(item.split("=", 1) for item in args.env)
    plan_path = args.archive / "plan.json"
    if not plan_path.is_file():
        parser.error(f"--archive {args.archive} has no plan.json: not a djfm-bench run folder")
    task = json.loads(plan_path.read_text())["task"]
    if not (args.model / "config.json").is_file():
        parser.error(f"--model {args.model} is not a saved policy (no config.json)")
    cell = archived_cell(args.archive, args.seed, args.solver, args.n)
    archived = episode_returns(cell)[:args.episodes]
    rows = []
    with tempfile.TemporaryDirectory() as code_dir:
        code = code_tree(args.code, Path(code_dir)) if args.code else None  # one extraction for every version
        for version in args.mujoco:
            with tempfile.TemporaryDirectory() as tmp:
                info = evaluate(version, args.install_root, args.model, task, args.solver, args.n, args.seed,
                                len(archived), args.eval_arg, Path(tmp) / "cell", code, extra_env)
            rows.append(cell_row(args, version, archived, info, cell, extra_env))
            print(f"{args.archive.name} seed {args.seed} {args.solver} N={args.n} under MuJoCo {version}, "
                  f"code {rows[-1]['code']}{''.join(f', {k}={v}' for k, v in extra_env.items())}: "
                  f"{rows[-1]['same_as_archived']}/{len(archived)} episodes as archived", flush=True)
    if args.out is not None:
        previous = json.loads(args.out.read_text()) if args.out.is_file() else []
        tmp = args.out.with_name(args.out.name + ".partial")
        tmp.write_text(json.dumps(previous + rows, indent=2) + "\n")
        tmp.rename(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
