"""benchmarks/onpolicy_gap.py: its bins on exact cases, and its rollouts against the env replayed by hand."""

import numpy as np
import pytest
from helpers import load_benchmark, tiny_flow_checkpoint

onpolicy_gap = load_benchmark("onpolicy_gap")


def test_bin_names_cover_every_index_once():
    assert onpolicy_gap.bin_names((10, 50)) == ["1-10", "11-50", "51-"]


def test_steps_before_the_fall_count_from_the_last_step():
    # one fall of 4 steps: before-fall indices 4, 3, 2, 1; bins 1-1, 2-3, 4-
    gaps = [np.array([10.0, 20.0, 30.0, 40.0])]
    bins = onpolicy_gap.binned_means(gaps, onpolicy_gap.steps_before_end, (1, 3))
    assert bins == {"1-1": {"mean": 40.0, "steps": 1}, "2-3": {"mean": 25.0, "steps": 2},
                    "4-": {"mean": 10.0, "steps": 1}}
    # the same steps by the episode's own index: 1, 2, 3, 4
    bins = onpolicy_gap.binned_means(gaps, onpolicy_gap.episode_steps, (1, 3))
    assert bins == {"1-1": {"mean": 10.0, "steps": 1}, "2-3": {"mean": 25.0, "steps": 2},
                    "4-": {"mean": 40.0, "steps": 1}}


def test_summary_splits_standing_episodes_from_falls_and_pools_steps_not_episodes():
    gaps = [np.array([1.0, 1.0, 1.0]), np.array([2.0, 4.0]), np.array([0.5, 0.5, 0.5])]
    row = onpolicy_gap.summarize(gaps, [False, True, False])
    assert (row["episodes"], row["falls"], row["survival"]) == (3, 1, pytest.approx(2 / 3, abs=1e-4))
    assert row["stand_mean"] == 0.75 and row["fall_mean"] == 3.0 and row["fall_steps"] == [2]
    assert row["before_fall"]["1-10"] == {"mean": 3.0, "steps": 2}
    assert row["before_fall"]["201-"] == {"mean": None, "steps": 0}  # no step there: nothing averaged
    assert row["by_step"]["stand"]["1-100"] == {"mean": 0.75, "steps": 6}


def _tanh_expert(obs):
    return np.tanh(3.0 * obs[:, :6])


def _untrained(tmp_path):
    return tiny_flow_checkpoint(tmp_path / "policy", 17, 6, action_mean=0.0, action_std=0.5)


def test_rollout_gaps_are_the_policys_distance_from_the_expert_along_its_own_episode(tmp_path):
    """Replayed by hand: the env steps the policy's action, the gap is ||clip(policy) - clip(expert)|| there."""
    import torch

    from datasets_prep.rollouts import load_policy
    from lerobot_djfm.envs.wrappers import make_state_env

    checkpoint = _untrained(tmp_path)
    rollouts = onpolicy_gap.rollout_gaps(checkpoint, "Walker2d-v5", _tanh_expert, 3, 7, "euler", 2, batch=2)
    assert [(r.seed, r.fell) for r in rollouts] == [(7, True), (8, True), (9, True)]  # the untrained policy falls
    actor = load_policy(checkpoint, (17,), (6,))
    actor.config.solver, actor.config.num_inference_steps, actor.config.noise_scale = "euler", 2, 0.0
    for r in rollouts:
        env = make_state_env("Walker2d-v5", "mujoco", render=False)
        obs, expected, stepped, terminated = env.reset(seed=r.seed)[0]["agent_pos"], [], [], False
        while not terminated:
            with torch.no_grad():
                batch = actor.preprocessor({"observation.state": torch.as_tensor(obs[None], dtype=torch.float32)})
                action = np.clip(actor.postprocessor(actor.predict_action_chunk(batch)[:, 0]).numpy()[0], -1, 1)
            expected.append(np.linalg.norm(np.clip(_tanh_expert(obs[None])[0], -1, 1) - action))
            stepped.append(action)
            obs, _, terminated, *_ = env.step(action)
            obs = obs["agent_pos"]
        env.close()
        np.testing.assert_allclose(r.gap, expected, atol=1e-4)
        np.testing.assert_allclose(r.stepped, stepped, atol=1e-5)


