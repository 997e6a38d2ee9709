"""`djfm-prep --corrective`: the simulator labelling on exact cases with the real Walker2d-v5 model.

States are built here from the env's own reset, so the tests need no data and know the true answer.
"""

from __future__ import annotations

import numpy as np
import pytest

from datasets_prep.corrective import (
    Corrective,
    Simulator,
    corrective_action,
    corrective_episodes,
    gauss_newton,
    layout_for,
    recover_state,
)
from datasets_prep.episodes import Episode
from datasets_prep.errors import DatasetPrepError

ENV = "Walker2d-v5"


@pytest.fixture(scope="module")
def sim():
    return Simulator(ENV)


def _start(sim, seed: int = 0):
    """A standing Walker2d state (the env's reset), its x-position at 0 as `split` sets it."""
    import gymnasium as gym

    env = gym.make(ENV).unwrapped
    env.reset(seed=seed)
    qpos, qvel = env.data.qpos.copy(), env.data.qvel.copy()
    qpos[0] = 0.0
    return qpos, qvel


def _walk(sim, steps: int, seed: int = 0):
    """A short open-loop rollout of small random actions: its observations (steps + 1) and actions."""
    rng = np.random.default_rng(seed)
    qpos, qvel = _start(sim, seed)
    actions = rng.uniform(-0.3, 0.3, size=(steps, 6))
    obs = [sim.observe(qpos, qvel)]
    for t in range(steps):
        obs.append(sim.rollout(qpos, qvel, actions[: t + 1]))
    return np.array(obs), actions


def test_rollout_is_env_step(sim):
    import gymnasium as gym

    env = gym.make(ENV)
    obs, _ = env.reset(seed=3)
    qpos, qvel = sim.split(obs)
    action = np.linspace(-0.5, 0.5, 6)
    stepped, *_ = env.step(action)
    np.testing.assert_allclose(sim.rollout(qpos, qvel, action[None]), stepped, atol=1e-9)
    np.testing.assert_array_equal(sim.observe(qpos, qvel), obs)


