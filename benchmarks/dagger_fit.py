"""Why the expert's labels at the policy's states did not lift the DAgger students: a fit check, no simulator.

The DAgger students (`dagger_data.py`) trained on the expert's actions at the states their teacher visited, and
rolled out no better than the preset. One reading: away from the expert's own states the expert's action turns
sharply (most on the way to a fall), and a horizon-1 student cannot fit it there, so the relabelled frames
cost it capacity without teaching it. This measures each piece on the frames themselves:

- fit: how far each model's action is from the expert's at each group of states (the label; mean L2);
- to the teacher: how far it is from the teacher's action there (the action the env stepped);
- sharpness: how much the expert's label and the teacher's action change from one step to the next
  along the same episodes (mean L2 of the step-to-step change);
- coverage: how near the expert's own held-out states lie to a training set's states, with half the held-out
  expert episodes added or the same number of teacher rollouts (nearest-neighbour distance).

The groups: the expert episodes every student trained on; the relabelled teacher rollouts, first those in
every student's set (the first `--shared-rollouts`), then the rest, each split into the episodes that
stand and those that fall (shorter than the env's time limit); and held-out expert episodes, the states
the 50-episode students had. Actions are the models' deterministic ones (noise_scale 0), clipped to
the env's bounds as the env clips them.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/dagger_fit.py runs/dagger100_walker_data \\
        --heldout djfm/walker2d/expert-v0 8 50 --teacher runs/selfimit_walker_teacher --shared-rollouts 42 \\
        --model dagger42_s0=runs/dagger42_walker_60k_s01/train/uniform_seed0/checkpoints/last/pretrained_model \\
        --expert walker --out docs/results/dagger_fit_walker
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from datetime import date
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table
from dagger_data import expert_actor

from lerobot_djfm.analysis.action_errors import load_policy
from lerobot_djfm.analysis.heldout import dataset_keys, load_frames
from lerobot_djfm.analysis.velocity_field import nearest_rows

CHUNK = 16384  # frames per policy call: bounded memory on the 100k-frame sets


def policy_actions(policy, states: np.ndarray, solver: str, n: int, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The policy's deterministic action (noise_scale 0) at each state, clipped to the env's bounds."""
    from lerobot.utils.constants import OBS_STATE

    cfg = policy.config
    cfg.solver, cfg.num_inference_steps, cfg.noise_scale = solver, n, 0.0
    out = []
    for start in range(0, len(states), CHUNK):
        batch = policy.preprocessor({OBS_STATE: torch.as_tensor(states[start:start + CHUNK], dtype=torch.float32)})
        policy.reset()
        out.append(policy.postprocessor(policy.select_action(batch)).double().numpy())
    return np.clip(np.concatenate(out), low, high)


def mean_step_change(actions: np.ndarray, episode: np.ndarray, mask: np.ndarray) -> float:
    """Mean ||a_{t+1} - a_t|| over consecutive frames of one episode, both in `mask`."""
    ep = np.where(mask, episode, -1)
    pairs = (ep[1:] == ep[:-1]) & (ep[1:] >= 0)
    return float(np.linalg.norm(np.diff(actions, axis=0), axis=1)[pairs].mean())