def test_a_takeover_starts_at_the_policys_state_and_counts_only_the_time_limit_as_saved(tmp_path):
    """An 'expert' that plays the policy's own remaining actions falls where the policy fell, on the same step;
    with a time limit before that step the same actions are a save."""
    (r,) = onpolicy_gap.rollout_gaps(_untrained(tmp_path), "Walker2d-v5", _tanh_expert, 1, 3, "euler", 2)
    length, k = len(r.gap), 5
    assert r.fell and length > k

    def replaying(calls):
        def act(obs):
            calls.append(obs.copy())
            return r.stepped[length - k + len(calls) - 1][None]
        return act

    calls = []
    assert onpolicy_gap.takeovers("Walker2d-v5", replaying(calls), [(r.seed, r.stepped[:length - k])]) == [False]
    assert len(calls) == k  # it fell on the policy's own last step
    calls = []
    assert onpolicy_gap.takeovers("Walker2d-v5", replaying(calls), [(r.seed, r.stepped[:length - k])],
                                  horizon=length - 1) == [True]
    assert len(calls) == k - 1
    # falls no longer than k are left out of k's count, not counted as lost
    rates = onpolicy_gap.takeover_rates("Walker2d-v5", _tanh_expert, [r], (length, length - 1))
    assert rates[str(length)] == {"falls": 0, "saved": 0, "kept": ""} and rates[str(length - 1)]["falls"] == 1
    assert len(rates[str(length - 1)]["kept"]) == 1


def test_persistence_is_the_cosine_between_errors_k_steps_apart():
    held = np.tile([[3.0, 4.0]], (5, 1))  # a bias: the same error at every step
    flipping = np.array([[1.0, 0.0], [-1.0, 0.0]] * 3)  # its sign changes each step
    assert onpolicy_gap.persistence([held], (1, 4)) == {"1": 1.0, "4": 1.0}
    assert onpolicy_gap.persistence([flipping], (1, 2)) == {"1": -1.0, "2": 1.0}
    # pooled over the pairs of both episodes: 4 pairs at +1 and 5 at -1
    assert onpolicy_gap.persistence([held, flipping], (1,))["1"] == pytest.approx(-1 / 9, abs=1e-4)
    assert onpolicy_gap.persistence([held], (9,)) == {"9": None}  # no pair that far apart


def test_ar_noise_keeps_its_sd_and_holds_a_draw_as_long_as_rho_says():
    def draws(rho, steps=4000):
        noise = onpolicy_gap.ar_noise(0.5, rho, np.random.default_rng(0))
        return np.stack([noise((3, 2)) for _ in range(steps)])

    held = draws(1.0, 10)
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))  # rho 1: one draw for the episode
    for rho in (0.0, 0.9):
        x = draws(rho)
        assert x.std() == pytest.approx(0.5, rel=0.1)
        lag1 = (x[1:] * x[:-1]).mean() / x.var()
        assert lag1 == pytest.approx(rho, abs=0.05)


def test_noisy_expert_is_the_expert_plus_noise_of_the_asked_size():
    resets = [(s, np.zeros((0, 6))) for s in (0, 1)]
    clean = onpolicy_gap.takeovers("Walker2d-v5", _tanh_expert, resets)
    tiny = onpolicy_gap.noisy_expert("Walker2d-v5", _tanh_expert, resets, 1e-3)
    assert tiny["survival"] == np.mean(clean)  # noise this small changes no outcome
    # E||z|| of a 6-D standard normal is sqrt(2) Gamma(3.5) / Gamma(3) = 2.35
    assert tiny["noise_l2"] == pytest.approx(2.35e-3, rel=0.25)
    kicked = onpolicy_gap.noisy_expert("Walker2d-v5", _tanh_expert, resets, 0.5)
    assert kicked["noise_l2"] == pytest.approx(1.175, rel=0.25)


