"""Which MuJoCo recorded a dataset: replay its actions open loop from each episode's reset seed and
measure how far the simulator's observations drift from the recorded ones.

The simulator that recorded the data replays it exactly (drift 0); another version's contacts and
solver drift away. Policies trained on the data are scored in the simulator, so a version whose
dynamics differ from the data's scores them on other physics (docs/results.md, "The physics engine").

    # the interpreter's own MuJoCo:
    python benchmarks/replay_drift.py --dataset djfm/pen/expert-v0 --env AdroitHandPen-v1 --episodes 10
    # several versions, each installed (pip --target, from the package index) under runs/mujoco/<v>:
    python benchmarks/replay_drift.py --dataset djfm/pen/expert-v0 --env AdroitHandPen-v1 --episodes 10 \
        --mujoco 3.17.0 4.0.1 4.1.0 4.2.0 --out docs/results/replay_drift_pen

Episode k of the dataset is replayed from reset seed k (how djfm's recorder and minari.DataCollector
runs seeded them: ../shared/datasets/README.md).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import REPO, git_rev, machine, table

EXACT = 1e-9  # below this an episode counts as replayed exactly (float64 round-off is ~1e-16)
SHOWN = 1e-6  # the first step whose drift exceeds this is where the dynamics part


def replay_episode(env, observations: np.ndarray, actions: np.ndarray, seed: int) -> dict:
    """Max |simulated - recorded| at reset and over the episode, and the first step above SHOWN."""
    obs, _ = env.reset(seed=seed)
    reset_gap = float(np.abs(obs - observations[0]).max())
    drift, first = 0.0, None
    for t, action in enumerate(actions):
        obs, *_ = env.step(action)
        gap = float(np.abs(obs - observations[t + 1]).max())
        drift = max(drift, gap)
        if first is None and gap > SHOWN:
            first = t + 1
    return {"seed": seed, "reset_gap": reset_gap, "max_drift": drift, "first_step_above_1e-6": first,
            "steps": len(actions)}


def replay(dataset_id: str, env_id: str, episodes: int) -> dict:
    """Every one of the dataset's first `episodes` episodes replayed in this interpreter's MuJoCo."""
    import gymnasium as gym
    import minari
    import mujoco

    try:
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
    except ImportError:
        pass
    dataset = minari.load_dataset(dataset_id)
    if episodes > dataset.total_episodes:
        raise ValueError(f"--episodes {episodes}: {dataset_id} has only {dataset.total_episodes} episodes")
    env = gym.make(env_id)
    rows = [replay_episode(env, ep.observations, ep.actions, int(ep.id))
            for ep in dataset.iterate_episodes(episode_indices=list(range(episodes)))]
    env.close()
    drifts = [r["max_drift"] for r in rows]
    return {"mujoco": mujoco.__version__, "dataset": dataset_id, "env": env_id, "episodes": rows,
            "exact_episodes": sum(d < EXACT for d in drifts), "median_max_drift": float(np.median(drifts)),
            "max_reset_gap": max(r["reset_gap"] for r in rows)}


def install(version: str, root: Path) -> Path:
    """MuJoCo `version` in its own folder (pip --target, no dependencies), reused when already there.
    MuJoCo 4 is three packages that must match."""
    target = root / version
    if not (target / f"mujoco-{version}.dist-info").is_dir():
        if target.exists():
            raise FileExistsError(f"{target} exists but holds no MuJoCo {version} install; pass another --install-root")
        packages = [f"mujoco=={version}"]
        if int(version.split(".")[0]) >= 4:
            packages += [f"mujoco-core=={version}", f"mujoco-studio=={version}"]
        tmp = target.with_name(target.name + ".partial")
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(tmp), *packages],
                       check=True)
        tmp.rename(target)
    return target


def env_with_mujoco(version: str, root: Path) -> dict[str, str]:
    """os.environ for a child process that imports MuJoCo `version` (installed if missing) and this repo."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(install(version, root)), str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    return env


def replay_with(version: str, root: Path, dataset_id: str, env_id: str, episodes: int) -> dict:
    """replay() in a child interpreter whose MuJoCo is `version` (its folder first on PYTHONPATH)."""
    env = env_with_mujoco(version, root)
    code = ("import json, sys; sys.path.insert(0, 'benchmarks'); from replay_drift import replay; "
            f"print('RESULT' + json.dumps(replay({dataset_id!r}, {env_id!r}, {episodes})))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, check=False)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"replay under MuJoCo {version} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    result = json.loads(lines[-1][len("RESULT"):])
    if result["mujoco"] != version:
        raise RuntimeError(f"asked for MuJoCo {version}, the child imported {result['mujoco']}")
    return result


def summary_table(results: list[dict]) -> str:
    rows = [[r["mujoco"], f"{r['exact_episodes']}/{len(r['episodes'])}", f"{r['median_max_drift']:.2e}",
             f"{max(x['max_drift'] for x in r['episodes']):.2e}", f"{r['max_reset_gap']:.1e}"] for r in results]
    return table(["MuJoCo", "episodes replayed exactly", "median max drift", "largest drift", "reset gap"], rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataset", required=True, help="a Minari dataset id (MINARI_DATASETS_PATH)")
    parser.add_argument("--env", required=True, help="the gymnasium env id it was recorded in")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--mujoco", nargs="+", help="versions to compare (default: this interpreter's)")
    parser.add_argument("--install-root", type=Path, default=REPO / "runs" / "mujoco")
    parser.add_argument("--out", type=Path, help="folder for results.json and table.md")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.out is not None and args.out.exists():
        parser.error(f"--out {args.out} exists; choose a new folder")
    if args.mujoco:
        results = [replay_with(v, args.install_root, args.dataset, args.env, args.episodes) for v in args.mujoco]
    else:
        results = [replay(args.dataset, args.env, args.episodes)]
    text = summary_table(results)
    print(text)
    if args.out is not None:
        meta = {"command": " ".join(["python", "benchmarks/replay_drift.py", *(argv or sys.argv[1:])]),
                "date": datetime.now(UTC).isoformat(timespec="seconds"), "machine": machine(), "git": git_rev()}
        tmp = args.out.with_name(args.out.name + ".partial")
        tmp.mkdir(parents=True)
        (tmp / "results.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2) + "\n")
        (tmp / "table.md").write_text(
            f"{args.dataset} replayed open loop in {args.env}, first {args.episodes} episodes "
            f"(exact: max drift < {EXACT:g}).\n\n{text}\n")
        tmp.rename(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
