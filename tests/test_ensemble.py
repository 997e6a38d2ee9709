"""An ensemble inside one djfm policy (`ensemble_size`) and djfm-ensemble, which packs trained
checkpoints into one: the members' own draws and init, the mean action it acts with, the saved
keys, and what packing refuses."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from safetensors.torch import load_file

from helpers import load_benchmark, perturbed, save_walker2d_checkpoint
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy
from lerobot_djfm.analysis.heldout import load_djfm_policy
from lerobot_djfm.ensemble_cli import MEMBERS_FILE, main as ensemble_main, pack
from lerobot_djfm.flow.time_sampling import sample_time
from lerobot_djfm.networks import VelocityEnsemble, VelocityNetwork

STATE, ACT = 5, 3
TOL = dict(atol=2e-6, rtol=1e-5)


def make_policy(seed=0, state=STATE, act=ACT, **kw):
    kw.setdefault("obs_encoder_dims", (16,))
    kw.setdefault("velocity_dims", (32, 32))
    cfg = DenseJumpFlowConfig(
        device="cpu",
        input_features={"observation.state": PolicyFeature(FeatureType.STATE, (state,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (act,))},
        **kw,
    )
    torch.manual_seed(seed)
    return DenseJumpFlowPolicy(cfg)


def batch(n=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"observation.state": torch.randn(n, STATE, generator=g), "action": torch.randn(n, ACT, generator=g)}


def single_from_member(ensemble, k):
    """A one-network policy holding member k's weights (the same config otherwise)."""
    single = make_policy(ema_decay=ensemble.config.ema_decay)
    single.model.load_state_dict(ensemble.model.members[k].state_dict())
    single.config.solver, single.config.num_inference_steps = ensemble.config.solver, ensemble.config.num_inference_steps
    return single


@pytest.mark.parametrize("value", [0, -1, 1.5, True, "2"])
def test_ensemble_size_out_of_range_is_refused(value):
    with pytest.raises(ValueError, match=rf"ensemble_size must be an integer >= 1 \(1 = one network, the paper\), got {value!r}"):
        make_policy(ensemble_size=value)


def test_one_member_is_the_plain_network_with_its_keys_and_init():
    plain, one = make_policy(), make_policy(ensemble_size=1)
    assert type(one.model) is VelocityNetwork
    assert list(one.state_dict()) == list(plain.state_dict())
    assert "model.obs_encoder.0.weight" in one.state_dict()
    three = make_policy(ensemble_size=3)
    assert isinstance(three.model, VelocityEnsemble) and len(three.model.members) == 3
    assert "model.members.2.velocity_mlp.0.weight" in three.state_dict()
    # member 0 is initialised as the single network with the same seed; the others differ
    for key, value in plain.model.state_dict().items():
        assert torch.equal(three.model.members[0].state_dict()[key], value), key
    assert not torch.equal(three.model.members[1].obs_encoder[0].weight, three.model.members[0].obs_encoder[0].weight)


def test_the_ensemble_acts_with_the_mean_of_its_members_actions():
    ensemble = perturbed(make_policy(ensemble_size=3, solver="euler", num_inference_steps=3))
    state, noise = {"observation.state": torch.randn(4, STATE)}, torch.randn(4, ACT)
    members = [single_from_member(ensemble, k).predict_action_chunk(state, noise=noise) for k in range(3)]
    assert not torch.allclose(members[0], members[1])
    torch.testing.assert_close(ensemble.predict_action_chunk(state, noise=noise), torch.stack(members).mean(0), **TOL)
    # the action queue path (select_action) acts with the same mean
    ensemble.reset()
    torch.testing.assert_close(ensemble.select_action(state, noise=noise), torch.stack(members).mean(0)[:, 0], **TOL)