def test_takeover_lengths_count_each_envs_own_expert_steps(tmp_path):
    (r,) = onpolicy_gap.rollout_gaps(_untrained(tmp_path), "Walker2d-v5", _tanh_expert, 1, 3, "euler", 2)
    length = len(r.gap)
    # the same episode twice, handed over 5 and 2 steps before its fall, each playing on the policy's own
    # actions: it falls on the policy's step, after 5 and 2 steps of its own
    starts = [(r.seed, r.stepped[:length - 5]), (r.seed, r.stepped[:length - 2])]
    lengths = []
    saved = onpolicy_gap.takeovers("Walker2d-v5", _replayer(r, [length - 5, length - 2]), starts, lengths=lengths)
    assert saved == [False, False] and lengths == [5, 2]


def _replayer(r, starts_at):
    """An actor for several envs at once: env i plays the policy's recorded actions from step starts_at[i] on."""
    calls = [0]

    def act(obs):
        t = calls[0]
        calls[0] += 1
        return np.stack([r.stepped[min(s + t, len(r.stepped) - 1)] for s in starts_at])
    return act


def test_a_state_error_is_a_fixed_function_of_the_state(tmp_path):
    resets = [(s, np.zeros((0, 6))) for s in (0, 1)]
    mean, scale = np.zeros(17), np.ones(17)
    out = onpolicy_gap.state_error_expert("Walker2d-v5", _tanh_expert, resets, 0.1, mean, scale, seed=0)
    again = onpolicy_gap.state_error_expert("Walker2d-v5", _tanh_expert, resets, 0.1, mean, scale, seed=0)
    assert out == again  # no noise in it: the same W, the same states, the same error
    assert 0 < out["error_l2"] and set(out["persistence"]) == {"1", "10", "50"}
    assert out["persistence"]["1"] > 0.5  # the state moves little in one step, so the error does too


def test_refuses_a_model_that_is_not_a_checkpoint(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        onpolicy_gap.main(["--model", f"x={tmp_path}", "--expert", "walker", "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2
    assert f"{tmp_path} is not a pretrained_model folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        onpolicy_gap.main(["--model", str(tmp_path), "--expert", "walker", "--out", str(tmp_path / "out")])
    assert "NAME=CHECKPOINT" in capsys.readouterr().err
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "config.json").write_text("{}")
    with pytest.raises(SystemExit):
        onpolicy_gap.main(["--model", f"x={tmp_path / 'm'}", "--expert", "walker", "--expert-noise", "0",
                           "--out", str(tmp_path / "out")])
    assert "--expert-noise [0.0]; expected standard deviations > 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        onpolicy_gap.main(["--model", f"x={tmp_path / 'm'}", "--expert", "walker", "--noise-rho", "1.5",
                           "--out", str(tmp_path / "out")])
    assert "--noise-rho [1.5]; expected correlations in [0, 1]" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_expert_state_stats_take_each_env_own_states_only():
    """Envs that end early are still passed their last state; the stats pool each env's own steps, as if each ran
    alone (the frozen rows would pull the mean toward the states where envs ended)."""
    resets = [(s, np.zeros((0, 6))) for s in (0, 1, 2)]
    mean, scale = onpolicy_gap.expert_state_stats("Walker2d-v5", _tanh_expert, resets)
    alone, lengths = [], []
    for start in resets:
        def record(obs):
            alone.append(obs.copy())
            return _tanh_expert(obs)
        onpolicy_gap.takeovers("Walker2d-v5", record, [start], lengths=lengths)
    assert len(set(lengths)) > 1  # the envs end at different steps, so the batched run has frozen rows
    states = np.concatenate(alone)
    assert len(states) == sum(lengths)
    np.testing.assert_allclose(mean, states.mean(0), atol=1e-12)
    np.testing.assert_allclose(scale, states.std(0) + 1e-8, atol=1e-12)


def test_own_rows_cut_each_env_at_its_length():
    calls = [np.array([[1.0], [10.0]]), np.array([[2.0], [10.0]]), np.array([[3.0], [10.0]])]
    rows = onpolicy_gap.own_rows(calls, [3, 1])
    assert [r.ravel().tolist() for r in rows] == [[1.0, 2.0, 3.0], [10.0]]
