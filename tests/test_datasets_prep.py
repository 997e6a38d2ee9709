"""djfm-prep: real Minari datasets (recorded here with minari.DataCollector) and tiny D4RL files in,
LeRobotDataset v3 out; every frame, boundary, order and metadata field checked against the source.

Nothing here reads ../shared: each test builds its own data.
"""

from __future__ import annotations

import json
import pickle
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import cli_env, run_cli

from datasets_prep import cli
from datasets_prep.metadata import read_source_metadata, source_env_id

WALKER_ID = "test/walker2d/tiny-v0"  # 12 episodes: ids 10 and 11 sort before 2 alphabetically
WALKER_EPISODES = 12
PEN_ID = "test/pen/tiny-v0"
NAN_ID = "test/walker2d/nan-v0"  # NaN in episode 3, observation index 5
NAN_EPISODE, NAN_STEP = 3, 5

# DataCollector warns about the deliberate NaN (not in the Box) and gymnasium about env versions.
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


# ---------------------------------------------------------------------------------------------
# Source data, recorded with real envs
# ---------------------------------------------------------------------------------------------


class _ResetInfoSuccess(gym.Wrapper):
    """Adroit's reset info lacks `success`; Minari needs the same info keys on reset and step."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, "success": np.False_}


class _NaNAt(gym.Wrapper):
    """Corrupts one observation, as a broken simulator or recorder would."""

    def __init__(self, env, episode, step):
        super().__init__(env)
        self.episode, self.t, self.target = -1, 0, (episode, step)

    def reset(self, **kwargs):
        self.episode, self.t = self.episode + 1, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, rew, term, trunc, info = self.env.step(action)
        self.t += 1
        if (self.episode, self.t) == self.target:
            obs = obs.copy()
            obs[2] = np.nan
        return obs, rew, term, trunc, info


def _record(env, dataset_id: str, n_episodes: int, record_infos: bool = False):
    """Random-action rollouts through minari.DataCollector, seeds 0..n-1 (reproducible)."""
    import minari

    collector = minari.DataCollector(env, record_infos=record_infos)
    collector.action_space.seed(0)
    for seed in range(n_episodes):
        collector.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, _ = collector.step(collector.action_space.sample())
            done = term or trunc
    ds = collector.create_dataset(dataset_id, author="djfm tests", description="random actions")
    collector.close()
    return ds


@pytest.fixture(scope="module")
def minari_root(tmp_path_factory):
    """A MINARI_DATASETS_PATH with three real datasets: walker (12 ep), pen (success infos), NaN walker."""
    import gymnasium_robotics  # noqa: F401  (registers AdroitHandPen-v1)

    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        _record(gym.make("Walker2d-v5", max_episode_steps=25), WALKER_ID, WALKER_EPISODES)
        _record(_ResetInfoSuccess(gym.make("AdroitHandPen-v1", max_episode_steps=15)), PEN_ID, 3, True)
        _record(_NaNAt(gym.make("Walker2d-v5", max_episode_steps=12), NAN_EPISODE, NAN_STEP), NAN_ID, 5)
    return root


@pytest.fixture(autouse=True)
def _minari_env(request, monkeypatch):
    """Every test sees the recorded datasets (the CLI reads MINARI_DATASETS_PATH like minari does)."""
    if "minari_root" in request.fixturenames:
        monkeypatch.setenv("MINARI_DATASETS_PATH", str(request.getfixturevalue("minari_root")))
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")


def _minari_episodes(dataset_id: str) -> dict:
    import minari

    return {int(ep.id): ep for ep in minari.load_dataset(dataset_id).iterate_episodes()}


def _write_flat_hdf5(path: Path, obs, act, rew, term, timeouts=None, success=None) -> Path:
    """A D4RL-layout file: one array per key over all steps."""
    with h5py.File(path, "w") as f:
        f["observations"], f["actions"], f["rewards"], f["terminals"] = obs, act, rew, term
        if timeouts is not None:
            f["timeouts"] = timeouts
        if success is not None:
            f["infos/goal_achieved"] = success
    return path


def _flat_walker_arrays(n: int, seed: int = 0, obs_dim: int = 17, act_dim: int = 6):
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=(n, obs_dim)).astype(np.float32),
        rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
    )


# ---------------------------------------------------------------------------------------------
# Reading the output back
# ---------------------------------------------------------------------------------------------


def _run(argv, capsys):
    """The CLI in-process: (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _load(root: Path, repo_id: str):
    """Opens the output with LeRobot itself (proves it is a loadable v3 dataset) and returns its columns."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root)
    cols = ds.hf_dataset.with_format("numpy")[:]
    return ds, cols


def _episode_rows(cols: dict, index: int) -> np.ndarray:
    return np.flatnonzero(cols["episode_index"] == index)


def _no_leftovers(parent: Path, name: str) -> None:
    """Neither the output nor a staging folder remains next to it."""
    assert not (parent / name).exists()
    assert [p.name for p in parent.iterdir() if "djfm-prep" in p.name] == []


# ---------------------------------------------------------------------------------------------
# Minari
# ---------------------------------------------------------------------------------------------


def test_minari_every_frame_equals_its_source_in_numeric_episode_order(minari_root, tmp_path, capsys):
    out = tmp_path / "walker"
    code, stdout, err = _run(["minari", WALKER_ID, "--output", out, "--repo-id", "local/walker"], capsys)
    assert code == 0, err
    source = _minari_episodes(WALKER_ID)
    ds, cols = _load(out, "local/walker")

    assert ds.meta.total_episodes == WALKER_EPISODES
    assert ds.fps == 125  # Walker2d-v5: dt = 0.008 s
    assert ds.meta.features["observation.state"]["dtype"] == "float32"
    assert ds.meta.features["action"]["dtype"] == "float32"
    assert "next.success" not in ds.meta.features  # the source records no success
    assert set(cols["task_index"]) == {0} and ds.meta.tasks.index.tolist() == ["Walker2d-v5"]
    for k in range(WALKER_EPISODES):  # dataset episode k is source episode k (not alphabetical order)
        ep, rows = source[k], _episode_rows(cols, k)
        n = len(ep.actions)
        assert len(rows) == n and len(ep.observations) == n + 1
        np.testing.assert_array_equal(
            cols["observation.state"][rows], ep.observations[:-1].astype(np.float32)
        )
        np.testing.assert_array_equal(cols["action"][rows], ep.actions.astype(np.float32))
        np.testing.assert_array_equal(cols["next.reward"][rows], ep.rewards.astype(np.float32))
        np.testing.assert_array_equal(cols["next.done"][rows], ep.terminations | ep.truncations)
        np.testing.assert_array_equal(cols["frame_index"][rows], np.arange(n))
        assert cols["next.done"][rows][-1] and not cols["next.done"][rows][:-1].any()
    assert len(cols["index"]) == sum(len(e.actions) for e in source.values())
    assert "wrote" in stdout and str(out) in stdout


def test_minari_episodes_k_takes_the_first_k_and_records_provenance(minari_root, tmp_path, capsys):
    out = tmp_path / "walker11"
    code, _, err = _run(["minari", WALKER_ID, "--episodes", 11, "--output", out], capsys)
    assert code == 0, err
    source = _minari_episodes(WALKER_ID)
    _, cols = _load(out, "local/walker11")
    assert sorted(set(cols["episode_index"])) == list(range(11))
    np.testing.assert_array_equal(
        cols["observation.state"][_episode_rows(cols, 10)], source[10].observations[:-1].astype(np.float32)
    )

    meta = read_source_metadata(out)
    assert meta["converter"] == "djfm-prep" and meta["converter_version"]
    assert meta["repo_id"] == "local/walker11"
    assert meta["source"]["kind"] == "minari" and meta["source"]["dataset_id"] == WALKER_ID
    assert meta["env"]["env_id"] == meta["env"]["source_env_id"] == "Walker2d-v5" == source_env_id(out)
    assert meta["env"]["observation_shape"] == [17] and meta["env"]["action_shape"] == [6]
    assert meta["env"]["fps"] == 125 and meta["env"]["dt"] == pytest.approx(0.008)
    sel = meta["selection"]
    assert sel["episodes"] == 11 and sel["max_frames"] is None
    assert sel["source_episode_ids"] == list(range(11))
    assert sel["num_frames"] == len(cols["index"]) == sum(len(source[k].actions) for k in range(11))
    # LeRobot keeps its own info.json intact (our record lives in meta/djfm_source.json)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 11


# ---------------------------------------------------------------------------------------------
# --mirror: left-right mirrored copies (datasets_prep/mirror.py)
# ---------------------------------------------------------------------------------------------

QPOS_MIRROR = [0, 1, 2, 6, 7, 8, 3, 4, 5]  # rootx, rootz, rooty, then the right and left leg joints swapped


@pytest.mark.parametrize("env_id, symmetric", [("Walker2d-v5", True), ("Walker2d-v4", False)])
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_walker2d_mirror_maps_trajectories_onto_trajectories_in_v5_only(env_id, symmetric):
    """Steps the env and a twin started in the mirrored state with mirrored actions: in v5 the twin's
    observations and rewards are the original's mirrored, to float rounding, through contacts and falls;
    in v4 (feet friction 0.9 vs 1.9) they part."""
    from datasets_prep.mirror import MIRRORS

    mirror = MIRRORS["Walker2d-v5"]
    env, twin = gym.make(env_id).unwrapped, gym.make(env_id).unwrapped
    env.reset(seed=0)
    twin.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(30):  # a generic state: off the reset pose, feet on the floor
        env.step(rng.uniform(-1, 1, 6))
    twin.set_state(env.data.qpos[QPOS_MIRROR].copy(), env.data.qvel[QPOS_MIRROR].copy())
    np.testing.assert_array_equal(twin._get_obs(), env._get_obs()[list(mirror.state)])
    worst_obs = worst_reward = 0.0
    for _ in range(100):
        action = rng.uniform(-1, 1, 6)
        obs, reward, *_ = env.step(action)
        twin_obs, twin_reward, *_ = twin.step(action[list(mirror.action)])
        worst_obs = max(worst_obs, float(np.abs(twin_obs - obs[list(mirror.state)]).max()))
        worst_reward = max(worst_reward, abs(twin_reward - reward))
    if symmetric:
        assert worst_obs < 1e-9 and worst_reward < 1e-9
    else:
        assert worst_obs > 0.1


def test_mirror_appends_each_episode_mirrored_after_the_originals(minari_root, tmp_path, capsys):
    from datasets_prep.mirror import MIRRORS

    out = tmp_path / "walker_mirror"
    code, stdout, err = _run(["minari", WALKER_ID, "--episodes", 3, "--mirror", "--output", out], capsys)
    assert code == 0, err
    source = _minari_episodes(WALKER_ID)
    ds, cols = _load(out, "local/walker_mirror")
    mirror = MIRRORS["Walker2d-v5"]
    assert ds.meta.total_episodes == 6
    frames = sum(len(source[k].actions) for k in range(3))
    assert len(cols["index"]) == 2 * frames and f"wrote {2 * frames} frames in 6 episodes" in stdout
    for k in range(3):
        ep, rows, mirrored = source[k], _episode_rows(cols, k), _episode_rows(cols, 3 + k)
        state = ep.observations[:-1].astype(np.float32)
        np.testing.assert_array_equal(cols["observation.state"][rows], state)
        np.testing.assert_array_equal(cols["observation.state"][mirrored], state[:, list(mirror.state)])
        np.testing.assert_array_equal(cols["action"][mirrored], ep.actions.astype(np.float32)[:, list(mirror.action)])
        for column in ("next.reward", "next.done", "frame_index"):
            np.testing.assert_array_equal(cols[column][mirrored], cols[column][rows])
    # the stats LeRobot trains with are over both halves: a mirrored column pair has equal means
    mean = np.asarray(ds.meta.stats["observation.state"]["mean"])
    np.testing.assert_allclose(mean[list(mirror.state)], mean, rtol=1e-5, atol=1e-6)
    record = read_source_metadata(out)["mirrored"]
    assert record["state_permutation"] == list(mirror.state) and record["action_permutation"] == list(mirror.action)
    assert record["episodes"] == "episodes 3..5 mirror episodes 0..2"
    assert read_source_metadata(tmp_path / "walker_mirror")["selection"]["num_episodes"] == 3
    code, _, _ = _run(["minari", WALKER_ID, "--episodes", 3, "--output", tmp_path / "plain"], capsys)
    assert code == 0 and read_source_metadata(tmp_path / "plain")["mirrored"] is None


def test_mirror_of_an_env_without_a_known_symmetry_is_refused_before_writing(minari_root, tmp_path, capsys):
    code, _, err = _run(["minari", PEN_ID, "--mirror", "--output", tmp_path / "pen"], capsys)
    assert code == 2
    assert "--mirror: no exact left-right symmetry is known for 'AdroitHandPen-v1'; expected one of ['Walker2d-v5']" in err
    _no_leftovers(tmp_path, "pen")


def test_mirror_permutations_swap_the_legs_and_are_their_own_inverse():
    from datasets_prep.mirror import MIRRORS

    mirror = MIRRORS["Walker2d-v5"]
    assert mirror.state == (0, 1, 5, 6, 7, 2, 3, 4, 8, 9, 10, 14, 15, 16, 11, 12, 13)
    assert mirror.action == (3, 4, 5, 0, 1, 2)
    for perm in (mirror.state, mirror.action):
        assert [perm[i] for i in perm] == list(range(len(perm)))


def test_minari_max_frames_cuts_the_last_episode(minari_root, tmp_path, capsys):
    source = _minari_episodes(WALKER_ID)
    first = len(source[0].actions)
    budget = first + 7
    out = tmp_path / "walker_frames"
    code, _, err = _run(["minari", WALKER_ID, "--max-frames", budget, "--output", out], capsys)
    assert code == 0, err
    _, cols = _load(out, "local/walker_frames")
    assert len(cols["index"]) == budget
    rows = _episode_rows(cols, 1)
    assert len(rows) == 7
    np.testing.assert_array_equal(cols["action"][rows], source[1].actions[:7])
    sel = read_source_metadata(out)["selection"]
    assert (
        sel["max_frames"] == budget
        and sel["last_episode_cut"] is True
        and sel["source_episode_ids"] == [0, 1]
    )


# ---------------------------------------------------------------------------------------------
# --min-return: filtered BC (datasets_prep.episodes.filter_by_return)
# ---------------------------------------------------------------------------------------------


def test_filter_by_return_keeps_the_order_and_records_what_it_drops():
    from datasets_prep.episodes import Selection, filter_by_return

    sel = Selection((4, 7, 9, 12), (10, 20, 30, 5), episodes=4)
    kept = filter_by_return(sel, [5.0, -1.0, 5.0, 2.5], 2.5)  # the threshold itself is kept
    assert kept.source_ids == (4, 9, 12) and kept.lengths == (10, 30, 5) and kept.num_frames == 45
    assert kept.episodes == 4 and kept.min_return == 2.5 and kept.dropped == ((7, -1.0),)
    record = kept.to_dict()
    assert record["num_episodes"] == 3 and record["source_episode_ids"] == [4, 9, 12]
    assert record["min_return"] == 2.5
    assert record["dropped_by_min_return"] == [{"source_id": 7, "return": -1.0}]
    # a --max-frames cut survives only if its (cut) episode is kept
    cut = Selection((0, 1), (8, 3), max_frames=11, last_cut=True)
    assert filter_by_return(cut, [1.0, 2.0], 1.5).last_cut is True
    assert filter_by_return(cut, [2.0, 1.0], 1.5).last_cut is False
    assert Selection((0,), (8,)).to_dict()["min_return"] is None


@pytest.mark.parametrize(
    "returns, min_return, message",
    [
        ([1.0, 2.0], 3.0, "--min-return 3 drops all 2 selected episodes (returns 1.0 to 2.0)"),
        ([1.0, float("nan")], 0.0, "episode 8: its return is nan; --min-return needs finite rewards"),
        ([1.0, 2.0], float("nan"), "--min-return nan: expected a finite number"),
    ],
)
def test_filter_by_return_refuses_what_it_cannot_decide(returns, min_return, message):
    from datasets_prep.episodes import Selection, filter_by_return
    from datasets_prep.errors import DatasetPrepError

    with pytest.raises(DatasetPrepError) as err:
        filter_by_return(Selection((3, 8), (5, 5)), returns, min_return)
    assert message in str(err.value)


def test_min_return_writes_only_the_kept_episodes_exactly(minari_root, tmp_path, capsys):
    source = _minari_episodes(WALKER_ID)
    returns = {k: float(np.sum(source[k].rewards, dtype=np.float64)) for k in range(6)}
    threshold = float(np.median(list(returns.values())))
    kept = [k for k in range(6) if returns[k] >= threshold]
    dropped = [k for k in range(6) if returns[k] < threshold]
    assert kept and dropped  # random-action walkers differ in return
    out = tmp_path / "walker_kept"
    argv = ["minari", WALKER_ID, "--episodes", 6, "--min-return", repr(threshold), "--mirror", "--output", out]
    code, stdout, err = _run(argv, capsys)
    assert code == 0, err
    assert f"dropped {len(dropped)} episode(s): source ids {', '.join(map(str, dropped))}" in err
    ds, cols = _load(out, "local/walker_kept")
    assert ds.meta.total_episodes == 2 * len(kept)  # the mirrors are of the kept episodes only
    for index, k in enumerate(kept):
        rows = _episode_rows(cols, index)
        state = source[k].observations[:-1].astype(np.float32)
        np.testing.assert_array_equal(cols["observation.state"][rows], state)
        np.testing.assert_array_equal(cols["action"][rows], source[k].actions)
    frames = sum(len(source[k].actions) for k in kept)
    assert f"wrote {2 * frames} frames in {2 * len(kept)} episodes" in stdout
    sel = read_source_metadata(out)["selection"]
    assert sel["source_episode_ids"] == kept and sel["num_frames"] == frames and sel["episodes"] == 6
    assert sel["min_return"] == threshold
    assert [d["source_id"] for d in sel["dropped_by_min_return"]] == dropped
    assert [d["return"] for d in sel["dropped_by_min_return"]] == pytest.approx([returns[k] for k in dropped])


def test_min_return_above_every_episode_is_refused_before_writing(minari_root, tmp_path, capsys):
    argv = ["minari", WALKER_ID, "--episodes", 3, "--min-return", "1e9", "--output", tmp_path / "out"]
    code, _, err = _run(argv, capsys)
    assert code == 2 and "--min-return 1e+09 drops all 3 selected episodes" in err
    _no_leftovers(tmp_path, "out")


# ---------------------------------------------------------------------------------------------
# --trim-failed: drop the approach to a fall, keep the rest (datasets_prep.episodes.trim_failures)
# ---------------------------------------------------------------------------------------------


def test_trim_failures_cuts_only_terminated_episodes_and_records_them():
    from datasets_prep.episodes import Selection, trim_failures

    sel = Selection((4, 7, 9), (10, 20, 30), episodes=3, min_return=1.0, dropped=((2, 0.5),))
    trimmed = trim_failures(sel, [False, True, False], 5)
    assert trimmed.source_ids == (4, 7, 9) and trimmed.lengths == (10, 15, 30) and trimmed.num_frames == 55
    assert trimmed.trim_failed == 5 and trimmed.trimmed == ((7, 20),)
    assert trimmed.min_return == 1.0 and trimmed.dropped == ((2, 0.5),)  # what ran before is kept
    record = trimmed.to_dict()
    assert record["trim_failed"] == 5 and record["trimmed_episodes"] == [{"source_id": 7, "length": 20}]
    assert Selection((0,), (8,)).to_dict()["trim_failed"] is None
    untouched = trim_failures(sel, [False] * 3, 5)  # no fall: nothing trimmed, K still recorded
    assert untouched.lengths == sel.lengths and untouched.trimmed == () and untouched.trim_failed == 5


@pytest.mark.parametrize(
    "terminated, steps, message",
    [
        ([True, False], 0, "--trim-failed 0: expected a number of steps >= 1"),
        ([True, False], 5, "episode 3 ended in a termination after 5 steps, and trimming would leave"),
        ([False, None], 1, "does not say whether episode(s) 8 ended in a termination or a time limit"),
        ([True], 1, "1 termination flags for 2 selected episodes"),
    ],
)
def test_trim_failures_refuses_what_it_cannot_do(terminated, steps, message):
    from datasets_prep.episodes import Selection, trim_failures
    from datasets_prep.errors import DatasetPrepError

    with pytest.raises(DatasetPrepError) as err:
        trim_failures(Selection((3, 8), (5, 9)), terminated, steps)
    assert message in str(err.value)


def test_a_cut_episode_no_longer_ends_in_its_termination():
    from datasets_prep.episodes import Episode

    def episode(terminated):
        steps = np.arange(4)
        return Episode(0, np.zeros((4, 2)), np.zeros((4, 1)), np.zeros(4), steps == 3, terminated=terminated)

    assert episode(True).head(4).terminated is True and episode(True).head(3).terminated is False
    assert episode(None).head(4).terminated is None  # unknown stays unknown


def test_trim_failed_writes_the_head_of_each_fall_and_the_rest_whole(minari_root, tmp_path, capsys):
    source = _minari_episodes(WALKER_ID)
    fell = [k for k in range(6) if source[k].terminations[-1]]
    timed_out = [k for k in range(6) if not source[k].terminations[-1]]
    assert fell and timed_out  # random-action walkers fall within the 25-step limit, or not
    steps = 3
    out = tmp_path / "walker_trim"
    code, stdout, err = _run(["minari", WALKER_ID, "--episodes", 6, "--trim-failed", steps, "--mirror",
                              "--output", out], capsys)
    assert code == 0, err
    ids = ", ".join(map(str, fell))
    assert f"trimmed {len(fell)} episode(s) that ended in a termination: source ids {ids}" in err
    ds, cols = _load(out, "local/walker_trim")
    kept = [len(source[k].actions) - (steps if k in fell else 0) for k in range(6)]
    assert ds.meta.episodes["length"] == kept + kept  # the mirrors are of the trimmed episodes
    for k in range(6):
        rows = _episode_rows(cols, k)
        state = source[k].observations[: kept[k]].astype(np.float32)
        np.testing.assert_array_equal(cols["observation.state"][rows], state)
        np.testing.assert_array_equal(cols["action"][rows], source[k].actions[: kept[k]])
    assert f"wrote {2 * sum(kept)} frames in 12 episodes" in stdout
    sel = read_source_metadata(out)["selection"]
    assert sel["trim_failed"] == steps and sel["num_frames"] == sum(kept)
    assert sel["trimmed_episodes"] == [{"source_id": k, "length": len(source[k].actions)} for k in fell]


def test_trim_failed_that_would_empty_a_fall_is_refused_before_writing(minari_root, tmp_path, capsys):
    source = _minari_episodes(WALKER_ID)
    k, n = next((k, len(ep.actions)) for k, ep in sorted(source.items()) if ep.terminations[-1])
    argv = ["minari", WALKER_ID, "--episodes", k + 1, "--trim-failed", n, "--output", tmp_path / "out"]
    code, _, err = _run(argv, capsys)
    assert code == 2 and f"episode {k} ended in a termination after {n} steps" in err
    _no_leftovers(tmp_path, "out")


def test_repeat_failures_marks_only_terminated_episodes_and_records_them():
    from datasets_prep.episodes import Selection, repeat_failures

    sel = Selection((4, 7, 9), (10, 20, 30), episodes=3)
    marked = repeat_failures(sel, [True, False, True], 10, 3)
    assert marked.lengths == sel.lengths and marked.num_frames == 60  # the originals are untouched
    assert marked.repeat_failed == (10, 3) and marked.repeated == (4, 9) and marked.repeated_frames == 60
    assert marked.to_dict()["repeat_failed"] == {"steps": 10, "copies": 3, "source_ids": [4, 9]}
    assert sel.to_dict()["repeat_failed"] is None and sel.repeated_frames == 0


@pytest.mark.parametrize(
    "terminated, steps, copies, message",
    [
        ([True, False], 0, 1, "--repeat-failed 0 1: expected K >= 1 steps and C >= 1 copies"),
        ([True, False], 2, 0, "--repeat-failed 2 0: expected K >= 1 steps and C >= 1 copies"),
        ([True, False], 6, 1, "episode 3 ended in a termination after 5 steps; expected K <= 5"),
        ([None, False], 1, 1, "--repeat-failed: the source does not say whether episode(s) 3 ended"),
    ],
)
def test_repeat_failures_refuses_what_it_cannot_do(terminated, steps, copies, message):
    from datasets_prep.episodes import Selection, repeat_failures
    from datasets_prep.errors import DatasetPrepError

    with pytest.raises(DatasetPrepError) as err:
        repeat_failures(Selection((3, 8), (5, 9)), terminated, steps, copies)
    assert message in str(err.value)


def test_an_episodes_tail_ends_where_it_does():
    from datasets_prep.episodes import Episode

    steps = np.arange(5)
    obs, act = steps[:, None] * np.ones((1, 3)), steps[:, None] * 1.0
    ep = Episode(2, obs, act, steps * 2.0, steps == 4, steps > 2, True)
    tail = ep.tail(2)
    assert tail.source_id == 2 and tail.terminated is True and len(tail) == 2
    np.testing.assert_array_equal(tail.actions[:, 0], [3.0, 4.0])
    np.testing.assert_array_equal(tail.observations[:, 0], [3.0, 4.0])
    np.testing.assert_array_equal(tail.rewards, [6.0, 8.0])
    np.testing.assert_array_equal(tail.dones, [False, True])
    np.testing.assert_array_equal(tail.successes, [True, True])


def test_repeat_failed_appends_copies_of_each_falls_tail_after_the_mirrors(minari_root, tmp_path, capsys):
    source = _minari_episodes(WALKER_ID)
    fell = [k for k in range(6) if source[k].terminations[-1]]
    assert fell
    steps, copies = 3, 2
    out = tmp_path / "walker_repeat"
    argv = ["--episodes", 6, "--repeat-failed", steps, copies, "--mirror", "--output", out]
    code, stdout, err = _run(["minari", WALKER_ID, *argv], capsys)
    assert code == 0, err
    ids = ", ".join(map(str, fell))
    assert f"appended {copies} copies of the last {steps} steps of {len(fell)} episode(s)" in err
    assert f"source ids {ids}" in err
    ds, cols = _load(out, "local/walker_repeat")
    whole = [len(source[k].actions) for k in range(6)]
    assert ds.meta.episodes["length"] == whole + whole + [steps] * (copies * len(fell))
    index = 12
    for k in fell:  # after the 6 originals and their 6 mirrors: each fall's tail, `copies` times
        for _ in range(copies):
            rows = _episode_rows(cols, index)
            state = source[k].observations[-1 - steps : -1].astype(np.float32)  # the last obs is no frame
            np.testing.assert_array_equal(cols["observation.state"][rows], state)
            np.testing.assert_array_equal(cols["action"][rows], source[k].actions[-steps:])
            index += 1
    total = 2 * sum(whole) + steps * copies * len(fell)
    assert f"wrote {total} frames in {12 + copies * len(fell)} episodes" in stdout
    sel = read_source_metadata(out)["selection"]
    assert sel["repeat_failed"] == {"steps": steps, "copies": copies, "source_ids": fell}
    assert sel["num_frames"] == sum(whole)
    both = ["--repeat-failed", 1, 1, "--trim-failed", 1, "--output", tmp_path / "x"]
    code, _, err = _run(["minari", WALKER_ID, "--episodes", 6, *both], capsys)
    assert code == 2 and "give either --trim-failed or --repeat-failed, not both" in err
    _no_leftovers(tmp_path, "x")


def test_corrective_appends_labelled_copies_last_and_records_them(minari_root, tmp_path, capsys):
    from datasets_prep.corrective import Simulator

    source = _minari_episodes(WALKER_ID)
    lengths = [len(source[k].actions) for k in range(3)]
    out = tmp_path / "walker_corrective"
    argv = ["--episodes", 3, "--corrective", 2, 0.05, "--corrective-horizon", 2, "--mirror", "--output", out]
    code, stdout, err = _run(["minari", WALKER_ID, *argv], capsys)
    assert code == 0, err
    record = read_source_metadata(out)["corrective"]
    assert {k: record[k] for k in ("copies", "noise", "horizon", "seed")} == {
        "copies": 2, "noise": 0.05, "horizon": 2, "seed": 0
    }
    assert record["steps"] == sum(n - 2 for n in lengths) and record["labels"] == 2 * record["recovered"]
    assert record["num_episodes"] == 6 and record["episodes"] == "episodes 6..11"
    assert f"--corrective 2 0.05: {record['labels']} labels in 6 episode(s)" in err
    ds, cols = _load(out, "local/walker_corrective")
    assert ds.meta.episodes["length"][:6] == lengths + lengths  # the originals and mirrors keep 0..5
    sim = Simulator("Walker2d-v5")
    for index in range(6, 12):  # copy 0 of episodes 0-2, then copy 1: perturbed states, bounded labels
        k = (index - 6) % 3
        rows = _episode_rows(cols, index)
        state = cols["observation.state"][rows]
        assert len(rows) <= lengths[k] - 2
        assert not np.allclose(state, source[k].observations[: len(rows)])
        assert np.abs(cols["action"][rows]).max() <= 1.0
        if len(rows) == lengths[k] - 2:  # every step recovered: the copy's steps are the episode's
            np.testing.assert_allclose(state, source[k].observations[: len(rows)], atol=2.0)
        assert np.allclose(sim.observe(*sim.split(state[0])), state[0], atol=1e-6)
    assert f"wrote {2 * sum(lengths) + record['labels']} frames in 12 episodes" in stdout
    bad = ["--corrective", 2, 0.05, "--env", "AdroitHandPen-v1", "--output", tmp_path / "pen"]
    code, _, err = _run(["minari", PEN_ID, "--episodes", 1, *bad], capsys)
    assert code == 2 and "is not known to hold its full simulator state" in err
    _no_leftovers(tmp_path, "pen")
    code, _, err = _run(["minari", WALKER_ID, "--corrective", 2, "x", "--output", tmp_path / "x"], capsys)
    assert code == 2 and "--corrective 2 x; expected an integer count and a number" in err
    code, _, err = _run(["minari", WALKER_ID, "--corrective-horizon", 3, "--output", tmp_path / "x"], capsys)
    assert code == 2 and "--corrective-horizon and --corrective-seed only make sense with --corrective" in err
    _no_leftovers(tmp_path, "x")


def test_d4rl_termination_flags_come_from_terminals_not_timeouts(tmp_path, capsys):
    from datasets_prep.sources.d4rl_source import D4RLSource

    n = 30
    obs, act, rew = _flat_walker_arrays(n)
    term, timeouts = np.zeros(n, bool), np.zeros(n, bool)
    term[9], timeouts[19], term[24] = True, True, True  # episodes [0,10) [10,20) [20,25) + unfinished [25,30)
    path = _write_flat_hdf5(tmp_path / "walker2d-expert-v2.hdf5", obs, act, rew, term, timeouts)
    assert [ep.terminated for ep in D4RLSource(path).read(range(4))] == [True, False, True, False]
    out = tmp_path / "trim"
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--trim-failed", 2, "--output", out], capsys)
    assert code == 0, err
    assert _load(out, "local/trim")[0].meta.episodes["length"] == [8, 10, 3, 5]
    # a pickle that stores only `dones` cannot tell a fall from a time limit: trimming it is refused
    episodes = [{"observations": obs[:6], "actions": act[:6], "rewards": rew[:6], "dones": np.arange(6) == 5}]
    pkl = tmp_path / "walker2d-expert-v2.pkl"
    pkl.write_bytes(pickle.dumps(episodes))
    assert [ep.terminated for ep in D4RLSource(pkl).read([0])] == [None]
    argv = ["d4rl", pkl, "--env", "Walker2d-v5", "--trim-failed", 2, "--output", tmp_path / "p"]
    code, _, err = _run(argv, capsys)
    assert code == 2 and "does not say whether episode(s) 0 ended in a termination or a time limit" in err
    _no_leftovers(tmp_path, "p")


def test_minari_pen_success_and_fps_from_the_adroit_env(minari_root, tmp_path, capsys):
    out = tmp_path / "pen"
    code, _, err = _run(["minari", PEN_ID, "--output", out, "--task", "pen"], capsys)
    assert code == 0, err
    source = _minari_episodes(PEN_ID)
    ds, cols = _load(out, "local/pen")
    assert ds.fps == 100  # AdroitHandPen-v1: dt = 0.01 s
    assert ds.meta.features["next.success"]["dtype"] == "bool"
    assert ds.meta.tasks.index.tolist() == ["pen"]
    for k, ep in source.items():
        rows = _episode_rows(cols, k)
        # Minari infos hold T+1 entries (reset first): step t's success is infos[t + 1]
        np.testing.assert_array_equal(cols["next.success"][rows], np.asarray(ep.infos["success"][1:], bool))
        np.testing.assert_array_equal(
            cols["observation.state"][rows], ep.observations[:-1].astype(np.float32)
        )
    assert read_source_metadata(out)["env"]["env_id"] == "AdroitHandPen-v1"


def test_minari_env_override_is_checked_and_recorded(minari_root, tmp_path, capsys):
    """Pen data recorded in the dense env, declared for the sparse env the paper evaluates in."""
    out = tmp_path / "pen_sparse"
    code, _, err = _run(
        ["minari", PEN_ID, "--env", "AdroitHandPenSparse-v1", "--episodes", 1, "--output", out], capsys
    )
    assert code == 0, err
    assert "recorded in AdroitHandPen-v1; checking and recording them as AdroitHandPenSparse-v1" in err
    env = read_source_metadata(out)["env"]
    assert env["env_id"] == "AdroitHandPenSparse-v1" and env["source_env_id"] == "AdroitHandPen-v1"


@pytest.mark.slow
def test_console_script_output_trains_with_lerobot_train(minari_root, tmp_path):
    """The installed `djfm-prep` entry point, then `lerobot-train --policy.type=djfm` on its output."""
    out = tmp_path / "walker8"
    proc = run_cli(
        [
            "djfm-prep",
            "minari",
            WALKER_ID,
            "--episodes",
            "8",
            "--output",
            str(out),
            "--repo-id",
            "local/walker8",
        ],
        tmp_path,
    )
    assert "djfm-prep" in proc.stderr and "frame" in proc.stderr  # the progress bar
    train = tmp_path / "train"
    run_cli(
        [
            "lerobot-train",
            "--policy.type=djfm",
            "--dataset.repo_id=local/walker8",
            f"--dataset.root={out}",
            "--steps=4",
            "--batch_size=8",
            "--num_workers=0",
            "--log_freq=2",
            "--save_freq=4",
            f"--output_dir={train}",
            "--policy.device=cpu",
        ],
        tmp_path,
    )
    assert (train / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()


# ---------------------------------------------------------------------------------------------
# D4RL
# ---------------------------------------------------------------------------------------------


def test_d4rl_hdf5_is_split_at_terminals_and_timeouts(tmp_path, capsys):
    n = 30
    obs, act, rew = _flat_walker_arrays(n)
    term, timeouts = np.zeros(n, bool), np.zeros(n, bool)
    term[9], timeouts[19], term[24] = True, True, True  # episodes [0,10) [10,20) [20,25) + unfinished [25,30)
    success = np.arange(n) % 3 == 0
    path = _write_flat_hdf5(tmp_path / "walker2d-expert-v2.hdf5", obs, act, rew, term, timeouts, success)
    out = tmp_path / "d4rl"
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--output", out], capsys)
    assert code == 0, err
    ds, cols = _load(out, "local/d4rl")
    assert ds.meta.episodes["length"] == [10, 10, 5, 5]
    np.testing.assert_array_equal(cols["observation.state"], obs)
    np.testing.assert_array_equal(cols["action"], act)
    np.testing.assert_array_equal(cols["next.reward"], rew)
    np.testing.assert_array_equal(cols["next.done"], term | timeouts)
    np.testing.assert_array_equal(cols["next.success"], success)
    np.testing.assert_array_equal(cols["episode_index"], np.repeat([0, 1, 2, 3], [10, 10, 5, 5]))
    meta = read_source_metadata(out)
    assert meta["source"]["kind"] == "d4rl" and meta["source"]["format"] == "hdf5"
    assert meta["source"]["file_name"] == path.name and len(meta["source"]["sha256"]) == 64
    assert meta["env"]["env_id"] == "Walker2d-v5" and meta["env"]["source_env_id"] is None  # from --env


def test_d4rl_pkl_episodes_in_file_order(tmp_path, capsys):
    lengths = [6, 4, 8]
    episodes = []
    for i, n in enumerate(lengths):
        obs, act, rew = _flat_walker_arrays(n, seed=i)
        term = np.zeros(n, bool)
        term[-1] = i == 1  # episode 1 terminated; 0 and 2 timed out (the flag is not stored)
        episodes.append(
            {
                "observations": obs.astype(np.float64),
                "next_observations": obs,
                "actions": act,
                "rewards": rew,
                "terminals": term,
            }
        )
    path = tmp_path / "walker2d-expert-v2.pkl"
    path.write_bytes(pickle.dumps(episodes))
    out = tmp_path / "pkl"
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--episodes", 2, "--output", out], capsys)
    assert code == 0, err
    ds, cols = _load(out, "local/pkl")
    assert ds.meta.episodes["length"] == lengths[:2]
    for k in range(2):
        rows = _episode_rows(cols, k)
        np.testing.assert_array_equal(
            cols["observation.state"][rows], episodes[k]["observations"].astype(np.float32)
        )
        np.testing.assert_array_equal(cols["action"][rows], episodes[k]["actions"])
        # each pickled episode is complete: it ends done, whether by terminal or timeout
        np.testing.assert_array_equal(cols["next.done"][rows], np.arange(lengths[k]) == lengths[k] - 1)
    assert read_source_metadata(out)["source"]["format"] == "pkl"


def test_fast_episode_path_writes_exactly_what_add_frame_writes(minari_root, tmp_path):
    """The default writer (whole episodes, no per-frame image embedding) equals LeRobot's add_frame path."""
    from datasets_prep.sources.minari_source import MinariSource
    from datasets_prep.writer import convert

    a, b = tmp_path / "episodes", tmp_path / "frames"
    for root, method in ((a, "episodes"), (b, "frames")):
        convert(MinariSource(PEN_ID), root, repo_id="local/same", method=method, progress=False)
    files_a = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files_a == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for rel in files_a:
        if rel.suffix == ".parquet":
            ta, tb = pq.read_table(a / rel), pq.read_table(b / rel)
            assert ta.schema == tb.schema, rel
            assert ta.equals(tb), rel
        elif rel.name == "djfm_source.json":
            ma, mb = (json.loads((r / rel).read_text()) for r in (a, b))
            assert (ma.pop("write_method"), mb.pop("write_method")) == ("episodes", "frames")
            ma.pop("created_utc"), mb.pop("created_utc")
            assert ma == mb
        else:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


# ---------------------------------------------------------------------------------------------
# Bad input: a clear message, exit code 2, and nothing left behind
# ---------------------------------------------------------------------------------------------


def test_nan_in_a_late_episode_names_episode_and_step_and_leaves_nothing(minari_root, tmp_path, capsys):
    """Episodes 0-2 are already written when episode 3 fails: the staging folder must go too."""
    out = tmp_path / "nan"
    code, stdout, err = _run(["minari", NAN_ID, "--output", out], capsys)
    assert code == 2
    assert err.splitlines()[-1].split("\r")[-1].startswith("error: ") and "Traceback" not in err
    assert f"episode {NAN_EPISODE}, step {NAN_STEP}, index 2: observation is nan" in err
    assert "expected finite" in err
    _no_leftovers(tmp_path, "nan")


def test_inf_action_in_d4rl_file_is_rejected(tmp_path, capsys):
    obs, act, rew = _flat_walker_arrays(20)
    act[13, 4] = np.inf
    term = np.zeros(20, bool)
    term[9] = True
    path = _write_flat_hdf5(tmp_path / "bad.hdf5", obs, act, rew, term)
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--output", tmp_path / "out"], capsys)
    assert code == 2 and "episode 1, step 3, index 4: action is inf" in err
    _no_leftovers(tmp_path, "out")


def test_float64_value_beyond_float32_range_is_rejected(tmp_path, capsys):
    """Finite in the source but inf once stored as float32: caught after the cast."""
    obs, act, rew = _flat_walker_arrays(5)
    obs = obs.astype(np.float64)
    obs[2, 0] = 1e300
    path = _write_flat_hdf5(tmp_path / "big.hdf5", obs, act, rew, np.zeros(5, bool))
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--output", tmp_path / "out"], capsys)
    assert code == 2 and "episode 0, step 2, index 0: observation is inf" in err
    _no_leftovers(tmp_path, "out")


@pytest.mark.parametrize(
    ("obs_dim", "act_dim", "what", "shape"),
    [(11, 6, "observations", "(5, 11)"), (17, 3, "actions", "(5, 3)")],
)
def test_dims_that_do_not_match_the_env_are_rejected(tmp_path, capsys, obs_dim, act_dim, what, shape):
    obs, act, rew = _flat_walker_arrays(5, obs_dim=obs_dim, act_dim=act_dim)
    path = _write_flat_hdf5(tmp_path / "hopper.hdf5", obs, act, rew, np.zeros(5, bool))
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--output", tmp_path / "out"], capsys)
    assert code == 2
    assert f"episode 0: {what} have shape {shape}, but env Walker2d-v5 expects (steps, " in err
    assert ("17)" if what == "observations" else "6)") in err
    _no_leftovers(tmp_path, "out")


@pytest.mark.parametrize("selection", [["--episodes", "0"], ["--max-frames", "0"]])
def test_empty_selection_is_rejected(minari_root, tmp_path, capsys, selection):
    code, _, err = _run(["minari", WALKER_ID, *selection, "--output", tmp_path / "out"], capsys)
    assert code == 2 and "empty selection" in err and selection[0] in err
    _no_leftovers(tmp_path, "out")


def test_empty_d4rl_file_and_too_many_episodes_are_rejected(tmp_path, capsys):
    obs, act, rew = _flat_walker_arrays(0)
    path = _write_flat_hdf5(tmp_path / "empty.hdf5", obs, act, rew, np.zeros(0, bool))
    code, _, err = _run(["d4rl", path, "--env", "Walker2d-v5", "--output", tmp_path / "out"], capsys)
    assert code == 2 and "empty selection" in err and "0 frames" in err
    obs, act, rew = _flat_walker_arrays(4)
    path = _write_flat_hdf5(tmp_path / "one.hdf5", obs, act, rew, np.zeros(4, bool))
    code, _, err = _run(
        ["d4rl", path, "--env", "Walker2d-v5", "--episodes", 3, "--output", tmp_path / "out"], capsys
    )
    assert code == 2 and "--episodes 3: the source has only 1 episodes" in err
    _no_leftovers(tmp_path, "out")


def test_unknown_minari_dataset_id_is_rejected(minari_root, tmp_path, capsys):
    code, _, err = _run(["minari", "mujoco/nothing/expert-v9", "--output", tmp_path / "out"], capsys)
    assert code == 2
    assert "unknown Minari dataset id 'mujoco/nothing/expert-v9'" in err
    assert str(minari_root) in err and WALKER_ID in err  # where it looked, and what is there
    assert "minari download" in err
    _no_leftovers(tmp_path, "out")


def test_unknown_env_id_is_rejected(tmp_path, capsys):
    obs, act, rew = _flat_walker_arrays(4)
    path = _write_flat_hdf5(tmp_path / "x.hdf5", obs, act, rew, np.zeros(4, bool))
    code, _, err = _run(["d4rl", path, "--env", "walker2d-expert-v2", "--output", tmp_path / "out"], capsys)
    assert code == 2 and "unknown env id 'walker2d-expert-v2'" in err
    _no_leftovers(tmp_path, "out")


def test_existing_output_is_refused_unless_overwrite(minari_root, tmp_path, capsys):
    out = tmp_path / "existing"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, _, err = _run(["minari", PEN_ID, "--output", out], capsys)
    assert code == 2 and f"output {out} already exists; pass --overwrite" in err
    assert [p.name for p in out.iterdir()] == ["notes.txt"]  # untouched
    # --overwrite never deletes a folder that is not a dataset ...
    code, _, err = _run(["minari", PEN_ID, "--output", out, "--overwrite"], capsys)
    assert code == 2 and "is not a LeRobot dataset" in err and (out / "notes.txt").is_file()
    # ... but replaces a dataset, and only once the new one is complete
    ds_dir = tmp_path / "ds"
    assert _run(["minari", PEN_ID, "--episodes", 1, "--output", ds_dir], capsys)[0] == 0
    assert _run(["minari", PEN_ID, "--episodes", 1, "--output", ds_dir], capsys)[0] == 2
    code, _, err = _run(["minari", PEN_ID, "--episodes", 2, "--output", ds_dir, "--overwrite"], capsys)
    assert code == 0, err
    assert read_source_metadata(ds_dir)["selection"]["num_episodes"] == 2
    assert [p.name for p in tmp_path.iterdir() if "djfm-prep" in p.name] == []


def test_ctrl_c_mid_conversion_leaves_nothing(tmp_path):
    """A real SIGINT to the console script while it writes: exit 130, no output, no staging folder."""
    n = 150_000  # ~10 s of writing here: long enough to interrupt mid-way
    obs, act, rew = _flat_walker_arrays(n)
    term = np.zeros(n, bool)
    term[999::1000] = True
    path = _write_flat_hdf5(tmp_path / "big.hdf5", obs, act, rew, term)
    work = tmp_path / "work"
    work.mkdir()
    exe = Path(sys.executable).parent / "djfm-prep"
    proc = subprocess.Popen(
        [str(exe), "d4rl", str(path), "--env", "Walker2d-v5", "--output", str(work / "out")],
        env=cli_env(tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A shell without job control starts background jobs with SIGINT ignored, and Python keeps an
        # inherited SIG_IGN (no KeyboardInterrupt): give the child the terminal's default, as a user's has.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 60
    staging = []
    while time.monotonic() < deadline and proc.poll() is None:
        staging = [p for p in work.iterdir() if "djfm-prep" in p.name]
        if staging:  # the writer has started; LeRobot creates data/ only when it flushes, near the end
            time.sleep(1.0)  # well inside the ~10 s of writing, on a quiet or a loaded machine
            break
        time.sleep(0.02)
    assert staging, "conversion never started writing"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "error: interrupted" in err
    _no_leftovers(work, "out")


def test_push_to_hub_uses_lerobots_push(minari_root, tmp_path, capsys, monkeypatch):
    """The Hub is not reachable from tests: its client methods are intercepted and must see the dataset."""
    import huggingface_hub

    calls = []

    def record(name):
        def method(self, *args, **kwargs):
            calls.append((name, kwargs))

        return method

    for name in (
        "create_repo",
        "upload_folder",
        "upload_large_folder",
        "create_tag",
        "delete_tag",
        "create_branch",
    ):
        monkeypatch.setattr(huggingface_hub.HfApi, name, record(name))
    monkeypatch.setattr(
        huggingface_hub.RepoCard,
        "push_to_hub",
        lambda self, repo_id, **kw: calls.append(("card", {"repo_id": repo_id, "text": str(self)})),
    )
    out = tmp_path / "pushed"
    code, stdout, err = _run(
        ["minari", PEN_ID, "--output", out, "--repo-id", "me/pen", "--push-to-hub", "--license", "mit"],
        capsys,
    )
    assert code == 0, err
    names = [c[0] for c in calls]
    assert names[:2] == ["create_repo", "upload_folder"] and "card" in names
    upload = dict(calls)["upload_folder"]
    assert upload["repo_id"] == "me/pen" and Path(upload["folder_path"]) == out
    assert upload["repo_type"] == "dataset"
    assert "license: mit" in dict(calls)["card"]["text"]
    assert "pushed me/pen" in stdout


def test_push_failure_keeps_the_dataset_and_exits_nonzero(minari_root, tmp_path, capsys, monkeypatch):
    import huggingface_hub

    def offline(self, *args, **kwargs):
        raise ConnectionError("no network")

    monkeypatch.setattr(huggingface_hub.HfApi, "create_repo", offline)
    out = tmp_path / "kept"
    code, _, err = _run(["minari", PEN_ID, "--output", out, "--push-to-hub"], capsys)
    assert code == 1 and "push to the Hub failed" in err and "dataset kept" in err
    assert (out / "meta" / "info.json").is_file()


def test_selection_flags_are_exclusive(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["minari", WALKER_ID, "--episodes", "2", "--max-frames", "10", "--output", "x"])
    assert exc.value.code == 2 and "not allowed with argument" in capsys.readouterr().err


def test_d4rl_needs_env(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["d4rl", "x.hdf5", "--output", "x"])
    assert exc.value.code == 2 and "--env" in capsys.readouterr().err


def _flow_checkpoint(folder: Path, state_dim: int, action_dim: int, action_std: float = 0.5, **config) -> Path:
    """An untrained djfm checkpoint of these shapes; a tiny action std keeps its actions at the mean, 0."""
    from helpers import tiny_flow_checkpoint

    return tiny_flow_checkpoint(folder, state_dim, action_dim, action_mean=0.0, action_std=action_std, **config)


def test_rollouts_append_the_policys_successful_episodes_last_and_record_them(minari_root, tmp_path, capsys):
    from lerobot_djfm.envs.wrappers import make_state_env

    # near-zero actions reach the pen goal from some reset states (seeds 1 and 8 of 0..9 with zero actions)
    policy = _flow_checkpoint(tmp_path / "pen_policy", 45, 24, action_std=1e-4)
    out = tmp_path / "pen_rollouts"
    argv = ["--episodes", 2, "--rollouts", policy, 10, "--rollouts-seed", 0, "--output", out]
    code, stdout, err = _run(["minari", PEN_ID, *argv], capsys)
    assert code == 0, err
    record = read_source_metadata(out)["rollouts"]
    kept = record["kept_seeds"]
    assert 1 <= len(kept) < 10 and kept == sorted(kept) and set(kept) <= set(range(10))
    assert record["succeeded"] == record["num_episodes"] == len(kept)
    assert (record["rollouts"], record["seed"], record["env_id"]) == (10, 0, "AdroitHandPen-v1")
    assert (record["solver"], record["num_inference_steps"], record["noise_scale"]) == ("dense_jump", 4, 1.0)
    assert record["episodes"] == f"episodes 2..{1 + len(kept)}" and record["policy"] == str(policy.absolute())
    assert f"--rollouts: {len(kept)} of 10 episodes succeeded (dense_jump, N = 4, noise_scale 1)" in err
    ds, cols = _load(out, "local/pen_rollouts")
    assert ds.meta.episodes["length"][:2] == [15, 15]  # the source's episodes keep indices 0-1
    assert record["kept_frames"] == sum(ds.meta.episodes["length"][2:]) == 200 * len(kept)
    for index, seed in enumerate(kept, start=2):  # each is a real episode of the env: replayed, it repeats
        rows = _episode_rows(cols, index)
        assert cols["next.success"][rows].any() and cols["next.done"][rows][-1] and not cols["next.done"][rows][:-1].any()
        env = make_state_env("AdroitHandPen-v1", "adroit", render=False)
        obs = env.reset(seed=seed)[0]["agent_pos"]
        for row in rows:
            np.testing.assert_allclose(cols["observation.state"][row], obs, atol=1e-6)
            obs, reward, *_ = env.step(cols["action"][row])
            obs = obs["agent_pos"]
            assert float(cols["next.reward"][row]) == pytest.approx(reward, rel=1e-5)
        env.close()
    assert f"wrote {30 + 200 * len(kept)} frames in {2 + len(kept)} episodes" in stdout


def _tanh_expert(obs: np.ndarray) -> np.ndarray:
    """A stand-in for an expert actor (a known function of the state): DAgger's labels are its actions."""
    return np.tanh(3.0 * obs[:, :6])


def test_rollouts_relabel_keeps_every_episode_with_the_experts_actions_at_the_policys_states(minari_root, tmp_path):
    """One round of DAgger: the env steps the policy's actions, the data record the relabelling actor's."""
    import torch

    from datasets_prep.rollouts import Rollouts, load_policy
    from datasets_prep.sources.minari_source import MinariSource
    from datasets_prep.writer import convert
    from lerobot_djfm.envs.wrappers import make_state_env

    policy = _flow_checkpoint(tmp_path / "walker_policy", 17, 6, noise_scale=0.0)  # deterministic: replayable
    out = tmp_path / "dagger"
    config = Rollouts(policy, 3, seed=0, relabel=_tanh_expert, relabel_name="tanh(3 x obs[:6])")
    convert(MinariSource(WALKER_ID), out, episodes=1, rollouts=config, progress=False)
    record = read_source_metadata(out)["rollouts"]
    # the untrained policy falls every time; a filter would keep nothing, DAgger keeps all three
    assert (record["succeeded"], record["num_episodes"], record["kept_seeds"]) == (0, 3, [0, 1, 2])
    assert record["relabelled_by"] == "tanh(3 x obs[:6])" and record["episodes"] == "episodes 1..3"
    ds, cols = _load(out, "local/dagger")
    rows = np.flatnonzero(cols["episode_index"] >= 1)
    assert record["kept_frames"] == len(rows) == sum(ds.meta.episodes["length"][1:])
    labels = _tanh_expert(cols["observation.state"][rows].astype(np.float64))
    np.testing.assert_allclose(cols["action"][rows], labels, atol=1e-6)  # the expert's action at each state

    actor = load_policy(policy, (17,), (6,))

    def act(obs):
        with torch.no_grad():
            batch = actor.preprocessor({"observation.state": torch.as_tensor(obs[None], dtype=torch.float32)})
            return np.clip(actor.postprocessor(actor.predict_action_chunk(batch)[:, 0]).numpy()[0], -1.0, 1.0)

    gaps = []
    for index, seed in enumerate(record["kept_seeds"], start=1):  # the states are the policy's, not the labels'
        episode = _episode_rows(cols, index)
        env = make_state_env("Walker2d-v5", "mujoco", render=False)
        obs = env.reset(seed=seed)[0]["agent_pos"]
        for row in episode:
            np.testing.assert_allclose(cols["observation.state"][row], obs, atol=1e-4)
            action = act(obs)
            gaps.append(np.linalg.norm(cols["action"][row] - action))
            obs, _, terminated, *_ = env.step(action)
            obs = obs["agent_pos"]
        assert terminated and cols["next.done"][episode][-1]
        env.close()
    # how far the labels are from what the policy did, over every kept step (all of them failed)
    assert record["label_gap_mean"] == pytest.approx(float(np.mean(gaps)), abs=1e-4) == record["label_gap_mean_failed"]
    assert record["label_gap_mean"] > 0.1
    # DAgger's rounds: several policies' rollouts in order, each with its own record and episode range
    two = tmp_path / "dagger2"
    second = Rollouts(policy, 2, seed=3, relabel=_tanh_expert, relabel_name="round 2")
    convert(MinariSource(WALKER_ID), two, episodes=1, rollouts=[config, second], progress=False)
    records = read_source_metadata(two)["rollouts"]
    assert [(r["episodes"], r["kept_seeds"]) for r in records] == [("episodes 1..3", [0, 1, 2]), ("episodes 4..5", [3, 4])]
    _, cols2 = _load(two, "local/dagger2")
    np.testing.assert_array_equal(cols2["action"][rows], cols["action"][rows])  # round 1 as it was alone
    assert len(cols2["action"]) == len(cols["action"]) + records[1]["kept_frames"]


def test_rollouts_relabel_refuses_a_bad_actor_and_leaves_nothing_behind(minari_root, tmp_path):
    from datasets_prep.errors import DatasetPrepError
    from datasets_prep.rollouts import Rollouts
    from datasets_prep.sources.minari_source import MinariSource
    from datasets_prep.writer import convert

    policy = _flow_checkpoint(tmp_path / "walker_policy", 17, 6)
    for relabel, message in (
        (lambda obs: obs[:, :5], ("rollouts relabel returned (2, 5) actions (finite: True) for 2 states; expected "
                                  "finite (2, 6) actions")),
        (lambda obs: np.full((len(obs), 6), np.nan), "returned (2, 6) actions (finite: False)"),
    ):
        with pytest.raises(DatasetPrepError, match=re.escape(message)):
            convert(MinariSource(WALKER_ID), tmp_path / "x", episodes=1, progress=False,
                    rollouts=Rollouts(policy, 2, relabel=relabel, relabel_name="bad"))
        _no_leftovers(tmp_path, "x")
    with pytest.raises(DatasetPrepError, match="relabel given without relabel_name"):
        Rollouts(policy, 2, relabel=_tanh_expert)


def test_relabelled_source_keeps_the_recorded_states_and_puts_the_actors_action_at_each(minari_root, tmp_path):
    """The expert's own episodes relabelled (the recording's noise out): states, rewards and episodes as recorded."""
    from datasets_prep.errors import DatasetPrepError
    from datasets_prep.relabel import RelabelledSource
    from datasets_prep.sources.minari_source import MinariSource
    from datasets_prep.writer import convert

    source = MinariSource(WALKER_ID)
    space = source.action_space
    convert(source, tmp_path / "plain", episodes=2, progress=False)
    convert(RelabelledSource(source, _tanh_expert, "tanh", space.low, space.high), tmp_path / "relabelled",
            episodes=2, progress=False)
    _, plain = _load(tmp_path / "plain", "local/plain")
    _, relabelled = _load(tmp_path / "relabelled", "local/relabelled")
    for key in ("observation.state", "next.reward", "next.done", "episode_index"):
        np.testing.assert_array_equal(relabelled[key], plain[key])
    labels = np.clip(_tanh_expert(plain["observation.state"].astype(np.float64)), space.low, space.high)
    np.testing.assert_allclose(relabelled["action"], labels, atol=1e-6)
    assert np.abs(relabelled["action"] - plain["action"]).max() > 0.1  # the recorded actions are gone
    assert read_source_metadata(tmp_path / "relabelled")["source"]["relabelled_by"] == "tanh"

    bad = RelabelledSource(source, lambda obs: obs[:, :5], "bad", space.low, space.high)
    with pytest.raises(DatasetPrepError, match=re.escape("relabel of episode 0 returned (")):
        convert(bad, tmp_path / "x", episodes=1, progress=False)
    _no_leftovers(tmp_path, "x")
    with pytest.raises(DatasetPrepError, match="needs a name"):
        RelabelledSource(source, _tanh_expert, "", space.low, space.high)


def test_rollouts_refuse_bad_input_and_leave_nothing_behind(minari_root, tmp_path, capsys):
    walker = _flow_checkpoint(tmp_path / "walker_policy", 17, 6)
    out = tmp_path / "x"

    def refused(source, extra, message):
        code, _, err = _run(["minari", source, "--episodes", 1, *extra, "--output", out], capsys)
        assert code == 2 and message in err, err
        _no_leftovers(tmp_path, "x")

    # an untrained Walker2d policy falls in both episodes: nothing to append is an error, not a silent no-op
    refused(WALKER_ID, ["--rollouts", walker, 2], "none of its 2 episodes in Walker2d-v5 succeeded")
    refused(PEN_ID, ["--rollouts", walker, 2], "reads (17,) states and writes (6,) actions; the env has (45,) "
            "observations and (24,) actions")
    chunked = _flow_checkpoint(tmp_path / "chunked", 17, 6, chunk_size=2)
    refused(WALKER_ID, ["--rollouts", chunked, 2], "has chunk_size 2 and warm_start_t 0.0; expected a policy that "
            "acts from the current state alone")
    refused(WALKER_ID, ["--rollouts", tmp_path / "nowhere", 2], "no config.json there; expected a djfm "
            "pretrained_model folder")
    refused(WALKER_ID, ["--rollouts", walker, "x"], "expected a checkpoint folder and an integer count")
    refused(WALKER_ID, ["--rollouts", walker, 0], "--rollouts episodes 0; expected an integer >= 1")
    refused(WALKER_ID, ["--rollouts-seed", 3], "--rollouts-seed only makes sense with --rollouts")
