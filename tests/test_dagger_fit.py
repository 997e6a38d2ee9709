"""benchmarks/dagger_fit.py's pure parts on exact cases: the step-to-step change within a group, the frame groups."""

import numpy as np
import pytest

from helpers import load_benchmark

dagger_fit = load_benchmark("dagger_fit")


def test_step_change_counts_only_consecutive_frames_of_one_episode_inside_the_group():
    actions = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [100.0, 0.0], [100.0, 1.0]])
    episode = np.array([0, 0, 0, 1, 1])
    everything = np.ones(5, dtype=bool)
    # pairs (0,1): 5, (1,2): 0, (3,4): 1; the jump from episode 0 to 1 is not a step
    assert dagger_fit.mean_step_change(actions, episode, everything) == pytest.approx(2.0)
    # frame 1 out of the group: no pair through it, so only (3,4) is left
    assert dagger_fit.mean_step_change(actions, episode, np.array([1, 0, 1, 1, 1], dtype=bool)) == pytest.approx(1.0)


def test_groups_split_expert_shared_and_later_rollouts_by_fall_and_the_heldout_episodes():
    # episodes 0-1 expert, 2-3 the first (shared) rollouts, 4 a later rollout, 5 held out; horizon 3
    episode = np.array([0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4, 4, 4, 5, 5, 5])
    lengths = {0: 3, 1: 3, 2: 3, 3: 1, 4: 3, 5: 3}
    groups = dagger_fit.group_masks(episode, lengths, expert_eps=2, shared=2, horizon=3, heldout_from=5)
    frames = {name: np.flatnonzero(mask).tolist() for name, mask in groups.items()}
    assert frames == {
        "expert episodes (trained on)": [0, 1, 2, 3, 4, 5],
        "rollouts 1-2, stand": [6, 7, 8],
        "rollouts 1-2, fall": [9],
        "rollouts 3-, stand": [10, 11, 12],
        "held-out expert episodes": [13, 14, 15],
    }  # no later rollout falls, so that group is left out rather than averaged over nothing