def test_each_member_trains_on_its_own_noise_and_times_and_the_loss_is_their_mean():
    ensemble = perturbed(make_policy(ensemble_size=2, time_sampling="uniform"))
    ensemble.train()
    b = batch()
    torch.manual_seed(11)
    loss, _ = ensemble.forward(b)
    # the same draws by hand: a0 (K, B, A), then t (K x B) from torch's RNG
    torch.manual_seed(11)
    a0 = torch.randn(2, 8, ACT)
    t = sample_time("uniform", 16).reshape(2, 8)
    assert not torch.allclose(a0[0], a0[1]) and not torch.allclose(t[0], t[1])
    a1 = b["action"]
    per_member = []
    for k, member in enumerate(ensemble.model.members):
        a_t = (1 - t[k, :, None]) * a0[k] + t[k, :, None] * a1
        per_member.append(((member(a_t, t[k], b["observation.state"]) - (a1 - a0[k])) ** 2).mean())
    torch.testing.assert_close(loss, torch.stack(per_member).mean(), **TOL)
    loss.backward()
    for member in ensemble.model.members:
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in member.parameters())


def test_a_one_network_policy_draws_and_trains_exactly_as_before():
    """ensemble_size 1 takes the same numbers from torch's RNG as a plain policy (no extra axis)."""
    plain, one = make_policy(), make_policy(ensemble_size=1)
    for p in (plain, one):
        p.train()
    b = batch()
    losses = []
    for p in (plain, one):
        torch.manual_seed(5)
        losses.append(p.forward(b)[0])
    assert torch.equal(*losses)


@pytest.mark.parametrize("ema_decay", [None, 0.9])
def test_an_ensemble_checkpoint_saves_and_loads_every_member(tmp_path, ema_decay):
    policy = make_policy(ensemble_size=3, ema_decay=ema_decay)
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-2)
    policy.train()
    for step in range(3):
        loss, _ = policy.forward(batch(seed=step))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        policy.update()
    policy.save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["ensemble_size"] == 3
    saved = load_file(tmp_path / "model.safetensors")
    assert {k.split(".")[2] for k in saved if k.startswith("model.members.")} == {"0", "1", "2"}
    assert any(k.startswith("raw_model.members.") for k in saved) == (ema_decay is not None)
    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path, load_processors=False)
    for key, value in policy.state_dict().items():
        assert torch.equal(loaded.state_dict()[key], value), key
    state, noise = {"observation.state": torch.randn(2, STATE)}, torch.randn(2, ACT)
    assert torch.equal(loaded.predict_action_chunk(state, noise=noise), policy.predict_action_chunk(state, noise=noise))


# --- djfm-ensemble -----------------------------------------------------------------------------------
def _checkpoint(folder, seed, action_mean=0.1, **kw):
    """A Walker2d-shaped djfm checkpoint (17-D state, 6-D action) with weights moved off their init
    and its processors."""
    policy = perturbed(make_policy(seed, state=17, act=6, ema_decay=0.9, **kw), seed=seed + 100)
    return save_walker2d_checkpoint(folder, policy, action_mean)


@pytest.fixture(scope="module")
def members(tmp_path_factory):
    base = tmp_path_factory.mktemp("members")
    return [_checkpoint(base / f"seed{s}", s) for s in (0, 1, 2)]


@pytest.fixture(scope="module")
def packed(members, tmp_path_factory):
    out = tmp_path_factory.mktemp("pack") / "ensemble"
    assert ensemble_main([*map(str, members), "--out", str(out)]) == 0
    return out


