"""How far a few solver steps land from many, on the training states: the off-line check of what
shortcut self-consistency is for (`shortcut_fraction`).

    python benchmarks/step_gap.py CKPT [CKPT ...] --labels A B --dataset-root DIR --repo-id ID \\
        --out docs/results/step_gap [--solver euler] [--noise-scale 0] [--state-noise 0 0.1]

Each checkpoint acts on every frame's observation at each N (one batch per N, the same start noise):
the table gives the mean absolute difference between its N-step and its 64-step actions (data
units), and each N's mean absolute error to the recorded action. `--state-noise` adds rows at
states moved off the data by that fraction of each state dim's std (Gaussian, fixed seed), where a
closed loop goes when it drifts. Off-line only: closed-loop returns are djfm-bench's job.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from datetime import date
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parents[1]))

from _common import git_rev, machine, table  # noqa: E402

from lerobot_djfm.analysis.action_errors import load_policy, sampled_actions  # noqa: E402
from lerobot_djfm.analysis.heldout import load_frames  # noqa: E402

N_VALUES = (1, 2, 4, 16, 64)


def gaps(policy, frames: dict[str, torch.Tensor], solver: str, noise_scale: float, seed: int) -> dict:
    """{n: (mean |a_N - a_64|, mean |a_N - recorded|)} over every frame."""
    from lerobot.utils.constants import ACTION

    cfg = policy.config
    cfg.solver, cfg.noise_scale = solver, noise_scale
    everything = torch.ones(len(frames[ACTION]), dtype=torch.bool)
    actions = {}
    for n in N_VALUES:
        cfg.num_inference_steps = n
        actions[n] = sampled_actions(policy, frames, everything, seed)
    finest = actions[N_VALUES[-1]]
    return {n: (float((a - finest).abs().mean()), float((a - frames[ACTION]).abs().mean())) for n, a in actions.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+", type=Path, help="pretrained_model folders")
    p.add_argument("--labels", nargs="+", required=True)
    p.add_argument("--dataset-root", type=Path, required=True)
    p.add_argument("--repo-id", required=True)
    p.add_argument("--solver", default="euler", choices=["euler", "dense_jump"])
    p.add_argument("--noise-scale", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--state-noise", type=float, nargs="+", default=[0.0], metavar="S",
                   help="state perturbations, x each state dim's std (0 = the recorded states)")
    p.add_argument("--out", type=Path, required=True, help="folder for results.json and table.md")
    args = p.parse_args(argv)
    if len(args.labels) != len(args.checkpoints):
        p.error(f"--labels needs one name per checkpoint: {len(args.checkpoints)} checkpoints, {len(args.labels)} labels")
    from lerobot.utils.constants import ACTION, OBS_STATE

    if any(not 0.0 <= s < 10.0 for s in args.state_noise):
        p.error(f"--state-noise values must lie in [0, 10) (x each state dim's std), got {args.state_noise}")
    if not (args.dataset_root / "meta" / "info.json").is_file():  # LeRobotDataset would try the Hub instead
        print(f"error: no LeRobotDataset at {args.dataset_root} (its meta/info.json is missing)", file=sys.stderr)
        return 1
    try:
        frames, _ = load_frames(args.dataset_root, args.repo_id, [OBS_STATE, ACTION])
        policies = [load_policy(ckpt) for ckpt in args.checkpoints]
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    rows = {}
    offsets = torch.randn(frames[OBS_STATE].shape, generator=torch.Generator().manual_seed(args.seed))
    for scale in args.state_noise:
        moved = {**frames, OBS_STATE: frames[OBS_STATE] + scale * frames[OBS_STATE].std(0) * offsets}
        for label, policy in zip(args.labels, policies, strict=True):
            rows[label if scale == 0 else f"{label}, states + {scale:g} std"] = gaps(
                policy, moved, args.solver, args.noise_scale, args.seed
            )
    cells = table(["model", *(f"N={n}" for n in N_VALUES)],
                  [[label, *(f"{g:.3f} ({e:.3f})" for g, e in (row[n] for n in N_VALUES))] for label, row in rows.items()])
    command = "python benchmarks/step_gap.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    note = (f"Cells: mean |a_N - a_64| over the {len(frames[ACTION])} frames (mean |a_N - recorded action|), data units; "
            f"{args.solver}, noise_scale {args.noise_scale:g}, seed {args.seed}.\n")
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"command": command, "date": date.today().isoformat(), "machine": machine(), "git": git_rev(),
            "frames": len(frames[ACTION]), "solver": args.solver, "noise_scale": args.noise_scale,
            "state_noise": args.state_noise}
    (args.out / "results.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    (args.out / "table.md").write_text(note + "\n" + cells + "\n")
    print(note + cells)
    return 0


if __name__ == "__main__":
    sys.exit(main())
