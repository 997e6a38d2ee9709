"""benchmarks/fall_joints.py: its groups and errors on exact cases, and the shared action against the env."""

import numpy as np
import pytest
from helpers import load_benchmark, tiny_flow_checkpoint

fall_joints = load_benchmark("fall_joints")
onpolicy_gap = load_benchmark("onpolicy_gap")


def test_groups_parse_sorted_and_refuse_what_is_not_a_proper_subset():
    assert fall_joints.parse_group("2,0", 6) == (0, 2)
    for bad in ("0,0", "6", "-1", "a", "0,1,2,3,4,5"):
        with pytest.raises(ValueError, match=f"--group '{bad}'"):
            fall_joints.parse_group(bad, 6)


def test_default_groups_are_each_joint_each_leg_and_all_but_each_joint():
    groups = fall_joints.default_groups(6)
    assert groups[:8] == [(0,), (1,), (2,), (3,), (4,), (5,), (0, 1, 2), (3, 4, 5)]
    assert groups[8:] == [(1, 2, 3, 4, 5), (0, 2, 3, 4, 5), (0, 1, 3, 4, 5), (0, 1, 2, 4, 5), (0, 1, 2, 3, 5),
                          (0, 1, 2, 3, 4)]
    names = [fall_joints.group_name(g, 6) for g in groups]
    assert names[0] == "thigh_r" and names[7] == "thigh_l+leg_l+foot_l" and names[8] == "all but thigh_r"
    assert len(set(names)) == len(names)
    assert fall_joints.group_name((), 6) == "none" and fall_joints.group_name(tuple(range(6)), 6) == "all"


def test_the_mixed_action_is_the_policys_on_its_joints_and_the_experts_elsewhere():
    expert_out = np.zeros((2, 4))
    actor = fall_joints.mixed_actor(lambda obs: obs + 1.0, lambda obs: expert_out, (1, 3))
    obs = np.array([[0.0, 1.0, 2.0, 3.0], [4.0, 5.0, 6.0, 7.0]])
    np.testing.assert_array_equal(actor(obs), [[0.0, 2.0, 0.0, 4.0], [0.0, 6.0, 0.0, 8.0]])
    assert not expert_out.any()  # the expert's own array is not written into
    np.testing.assert_array_equal(fall_joints.mixed_actor(lambda obs: obs + 1.0, lambda obs: expert_out, ())(obs),
                                  expert_out)


def test_joint_errors_average_each_joint_over_standing_steps_and_windows_before_the_fall():
    stand = onpolicy_gap.Rollout(0, np.zeros((2, 2)), np.array([[1.0, -2.0], [3.0, 2.0]]), False)
    # a fall of 4 steps: steps before the fall 4, 3, 2, 1
    fall = onpolicy_gap.Rollout(1, np.zeros((4, 2)), np.array([[8.0, 0.0], [-4.0, 1.0], [2.0, 0.0], [9.0, 9.0]]), True)
    out = fall_joints.joint_errors([stand, fall], ((2, 3), (5, 9)))
    assert out["standing"] == {"abs": [2.0, 2.0], "signed": [2.0, 0.0], "steps": 2}
    assert out["2-3 before the fall"] == {"abs": [3.0, 0.5], "signed": [-1.0, 0.5], "steps": 2}
    assert out["5-9 before the fall"] == {"abs": None, "signed": None, "steps": 0}


def _tanh_expert(obs):
    return np.tanh(3.0 * obs[:, :6])


def test_the_policy_on_every_joint_falls_again_where_it_fell_and_the_expert_alone_is_its_takeover(tmp_path):
    """load_actor's action is the one rollout_gaps stepped, so sharing all joints with it replays the policy's
    own fall from k steps before (nothing saved), and sharing none is onpolicy_gap's takeover."""
    checkpoint = tiny_flow_checkpoint(tmp_path / "policy", 17, 6, action_mean=0.0, action_std=0.5)
    rollouts = onpolicy_gap.rollout_gaps(checkpoint, "Walker2d-v5", _tanh_expert, 2, 3, "euler", 2)
    assert all(r.fell and len(r.stepped) > 3 for r in rollouts)
    policy = fall_joints.load_actor(checkpoint, "Walker2d-v5", "euler", 2)
    from lerobot_djfm.envs.wrappers import make_state_env

    env = make_state_env("Walker2d-v5", "mujoco", render=False)
    first = env.reset(seed=3)[0]["agent_pos"]
    env.close()
    np.testing.assert_allclose(policy(first[None])[0], rollouts[0].stepped[0], atol=1e-6)
    everything = fall_joints.mixed_actor(policy, _tanh_expert, tuple(range(6)))
    assert onpolicy_gap.takeover_rates("Walker2d-v5", everything, rollouts, (3,)) == {"3": {"falls": 2, "saved": 0, "kept": "00"}}
    none = fall_joints.mixed_actor(policy, _tanh_expert, ())
    assert (onpolicy_gap.takeover_rates("Walker2d-v5", none, rollouts, (3,))
            == onpolicy_gap.takeover_rates("Walker2d-v5", _tanh_expert, rollouts, (3,)))