def test_a_packed_checkpoint_holds_each_member_and_acts_as_their_average(members, packed):
    names = {p.name for p in packed.iterdir()}
    assert {"config.json", "model.safetensors", MEMBERS_FILE, "policy_preprocessor.json",
            "policy_postprocessor.json"} <= names and not [n for n in names if ".tmp" in n]
    record = json.loads((packed / MEMBERS_FILE).read_text())
    assert record["ensemble_size"] == 3 and [m["path"] for m in record["members"]] == [str(m.resolve()) for m in members]
    ensemble = DenseJumpFlowPolicy.from_pretrained(packed)  # digest-checked, strict, with its processors
    assert ensemble.config.ensemble_size == 3
    for k, path in enumerate(members):
        member = DenseJumpFlowPolicy.from_pretrained(path, load_processors=False)
        for key, value in member.state_dict().items():
            if key != "ema_step":
                prefix, rest = key.split(".", 1)
                assert torch.equal(ensemble.state_dict()[f"{prefix}.members.{k}.{rest}"], value), key
    # what benchmarks/ensemble_rollouts.py computes from the separate checkpoints: the mean unnormalised action
    ens = load_benchmark("ensemble_rollouts")
    obs = np.random.default_rng(0).normal(size=(4, 17)).astype(np.float32)
    noise = torch.randn(4, 6)
    expected = ens.act([ens.load_member(m, "euler", 3, 0.5) for m in members], obs, noise)
    got = ens.act([ens.load_member(packed, "euler", 3, 0.5)], obs, noise)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)


def test_the_analysis_tools_refuse_an_ensemble(packed):
    with pytest.raises(ValueError, match=r"is an ensemble of 3 networks \(ensemble_size 3\), which has no single velocity field: djfm-tune"):
        load_djfm_policy(packed, "djfm-tune tunes the solver of a 'djfm' checkpoint")


def test_packing_refuses_members_that_do_not_fit(members, packed, tmp_path):
    out = tmp_path / "out"
    cases = [
        ([members[0]], "an ensemble needs at least 2 checkpoints, got 1"),
        ([members[0], tmp_path / "missing"], "is not a pretrained_model folder"),
        ([members[0], _checkpoint(tmp_path / "wide", 3, velocity_dims=(64, 64))],
         r"has velocity_dims = \[64, 64\] but .* has \[32, 32\]: ensemble members must share the network"),
        ([members[0], _checkpoint(tmp_path / "other_data", 4, action_mean=0.3)],
         r"policy_postprocessor_step_0_unnormalizer_processor.safetensors differs between .*trained on different data"),
        ([packed, members[0]], r"is already an ensemble \(ensemble_size 3\)"),
        ([members[0], _checkpoint(tmp_path / "action", 7, prediction="action")],
         r'has prediction = "action" but .* has "velocity"'),
    ]
    for paths, message in cases:
        with pytest.raises(ValueError, match=message):
            pack(paths, out)
        assert not out.exists() and not list(tmp_path.glob(".out.tmp-*"))  # nothing half-written
    # training fields may differ (member 1's are kept); inference fields may not
    pack([members[0], _checkpoint(tmp_path / "lr", 5, optimizer_lr=3e-4, time_sampling="uniform", loss_space="action")], out)
    assert DenseJumpFlowPolicy.from_pretrained(out).config.optimizer_lr == 1e-4
    with pytest.raises(FileExistsError, match="already exists; choose another --out"):
        pack(members[:2], out)
    with pytest.raises(ValueError, match=r"has num_inference_steps = 16 but .* has 4"):
        pack([members[0], _checkpoint(tmp_path / "n16", 6, num_inference_steps=16)], tmp_path / "n16_out")
    assert ensemble_main([str(members[0]), "--out", str(tmp_path / "cli")]) == 2


@pytest.mark.slow
def test_lerobot_eval_runs_a_packed_checkpoint_as_the_ensemble(members, packed, tmp_path):
    """The user's path: lerobot-eval --policy.path=<pack> plays the episodes that averaging the separate
    members' actions plays (benchmarks/ensemble_rollouts.py), on the same env seeds."""
    from helpers import run_cli
    from lerobot_djfm.bench.runner import NO_VIDEO_ARGS

    out = tmp_path / "eval"
    run_cli(["lerobot-eval", f"--policy.path={packed}", "--env.type=mujoco", "--env.task=Walker2d-v5",
             "--eval.n_episodes=3", "--eval.batch_size=3", "--eval.use_async_envs=false", "--policy.device=cpu",
             "--policy.solver=euler", "--policy.num_inference_steps=2", "--policy.noise_scale=0.0", "--seed=1000",
             f"--output_dir={out}", *NO_VIDEO_ARGS], tmp_path)
    info = json.loads((out / "eval_info.json").read_text())
    ens = load_benchmark("ensemble_rollouts")
    expected = ens.rollouts([ens.load_member(m, "euler", 2, 0.0) for m in members], "Walker2d-v5", 3, 1000, 3, 0, "ensemble")
    got = info["per_task"][0]["metrics"]["sum_rewards"]
    # the same actions up to float rounding (the mean is taken before unnormalising, not after), which
    # the falling walker amplifies over its ~200 steps to < 1%; each member alone falls far sooner
    assert got == pytest.approx(expected["returns"], rel=1e-2)
    alone = ens.rollouts([ens.load_member(members[0], "euler", 2, 0.0)], "Walker2d-v5", 3, 1000, 3, 0, "member 0")
    assert max(alone["returns"]) < 0.5 * min(got)