def nearest_distance(queries: np.ndarray, reference: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Each query's Euclidean distance to its nearest reference row (velocity_field.nearest_rows' neighbour)."""
    q, ref = torch.as_tensor(queries, dtype=torch.float64), torch.as_tensor(reference, dtype=torch.float64)
    return (q - ref[nearest_rows(q, ref, chunk)]).norm(dim=1).numpy()


def coverage(states: np.ndarray, episode: np.ndarray, expert_eps: int, heldout: list[int], rollouts: list[int]) -> dict:
    """How near the second half of the held-out expert episodes lies to the expert episodes plus K more episodes,
    the K the first half of the held-out expert episodes or the first K teacher rollouts: do the teacher's states
    cover the expert's? States standardised by the expert episodes' per-dimension mean and sd."""
    base = episode < expert_eps
    mean, sd = states[base].mean(0), states[base].std(0) + 1e-8
    z = (states - mean) / sd
    half = len(heldout) // 2
    queries = np.isin(episode, heldout[half:])
    extra = {"none": [], f"{half} more expert episodes": heldout[:half],
             f"{half} teacher rollouts": rollouts[:half], f"{2 * half} teacher rollouts": rollouts[:2 * half]}
    out = {"queries": f"{len(heldout) - half} held-out expert episodes ({int(queries.sum())} frames)"}
    for name, eps in extra.items():
        d = nearest_distance(z[queries], z[base | np.isin(episode, eps)])
        out[name] = {"mean": round(float(d.mean()), 4), "p90": round(float(np.percentile(d, 90)), 4)}
    return out


def group_masks(episode: np.ndarray, lengths: dict[int, int], expert_eps: int, shared: int, horizon: int,
                heldout_from: int) -> dict[str, np.ndarray]:
    """Named frame masks over the stacked frames (the dataset's, then the held-out expert episodes')."""
    fell = np.array([lengths[int(e)] < horizon for e in episode])
    in_data = episode < heldout_from
    rollout = in_data & (episode >= expert_eps)
    first = rollout & (episode < expert_eps + shared)
    rest = rollout & (episode >= expert_eps + shared)
    groups = {"expert episodes (trained on)": in_data & (episode < expert_eps)}
    for name, mask in ((f"rollouts 1-{shared}", first), (f"rollouts {shared + 1}-", rest)):
        groups[f"{name}, stand"] = mask & ~fell
        groups[f"{name}, fall"] = mask & fell
    groups["held-out expert episodes"] = ~in_data
    return {k: v for k, v in groups.items() if v.any()}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", type=Path, help="a dagger_data.py dataset: expert episodes, then relabelled rollouts")
    p.add_argument("--heldout", nargs=3, required=True, metavar=("DATASET_ID", "FIRST", "END"),
                   help="the expert's Minari episodes FIRST..END-1, not in any training set")
    p.add_argument("--teacher", type=Path, required=True, help="the policy the rollouts stepped")
    p.add_argument("--shared-rollouts", type=int, required=True, help="rollouts in every student's set (the first K)")
    p.add_argument("--model", action="append", default=[], metavar="NAME=CHECKPOINT", help="a student; repeat")
    p.add_argument("--expert", choices=["walker"], required=True,
                   help="walker only: its data were recorded by the deterministic actor, so recorded actions are labels")
    p.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    p.add_argument("--solver", default="euler")
    p.add_argument("--n", type=int, default=4, help="velocity evaluations per action (the teacher's N)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    models = dict(m.split("=", 1) for m in args.model)
    if len(models) != len(args.model) or not all(models):
        p.error("--model takes NAME=CHECKPOINT with distinct names")
    source_path = args.data / "meta" / "djfm_source.json"
    if not source_path.is_file() or "rollouts" not in json.loads(source_path.read_text()):
        p.error(f"{args.data} is not a dagger_data.py dataset: expected {source_path} with a rollouts record")
    for path in (args.teacher, *map(Path, models.values())):
        if not (path / "config.json").is_file():
            p.error(f"{path} is not a pretrained_model folder: no config.json there")

    import gymnasium as gym
    from lerobot.utils.constants import ACTION, OBS_STATE

    from datasets_prep.sources.minari_source import MinariSource

    source_record = json.loads(source_path.read_text())
    record = source_record["rollouts"]
    record = record[0] if isinstance(record, list) else record
    expert_eps = int(record["episodes"].split()[1].split("..")[0])
    frames, episode = load_frames(args.data, source_record["repo_id"], dataset_keys(args.data, source_record["repo_id"]))
    states, labels, episode = frames[OBS_STATE].double().numpy(), frames[ACTION].double().numpy(), episode.numpy()
    lengths = {int(e): int(c) for e, c in zip(*np.unique(episode, return_counts=True), strict=True)}

    dataset_id, first, end = args.heldout[0], int(args.heldout[1]), int(args.heldout[2])
    heldout_from = max(lengths) + 1
    held = list(MinariSource(dataset_id).read(range(first, end)))
    for i, ep in enumerate(held):
        lengths[heldout_from + i] = len(ep.actions)
    states = np.concatenate([states, *(ep.observations for ep in held)])
    labels = np.concatenate([labels, *(ep.actions for ep in held)])
    episode = np.concatenate([episode, *(np.full(len(ep.actions), heldout_from + i) for i, ep in enumerate(held))])

    env = gym.make(record["env_id"])
    low, high, horizon = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64), env.spec.max_episode_steps
    env.close()
    expert, expert_name = expert_actor(args.expert, args.experts_dir)
    # the data's labels are the expert's action at its states; the held-out episodes' too (deterministic walker)
    groups = group_masks(episode, lengths, expert_eps, args.shared_rollouts, horizon, heldout_from)
    teacher = policy_actions(load_policy(args.teacher), states, args.solver, args.n, low, high)
    label_check = float(np.abs(np.clip(expert(states), low, high) - labels).max())

    def distances(actions: np.ndarray, to: np.ndarray) -> dict[str, float]:
        gap = np.linalg.norm(actions - to, axis=1)
        return {g: round(float(gap[m].mean()), 4) for g, m in groups.items()}

    rows = {"teacher": {"fit": distances(teacher, labels), "to_teacher": distances(teacher, teacher)}}
    for name, checkpoint in models.items():
        actions = policy_actions(load_policy(Path(checkpoint)), states, args.solver, args.n, low, high)
        rows[name] = {"fit": distances(actions, labels), "to_teacher": distances(actions, teacher)}
    sharpness = {g: {"label": round(mean_step_change(labels, episode, m), 4),
                     "teacher": round(mean_step_change(teacher, episode, m), 4),
                     "frames": int(m.sum()), "episodes": len(np.unique(episode[m]))} for g, m in groups.items()}

    rollout_eps = [e for e in sorted(lengths) if expert_eps <= e < heldout_from]
    near = coverage(states, episode, expert_eps, list(range(heldout_from, heldout_from + len(held))), rollout_eps)

    args.out.mkdir(parents=True, exist_ok=True)
    result = {"data": str(args.data), "heldout": args.heldout, "teacher": str(args.teacher), "models": models,
              "expert": expert_name, "solver": args.solver, "n": args.n, "noise_scale": 0.0,
              "label_check_max_abs": label_check, "groups": sharpness, "rows": rows, "coverage": near,
              "command": "python benchmarks/dagger_fit.py " + shlex.join(argv if argv is not None else sys.argv[1:]),
              "machine": machine(), "date": date.today().isoformat(), "git": git_rev()}
    (args.out / "fit.json").write_text(json.dumps(result, indent=1) + "\n")
    names = list(groups)
    header = ["model", *names]
    text = [f"Mean L2 distance to the expert's action (the label), {args.solver} N = {args.n}, noise_scale 0:\n",
            table(header, [[n, *(r["fit"][g] for g in names)] for n, r in rows.items()]),
            "\nMean L2 distance to the teacher's action (the action the env stepped):\n",
            table(header, [[n, *(r["to_teacher"][g] for g in names)] for n, r in rows.items() if n != "teacher"]),
            "\nStep-to-step change along the episodes (mean L2), and the group sizes:\n",
            table(["", *names], [["the expert's label", *(sharpness[g]["label"] for g in names)],
                                  ["the teacher's action", *(sharpness[g]["teacher"] for g in names)],
                                  ["frames", *(sharpness[g]["frames"] for g in names)],
                                  ["episodes", *(sharpness[g]["episodes"] for g in names)]]),
            (f"\nNearest-neighbour distance of {near['queries']} to the {expert_eps} expert episodes' states plus more"
             f" episodes' (states standardised by the {expert_eps} expert episodes):\n"),
            table([f"added to the {expert_eps} expert episodes", "mean", "90th percentile"],
                  [[k, v["mean"], v["p90"]] for k, v in near.items() if k != "queries"])]
    (args.out / "table.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))
    print(f"labels re-computed from the expert: max |difference| {label_check:.2e}")
    return result


if __name__ == "__main__":
    main()