def test_gauss_newton_solves_a_bounded_linear_problem_exactly():
    a = np.array([[2.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    b = np.array([1.0, 5.0, 2.0])

    def residual(x):
        return a @ x - b

    inside, _ = gauss_newton(residual, np.zeros(2), np.full(2, -10.0), np.full(2, 10.0), iters=3, eps=1e-6)
    np.testing.assert_allclose(inside, np.linalg.lstsq(a, b, rcond=None)[0], atol=1e-6)
    boxed, r = gauss_newton(residual, np.zeros(2), np.full(2, -1.0), np.full(2, 1.0), iters=3, eps=1e-6)
    from scipy.optimize import lsq_linear

    np.testing.assert_allclose(boxed, lsq_linear(a, b, bounds=(-1, 1)).x, atol=1e-6)
    np.testing.assert_allclose(r, residual(boxed))


def test_clipped_velocities_are_recovered_from_the_next_observation(sim):
    qpos, qvel = _start(sim)
    qvel[3], qvel[7] = 14.0, -12.5  # a thigh and a knee beyond the +/-10 the observation keeps
    action = np.full(6, 0.2)
    obs, next_obs = sim.observe(qpos, qvel), sim.rollout(qpos, qvel, action[None])
    assert obs[8 + 3] == 10.0 and obs[8 + 7] == -10.0
    got_qpos, got_qvel = recover_state(sim, obs, action, next_obs)
    np.testing.assert_array_equal(got_qpos, qpos)
    np.testing.assert_allclose(got_qvel, qvel, atol=1e-5)


def test_a_state_that_does_not_lead_to_the_next_observation_is_not_recovered(sim):
    qpos, qvel = _start(sim)
    action = np.zeros(6)
    next_obs = sim.rollout(qpos, qvel, action[None])
    obs = sim.observe(qpos, qvel)
    assert recover_state(sim, obs, action, next_obs) is not None
    assert recover_state(sim, obs, action, next_obs + 0.01) is None
    qvel[3] = 14.0
    clipped_next = sim.rollout(qpos, qvel, action[None])
    assert recover_state(sim, sim.observe(qpos, qvel), action, clipped_next + 0.01) is None


def test_the_expert_state_is_labelled_with_the_experts_action(sim):
    obs, actions = _walk(sim, 8)
    qpos, qvel = sim.split(obs[0])
    weights = np.ones(17)
    label, r, _ = corrective_action(sim, qpos, qvel, actions, obs[8], weights)
    np.testing.assert_allclose(label, actions[0], atol=1e-7)
    assert np.abs(r).max() < 1e-9


def test_a_perturbed_state_gets_a_bounded_label_that_lowers_the_error(sim):
    obs, actions = _walk(sim, 8, seed=1)
    qpos, qvel = sim.split(obs[0])
    rng = np.random.default_rng(0)
    for _ in range(5):
        v = qvel + 0.3 * rng.standard_normal(9)
        weights = np.ones(17)
        before = weights * (sim.rollout(qpos, v, actions) - obs[8])
        label, r, r0 = corrective_action(sim, qpos, v, actions, obs[8], weights)
        assert np.all(label >= sim.low) and np.all(label <= sim.high)
        assert np.linalg.norm(r) < np.linalg.norm(before)
        assert not np.allclose(label, actions[0])
        np.testing.assert_array_equal(r0, before)  # the expert's own actions, as the solve started


def _episode(sim, steps: int, seed: int, source_id: int) -> Episode:
    obs, actions = _walk(sim, steps, seed)
    rewards = np.arange(steps, dtype=np.float64)
    return Episode(source_id, obs[:-1], actions.astype(np.float32), rewards, np.eye(steps, dtype=bool)[-1])


def test_corrective_episodes_are_copies_in_order_with_one_label_per_usable_step(sim):
    episodes = [_episode(sim, 10, 0, 7), _episode(sim, 12, 1, 9)]
    config = Corrective(copies=2, noise=0.05, horizon=3, seed=4)
    out, stats = corrective_episodes(episodes, ENV, config)
    assert [ep.source_id for ep in out] == [7, 9, 7, 9]  # copy 0 of each episode, then copy 1
    assert [len(ep) for ep in out] == [10 - 3, 12 - 3, 10 - 3, 12 - 3]  # a target 3 steps ahead
    assert (stats.steps, stats.recovered, stats.labels) == (16, 16, 32)
    for ep, src in zip(out, episodes + episodes, strict=True):
        assert not np.allclose(ep.observations, src.observations[: len(ep)])  # perturbed
        np.testing.assert_allclose(ep.observations, src.observations[: len(ep)], atol=1.0)
        assert np.abs(ep.actions).max() <= 1.0 and ep.actions.dtype == np.float32
        np.testing.assert_array_equal(ep.rewards, src.rewards[: len(ep)])
        assert ep.dones.tolist() == [False] * (len(ep) - 1) + [True] and ep.terminated is False
    assert not np.allclose(out[0].observations, out[2].observations)  # each copy its own perturbation
    assert 0 < stats.mean_abs_change and 0 < stats.mean_error_ratio < 1
    again, _ = corrective_episodes(episodes, ENV, config)
    np.testing.assert_array_equal(again[3].actions, out[3].actions)  # the seed fixes the copies
    other, _ = corrective_episodes(episodes, ENV, Corrective(2, 0.05, 3, seed=5))
    assert not np.allclose(other[0].observations, out[0].observations)


def test_an_episode_shorter_than_the_horizon_is_refused(sim):
    with pytest.raises(
        DatasetPrepError, match="--corrective-horizon 8: episode 3 has 6 steps; expected at least 9"
    ):
        corrective_episodes([_episode(sim, 6, 0, 3)], ENV, Corrective(1, 0.05))


@pytest.mark.parametrize(
    "args, message",
    [
        ((0, 0.1), "--corrective copies 0; expected an integer >= 1"),
        ((1, 0.0), "--corrective noise 0.0; expected a finite fraction > 0"),
        ((1, float("nan")), "--corrective noise nan; expected a finite fraction > 0"),
        ((1, -0.1), "--corrective noise -0.1; expected a finite fraction > 0"),
        ((1, 0.1, 0), "--corrective-horizon 0; expected an integer >= 1"),
    ],
)
def test_bad_settings_are_refused_by_name(args, message):
    with pytest.raises(DatasetPrepError, match=message.replace("(", r"\(")):
        Corrective(*args)


def test_an_env_without_a_known_state_layout_is_refused():
    with pytest.raises(
        DatasetPrepError, match=r"'AdroitHandPen-v1' is not known to hold its full simulator state"
    ):
        layout_for("AdroitHandPen-v1")
