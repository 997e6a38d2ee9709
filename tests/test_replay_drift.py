"""benchmarks/replay_drift.py: a dataset recorded here replays exactly in the simulator that recorded it,
and drifts from the first step when the dynamics differ (here: the actions nudged by 1e-3)."""

import json

import gymnasium as gym
import numpy as np
import pytest
from helpers import load_benchmark

replay_drift = load_benchmark("replay_drift")
DATASET = "test/walker2d/replay-v0"


class _Nudged(gym.ActionWrapper):
    def action(self, action):
        return action + np.float32(1e-3)


@pytest.fixture(scope="module")
def minari_root(tmp_path_factory):
    import minari

    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        collector = minari.DataCollector(gym.make("Walker2d-v5", max_episode_steps=30))
        collector.action_space.seed(0)
        for seed in range(3):  # episode k from reset seed k, as the recorder does
            collector.reset(seed=seed)
            done = False
            while not done:
                _, _, term, trunc, _ = collector.step(collector.action_space.sample())
                done = term or trunc
        collector.create_dataset(DATASET, author="djfm tests", description="random actions")
        collector.close()
    return root


def test_the_recording_simulator_replays_every_episode_exactly(minari_root, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(minari_root))
    result = replay_drift.replay(DATASET, "Walker2d-v5", 3)
    assert result["exact_episodes"] == 3 and result["median_max_drift"] == 0.0 and result["max_reset_gap"] == 0.0
    assert [r["seed"] for r in result["episodes"]] == [0, 1, 2]
    assert all(r["first_step_above_1e-6"] is None for r in result["episodes"])
    out = tmp_path / "out"
    assert replay_drift.main(["--dataset", DATASET, "--env", "Walker2d-v5", "--episodes", "2", "--out", str(out)]) == 0
    saved = json.loads((out / "results.json").read_text())
    assert saved["results"][0]["exact_episodes"] == 2 and "| 2/2 |" in (out / "table.md").read_text()
    assert replay_drift.main(["--dataset", DATASET, "--env", "Walker2d-v5", "--episodes", "2"]) == 0  # no --out: prints
    with pytest.raises(SystemExit):
        replay_drift.main(["--dataset", DATASET, "--env", "Walker2d-v5", "--out", str(out)])  # exists: refused
    assert "exists; choose a new folder" in capsys.readouterr().err


def test_other_dynamics_drift_from_the_first_step(minari_root, monkeypatch):
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(minari_root))
    episode = next(minari.load_dataset(DATASET).iterate_episodes(episode_indices=[0]))
    row = replay_drift.replay_episode(_Nudged(gym.make("Walker2d-v5")), episode.observations, episode.actions, 0)
    assert row["reset_gap"] == 0.0 and row["max_drift"] > 1e-4 and row["first_step_above_1e-6"] == 1
    with pytest.raises(ValueError, match="--episodes 4: test/walker2d/replay-v0 has only 3 episodes"):
        replay_drift.replay(DATASET, "Walker2d-v5", 4)


def test_an_install_root_holding_something_else_is_refused(tmp_path):
    (tmp_path / "4.0.1").mkdir()  # e.g. another tool's output of that name
    with pytest.raises(FileExistsError, match=r"4\.0\.1 exists but holds no MuJoCo 4\.0\.1 install"):
        replay_drift.install("4.0.1", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["4.0.1"]  # nothing half-installed beside it
