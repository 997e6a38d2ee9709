"""benchmarks/dagger_fit.py's pure parts on exact cases: the step-to-step change within a group, the frame groups,
the nearest-neighbour coverage of held-out states."""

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


def test_nearest_distance_is_the_closest_reference_row():
    queries = np.array([[0.0, 0.0], [10.0, 0.0]])
    reference = np.array([[3.0, 4.0], [10.0, 1.0], [-1.0, 0.0]])
    np.testing.assert_allclose(dagger_fit.nearest_distance(queries, reference, chunk=1), [1.0, 1.0])


def test_coverage_says_which_added_episodes_lie_near_the_heldout_states():
    # 1-D states: episode 0 is the expert's own; held-out expert episodes 3 and 4 sit at 5 (the second half, 4, is
    # the query); teacher rollouts 1 and 2 stay near the expert's state 0, so they add nothing near 5
    states = np.array([[-1.0], [1.0], [0.5], [0.2], [5.0], [5.0]])
    episode = np.array([0, 0, 1, 2, 3, 4])
    near = dagger_fit.coverage(states, episode, expert_eps=1, heldout=[3, 4], rollouts=[1, 2])
    assert near["queries"] == "1 held-out expert episodes (1 frames)"
    assert near["none"]["mean"] == pytest.approx(4.0)  # |5 - 1| in units of the expert's sd, which is 1
    assert near["1 teacher rollouts"]["mean"] == pytest.approx(4.0)
    assert near["2 teacher rollouts"]["mean"] == pytest.approx(4.0)
    assert near["1 more expert episodes"]["mean"] == pytest.approx(0.0)


def test_refuses_a_folder_that_is_not_a_dagger_dataset_or_a_checkpoint(tmp_path, capsys):
    args = ["--heldout", "id", "8", "50", "--shared-rollouts", "1", "--expert", "walker", "--out", str(tmp_path / "out")]
    with pytest.raises(SystemExit) as exit_info:
        dagger_fit.main([str(tmp_path / "none"), "--teacher", str(tmp_path), *args])
    assert exit_info.value.code == 2
    assert f"{tmp_path / 'none'} is not a dagger_data.py dataset" in capsys.readouterr().err
    (tmp_path / "data" / "meta").mkdir(parents=True)
    (tmp_path / "data" / "meta" / "djfm_source.json").write_text('{"rollouts": {}}')
    with pytest.raises(SystemExit):
        dagger_fit.main([str(tmp_path / "data"), "--teacher", str(tmp_path / "teacher"), *args])
    assert f"{tmp_path / 'teacher'} is not a pretrained_model folder" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