def test_refuses_bad_groups_before_any_rollout(tmp_path, capsys):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "config.json").write_text("{}")
    base = ["--model", f"x={tmp_path / 'm'}", "--expert", "walker", "--out", str(tmp_path / "out")]
    with pytest.raises(SystemExit) as exit_info:
        fall_joints.main([*base, "--group", "0,7"])
    assert exit_info.value.code == 2
    assert "--group '0,7'; expected distinct action indices in [0, 6)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        fall_joints.main([*base, "--group", "1,0", "--group", "0,1"])
    assert "a group is given twice" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        fall_joints.main([*base, "--takeover", "0"])
    assert "--takeover [0]; expected step counts >= 1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_paired_p_counts_the_episodes_one_side_keeps_and_the_other_loses():
    assert fall_joints.paired_p("1111111100", "0000000011") == pytest.approx(2 * (1 + 10 + 45) / 2**10)  # 8 to 2
    assert fall_joints.paired_p("1010", "1010") == 1.0
    with pytest.raises(ValueError, match="outcomes of 2 and 3 episodes"):
        fall_joints.paired_p("10", "101")


def test_tables_give_one_column_per_model_and_every_reference_row():
    row = {"survival": 0.8, "falls": 2, "stood": "0011111111", "episode_survival": {"thigh_r": 0.9},
           "episode_stood": {"thigh_r": "1111111110"},  # 2 episodes only it keeps, 1 only the policy: p 1
           "fall_saves": {"100": {"none": {"falls": 2, "saved": 1, "kept": "10"},
                                  "all": {"falls": 2, "saved": 0, "kept": "00"},
                                  "thigh_r": {"falls": 0, "saved": 0, "kept": ""}}},
           "errors": {"standing": {"abs": [0.1, 0.2], "signed": [0.05, -0.2], "steps": 7},
                      "51-100 before the fall": {"abs": None, "signed": None, "steps": 0}}}
    result = {"rows": {"a": row, "b": row}, "groups": {"thigh_r": [0]}, "joints": ["thigh_r", "leg_r"],
              "solver": "euler", "n": 4, "episodes": 10, "seed": 5, "expert_survival": 0.97, "takeover": [100]}
    text = fall_joints.tables(result)
    assert "| joints the policy acts on | a | b |" in text and "The expert alone survives 97%" in text
    assert "| all (the policy alone) | 80% | 80% |" in text and "| thigh_r | 90% (p 1) | 90% (p 1) |" in text
    assert "| none | 1 of 2 (50%) | 1 of 2 (50%) |" in text and "| thigh_r | - | - |" in text
    assert "| a | standing | 7 | 0.1 (+0.05) | 0.2 (-0.2) |" in text
    assert "| b | 51-100 before the fall | 0 | - | - |" in text


def _result(models, **settings):
    rows = {m: {"survival": 0.5, "falls": 1, "stood": "10", "episode_survival": {"thigh_r": 0.5},
                "episode_stood": {"thigh_r": "01"},
                "fall_saves": {"100": {g: {"falls": 1, "saved": 1, "kept": "1"} for g in ("none", "all", "thigh_r")}},
                "errors": {"standing": {"abs": [0.1] * 6, "signed": [0.0] * 6, "steps": 3}}} for m in models}
    base = {"env_id": "Walker2d-v5", "expert": "e.npz", "episodes": 10, "seed": 5, "solver": "euler", "n": 4,
            "joints": list(fall_joints.JOINTS), "groups": {"thigh_r": [0]}, "takeover": [100], "expert_survival": 0.9,
            "models": {m: f"ckpt/{m}" for m in models}, "noise_scale": 0.0, "rows": rows,
            "command": f"run {'+'.join(models)}", "machine": "here", "date": "2026-12-01", "git": "abc"}
    return {**base, **settings}


def test_combined_runs_are_one_result_and_runs_that_differ_are_refused(tmp_path, capsys):
    import json

    merged = fall_joints.combine([_result(["a"]), _result(["b", "c"], date="2026-12-02")])
    assert list(merged["rows"]) == ["a", "b", "c"] and merged["models"]["c"] == "ckpt/c"
    assert merged["commands"] == ["run a", "run b+c"] and merged["date"] == "2026-12-02"
    with pytest.raises(ValueError, match=r"runs differ in \['n'\]: \[4, 1\]"):
        fall_joints.combine([_result(["a"]), _result(["b"], n=1)])
    with pytest.raises(ValueError, match="a name is in two runs"):
        fall_joints.combine([_result(["a"]), _result(["a"])])
    for name, models in (("one", ["a"]), ("two", ["b"])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "joints.json").write_text(json.dumps(_result(models)))
    out = fall_joints.main(["--combine", str(tmp_path / "one"), str(tmp_path / "two"), "--out", str(tmp_path / "both")])
    assert json.loads((tmp_path / "both" / "joints.json").read_text()) == out
    assert out["commands"][-1].startswith("python benchmarks/fall_joints.py --combine")
    assert "| joints the policy acts on | a | b |" in (tmp_path / "both" / "table.md").read_text()
    assert (tmp_path / "both" / "joints.png").stat().st_size > 0
    no_takeover = fall_joints.combine([_result(["a"], takeover=[])])  # one panel only
    fall_joints.write(no_takeover, tmp_path / "whole")
    assert "From 100 steps" not in (tmp_path / "whole" / "table.md").read_text()
    with pytest.raises(SystemExit):
        fall_joints.main(["--combine", str(tmp_path), "--out", str(tmp_path / "x")])
    assert f"--combine ['{tmp_path}']: no joints.json there" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        fall_joints.main(["--expert", "walker", "--out", str(tmp_path / "x")])
    assert "give --model NAME=CHECKPOINT (repeat) to roll out, or --combine" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