def test_the_cost_benchmark_writes_its_ratios(tmp_path):
    bench = load_benchmark("bench_ensemble_cost")
    assert bench.main(["--sizes", "1", "2", "--n", "2", "--train-steps", "2", "--actions", "2", "--repeats", "1",
                       "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "cost.json").read_text())["rows"]
    assert [r["ensemble_size"] for r in rows] == [1, 2] and rows[0]["train_ratio"] == rows[0]["action_ratio"] == 1.0
    assert all(r["train_step_ms"] > 0 and r["action_ms"] > 0 for r in rows)
    assert "| 2 |" in (tmp_path / "cost.md").read_text()
    with pytest.raises(SystemExit, match=r"include the baseline 1, got \[2, 3\]"):
        bench.main(["--sizes", "2", "3", "--out", str(tmp_path)])


def test_the_cost_benchmark_compares_velocity_networks(tmp_path, capsys):
    bench = load_benchmark("bench_ensemble_cost")
    assert bench.main(["--sizes", "1", "2", "--velocity-dims", "8,8", "8,8,8", "--n", "2", "--train-steps", "2",
                       "--actions", "2", "--repeats", "1", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "cost.json").read_text())["rows"]
    assert [(r["velocity_dims"], r["ensemble_size"]) for r in rows] == [([8, 8], 1), ([8, 8], 2), ([8, 8, 8], 1),
                                                                         ([8, 8, 8], 2)]
    assert rows[0]["train_ratio"] == 1.0 and rows[2]["train_ratio"] != 1.0
    assert "| [8, 8, 8] | 2 |" in (tmp_path / "cost.md").read_text()
    with pytest.raises(SystemExit):
        bench.main(["--velocity-dims", "8,x", "--out", str(tmp_path)])
    assert "expected comma-separated positive widths such as 256,256, got '8,x'" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"must not repeat a value, got \[1\], \['8,8', '8,8'\] and \[128\]"):
        bench.main(["--sizes", "1", "--velocity-dims", "8,8", "8,8", "--out", str(tmp_path)])


def test_the_cost_benchmark_compares_training_batches(tmp_path):
    bench = load_benchmark("bench_ensemble_cost")
    assert bench.main(["--sizes", "1", "--velocity-dims", "8,8", "--batch-sizes", "16", "512", "--n", "2",
                       "--train-steps", "3", "--actions", "2", "--repeats", "1", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "cost.json").read_text())["rows"]
    assert [r["batch_size"] for r in rows] == [16, 512] and rows[0]["train_ratio"] == 1.0
    assert rows[1]["train_ratio"] != 1.0  # another batch is another measurement, against the first
    assert "| [8, 8] | 1 | 512 |" in (tmp_path / "cost.md").read_text()
    for bad, message in ((["0"], r"--batch-sizes must be integers >= 1, got \[0\]"),
                         (["64", "64"], r"must not repeat a value, got \[1\], \['256,256'\] and \[64, 64\]")):
        with pytest.raises(SystemExit, match=message):
            bench.main(["--sizes", "1", "--batch-sizes", *bad, "--out", str(tmp_path)])
