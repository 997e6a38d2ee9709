"""benchmarks/corrective_labels.py: the windows it labels and its scores, on a Walker2d-v5 rollout made here."""

import json

import numpy as np
import pytest
from helpers import load_benchmark

from datasets_prep.corrective import Simulator


@pytest.fixture(scope="module")
def cl():
    return load_benchmark("corrective_labels")


class _Episode:
    """What the benchmark reads of a Minari episode: observations (T + 1) and actions (T)."""

    def __init__(self, observations, actions):
        self.observations, self.actions = observations, actions


def _rollout(sim, steps: int, seed: int = 0) -> _Episode:
    import gymnasium as gym

    env = gym.make("Walker2d-v5")
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-0.3, 0.3, size=(steps, 6))
    observations = [obs] + [env.step(a)[0] for a in actions]
    return _Episode(np.array(observations), actions)


def test_windows_start_every_k_steps_with_their_target_ahead(cl):
    ep = _Episode(np.arange(11 * 2, dtype=float).reshape(11, 2), np.arange(10 * 3, dtype=float).reshape(10, 3))
    obs, act = cl.windows([ep, ep], horizon=3, every=4)
    assert obs.shape == (4, 4, 2) and act.shape == (4, 3, 3)  # starts 0 and 4 (8 has no target 3 ahead)
    np.testing.assert_array_equal(obs[1], ep.observations[4:8])
    np.testing.assert_array_equal(act[1], ep.actions[4:7])


def test_scores_against_a_known_expert_and_the_outputs(cl, tmp_path):
    sim = Simulator("Walker2d-v5")
    ep = _rollout(sim, 30)
    obs, act = cl.windows([ep], horizon=4, every=5)
    constant = np.full(6, 0.5)
    expert = lambda o, step: constant  # noqa: E731 - an expert whose response to any state is known
    std = ep.observations[:-1].std(axis=0)
    row = cl.label_quality(obs, act, expert, sim, 0.05, 4, std, np.random.default_rng(0))
    assert row["labels"] == len(obs) == 6  # small actions: every state is recovered
    recorded = np.sqrt(np.mean(np.sum((constant - act[:, 0]) ** 2, axis=1)))
    assert row["rms_recorded_to_expert"] == pytest.approx(recorded)
    assert row["explained"] == pytest.approx(1 - (row["rms_label_to_expert"] / recorded) ** 2)
    assert -1 <= row["cosine"] <= 1 and 0 <= row["saturated"] <= 1 and row["expert_saturated"] == 0.0
    assert 0 < row["error_ratio"] < 1  # the correction lowers the state error at the target
    meta = {"command": "x", "date": "d", "machine": "m", "git": "g"}
    cl.write_outputs([row, {**row, "horizon": 8}], tmp_path, meta)
    assert (tmp_path / "plot.png").stat().st_size > 0
    assert json.loads((tmp_path / "results.json").read_text())["rows"][0] == row
    assert "| 0.05 | 4 | 6 |" in (tmp_path / "table.md").read_text()
