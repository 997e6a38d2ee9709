"""One round of DAgger with the expert actor: the expert's actions at the states a trained policy visits.

`djfm-prep --rollouts` keeps a policy's successful episodes with the policy's own actions (filtered
self-imitation). This asks the other question: at the same visited states, failures included, what
would the expert have done? The env steps the policy's actions; the data record the expert actor's
(`../shared/experts`, plain numpy weights; `check_experts.py` runs them), appended after the first
`--episodes` expert episodes. It needs the expert at training time, which the paper's setting and
the goal's data sizes do not allow: a diagnostic of how much of the gap is the policy's own drift.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/dagger_data.py djfm/walker2d/expert-v0 --episodes 8 \
        --rollouts runs/selfimit_walker_teacher 42 --expert walker --output runs/dagger_walker_data

Give `--rollouts POLICY K` again for DAgger's later rounds (the data aggregated): each policy's K episodes
follow the previous ones, on the next reset seeds. `--relabel-expert-episodes` gives the expert episodes
the same deterministic labels (`datasets_prep.relabel.RelabelledSource`): on pen, whose expert recorded
a Gaussian around its mean action, that takes the recording's noise out of the labels, the states unchanged;
without `--rollouts` it is that alone (the control for the labels' noise).

The record (meta/djfm_source.json's "rollouts") names the expert and the mean distance between its
labels and the policy's actions, over all kept steps and over the failed episodes' steps.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from check_experts import pen_dapg, walker_tqc

from datasets_prep.errors import DatasetPrepError
from datasets_prep.relabel import RelabelledSource
from datasets_prep.rollouts import DEFAULT_SEED, Rollouts
from datasets_prep.sources.minari_source import MinariSource
from datasets_prep.writer import convert

# the deterministic actors: a label is the expert's action, not a draw around it
EXPERT_FILES = {"walker": "walker2d_tqc.npz", "pen": "pen_dapg.npz"}


def expert_actor(name: str, experts_dir: Path):
    """(B, obs_dim) -> (B, act_dim): the expert's deterministic action at each state."""
    path = experts_dir / EXPERT_FILES[name]
    if not path.is_file():
        raise SystemExit(f"error: expert weights {path} not found; expected {EXPERT_FILES[name]} in --experts-dir")
    weights = dict(np.load(path))
    act = walker_tqc(weights) if name == "walker" else pen_dapg(weights, False)
    return lambda obs: act(obs, 0), path.name


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dataset_id", help="the Minari expert dataset (under MINARI_DATASETS_PATH)")
    p.add_argument("--episodes", type=int, required=True, help="its first episodes to keep (8 for Walker2d)")
    p.add_argument("--rollouts", nargs=2, action="append", default=[], metavar=("POLICY", "K"),
                   help="a djfm pretrained_model folder and how many episodes to roll it out and relabel (all kept); "
                   "repeat for later rounds")
    p.add_argument("--rollouts-seed", type=int, default=DEFAULT_SEED, help="first reset seed")
    p.add_argument("--expert", choices=sorted(EXPERT_FILES), required=True)
    p.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    p.add_argument("--relabel-expert-episodes", action="store_true",
                   help="the expert episodes' actions replaced by the deterministic expert's at their states")
    p.add_argument("--output", type=Path, required=True)
    args = p.parse_args(argv)
    if not args.rollouts and not args.relabel_expert_episodes:
        p.error("nothing to relabel: give --rollouts POLICY K and/or --relabel-expert-episodes")

    relabel, name = expert_actor(args.expert, args.experts_dir)
    rounds, seed = [], args.rollouts_seed
    try:
        for policy, count in args.rollouts:
            rounds.append(Rollouts.parse(policy, count, seed=seed, relabel=relabel, relabel_name=name))
            seed += rounds[-1].episodes
        source = MinariSource(args.dataset_id)
        if args.relabel_expert_episodes:
            space = source.action_space
            source = RelabelledSource(source, relabel, name, space.low, space.high)
        result = convert(source, args.output, episodes=args.episodes, rollouts=rounds or None)
    except DatasetPrepError as exc:
        raise SystemExit(f"error: {exc}") from exc
    for record in result.rollouts or []:
        print(json.dumps({k: v for k, v in record.items() if k != "kept_seeds"}, indent=1))
    print(f"wrote {result.num_frames} frames in {result.num_episodes} episodes to {result.root}")
    return result.rollouts


if __name__ == "__main__":
    main()
