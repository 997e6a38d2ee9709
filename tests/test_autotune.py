"""djfm-tune: the jump_t / N rules on fields with known answers, then the command end to end on a
checkpoint with an exactly known field and on one trained here."""

import hashlib
import json
import math
import shutil

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from helpers import make_tiny_dataset
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy, make_djfm_pre_post_processors
from lerobot_djfm.analysis import autotune
from lerobot_djfm.analysis.tune_cli import main
from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.time_grids import dense_jump_grid
from lerobot_djfm.networks import VelocityNetwork
from test_analysis_velocity_field import affine_dataset, known_field_checkpoint

K = 64  # path steps: the profile's grid is i / 64


def stiff_after(t_star, k_early=0.0, k_late=40.0, d=6):
    """v(a, t) = -k(t) a + c: k = k_early before t_star, k_late from it on; ||dv/da||_F = |k(t)| sqrt(d)."""
    drift = torch.linspace(-1.0, 1.0, d, dtype=torch.float64)

    def k(t):
        return torch.where(t < t_star, torch.full_like(t, k_early), torch.full_like(t, k_late))

    return (lambda a, t: -k(t)[:, None] * a + drift), k


@pytest.mark.parametrize("t_star", [0.25, 0.5, 0.8])
@pytest.mark.parametrize("k_early", [0.0, 1.0])
def test_jump_t_is_where_the_field_becomes_stiff(t_star, k_early):
    d = 6
    field, k = stiff_after(t_star, k_early, d=d)
    a0 = torch.randn(50, d, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    profile = autotune.path_profile(field, a0, K)
    t = torch.tensor(profile["t"], dtype=torch.float64)
    assert profile["t"] == [i / K for i in range(K)]
    # exact estimator = the analytic norm |k(t)| sqrt(d), for every frame and t
    expected = (k(t).abs() * math.sqrt(d))[:, None].expand(K, 50)
    assert torch.allclose(profile["jacobian"], expected, rtol=1e-12, atol=1e-12)
    level = profile["jacobian"].mean(1).tolist()
    choice = autotune.choose_jump_t(profile["t"], level, ratio=2.0, early_t=0.1)
    # the last grid time before t_star: t_star to grid resolution, and never inside the stiff part
    assert t_star - 1 / K <= choice["jump_t"] < t_star
    assert choice["clamped"] is None and choice["first_exceed_t"] == pytest.approx(math.ceil(t_star * K) / K)
    assert choice["reference"] == pytest.approx(k_early * math.sqrt(d))
    # Hutchinson is exact for a multiple of the identity (||J u||^2 = k^2 d for a +-1 vector u)
    hutch = autotune.path_profile(field, a0, K, estimator="hutchinson", probes=2)
    assert torch.allclose(hutch["jacobian"], expected, rtol=1e-12, atol=1e-12)


def test_jump_t_is_clamped_to_the_window():
    t = [i / K for i in range(K)]
    flat = autotune.choose_jump_t(t, [3.0] * K, t_min=0.05, t_max=0.5)
    assert flat["jump_t"] == 0.5 and flat["clamped"] == "t_max" and flat["first_exceed_t"] is None
    steep = autotune.choose_jump_t(t, [1.0 + 100 * x for x in t], early_t=0.0, t_min=0.25, t_max=0.9)
    assert steep["jump_t"] == 0.25 and steep["clamped"] == "t_min" and steep["first_exceed_t"] == 1 / K
    # the ideal field towards one action, ||J|| = sqrt(D) / (1 - t): ratio 2 jumps near the paper's 0.5
    ideal = autotune.choose_jump_t(t, [math.sqrt(6) / (1 - x) for x in t], ratio=2.0, early_t=0.1)
    assert 0.48 <= ideal["jump_t"] <= 0.53
    with pytest.raises(ValueError, match="ratio must be > 1"):
        autotune.choose_jump_t(t, [1.0] * K, ratio=1.0)
    with pytest.raises(ValueError, match="need 0 < t_min < t_max < 1"):
        autotune.choose_jump_t(t, [1.0] * K, t_min=0.6, t_max=0.4)


def test_jacobian_estimator_on_linear_and_network_fields():
    g = torch.Generator().manual_seed(1)
    rows, d = 7, 5
    mats = torch.randn(rows, d, d, generator=g, dtype=torch.float64)  # a different matrix per row

    def linear(a, t):
        return torch.einsum("mij,mj->mi", mats, a) * (1 + t[:, None]) + 3.0

    a = torch.randn(rows, d, generator=g, dtype=torch.float64)
    t = torch.linspace(0, 1, rows, dtype=torch.float64)
    exact = autotune.jacobian_frobenius(linear, a, t)
    assert torch.allclose(exact, mats.flatten(1).norm(dim=1) * (1 + t), rtol=1e-12)
    hutch = autotune.jacobian_frobenius(linear, a, t, "hutchinson", probes=4000, generator=torch.Generator().manual_seed(2))
    assert torch.allclose(hutch, exact, rtol=0.05)
    # a real velocity network: the same as torch.func.jacrev of each row's own function
    torch.manual_seed(0)
    net = VelocityNetwork(4, d, [16, 16], [32, 32], activation="tanh").double().requires_grad_(False)
    state = torch.randn(rows, 4, dtype=torch.float64)
    feat = net.encode_obs(state)
    got = autotune.jacobian_frobenius(lambda x, s: net.velocity(x, s, feat), a, t)
    for i in range(rows):
        jac = torch.func.jacrev(lambda x: net.velocity(x[None], t[i : i + 1], feat[i : i + 1])[0])(a[i])
        assert got[i].item() == pytest.approx(jac.norm().item(), rel=1e-10)


def test_n_rule_on_a_known_error_table():
    table = {1: 1.0, 2: 0.3, 4: 0.101, 8: 0.1, 16: 0.1005, 32: 0.1002, 64: 0.1001}
    assert autotune.choose_n(table, 0.02) == 4
    assert autotune.choose_n(table, 0.0) == 8
    assert autotune.choose_n(table, 5.0) == 2
    assert autotune.choose_n({64: 0.2, 4: 0.2 * 1.019, 2: 0.2 * 1.021}, 0.02) == 4  # key order does not matter
    with pytest.raises(ValueError, match="tolerance must be >= 0"):
        autotune.choose_n(table, -0.1)


def test_sample_errors_and_error_rule_on_an_exact_field():
    # v = g - a: one step 0 -> 1 lands on g; the dense-jump solver leaves the error
    # e_N = jump_t (1 - jump_t / (N - 1))^(N - 1) (a0 - g), so its MSE is known for every N.
    gen = torch.Generator().manual_seed(3)
    goal, a0 = torch.randn(40, 3, generator=gen, dtype=torch.float64), torch.randn(40, 3, generator=gen, dtype=torch.float64)
    integrate = autotune.euler_integrator(lambda a, t: goal - a)
    errors = autotune.sample_errors(integrate, a0, goal, [1, 2, 4, 16], 0.5)
    base = float((a0 - goal).pow(2).mean())
    assert errors[1] == pytest.approx(0.0, abs=1e-24)
    for n in (2, 4, 16):
        assert errors[n] == pytest.approx((0.5 * (1 - 0.5 / (n - 1)) ** (n - 1)) ** 2 * base, rel=1e-10)
    assert autotune.choose_n(errors, 0.02) == 1
    # the factor grows with jump_t near 0, so the lowest candidate has the lowest error
    rule = autotune.choose_jump_t_by_error(integrate, a0, goal, [0.1, 0.3, 0.5, 0.9], [1, 2, 4])
    assert rule["jump_t"] == 0.1 and set(rule["errors"][0.1]) == {2, 4}
    with pytest.raises(ValueError, match="needs an N >= 2"):
        autotune.choose_jump_t_by_error(integrate, a0, goal, [0.5], [1])


# --- djfm-tune end to end ------------------------------------------------------------------------------
def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A djfm policy trained here (its own loss, AdamW) on episodes 0-1 of a tiny dataset, saved with
    processors holding those episodes' stats; episode 2 is the held-out one."""
    from lerobot_djfm.analysis.heldout import dataset_keys, load_frames

    base = tmp_path_factory.mktemp("tune")
    root = make_tiny_dataset(base / "data", n_episodes=3, episode_len=20)
    frames, episodes = load_frames(root, "local/djfm_tiny", dataset_keys(root, "local/djfm_tiny"))
    train = episodes < 2
    state, action = frames["observation.state"][train], frames["action"][train]
    cfg = DenseJumpFlowConfig(device="cpu", obs_encoder_dims=(32, 32), velocity_dims=(64, 64))
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(state.shape[1],))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(action.shape[1],))}
    stats = {"observation.state": {"mean": state.mean(0), "std": state.std(0, unbiased=False)},
             "action": {"mean": action.mean(0), "std": action.std(0, unbiased=False)}}
    torch.manual_seed(0)
    policy = DenseJumpFlowPolicy(cfg)
    pre, post = make_djfm_pre_post_processors(cfg, stats)
    batch = pre({"observation.state": state, "action": action})
    opt = torch.optim.AdamW(policy.get_optim_params(), lr=3e-3)
    policy.train()
    first = None
    for _ in range(300):
        loss, _ = policy.forward(batch)
        first = first if first is not None else loss.item()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < 0.5 * first  # it really trained
    ckpt = base / "ckpt" / "pretrained_model"
    for obj in (policy, pre, post):
        obj.save_pretrained(ckpt)
    return root, ckpt


def _args(root, repo_id, out, *extra):
    return ["--dataset-root", str(root), "--repo-id", repo_id, "--heldout-episodes", "1", "--out", str(out), *extra]


def test_djfm_tune_on_a_trained_checkpoint(trained, tmp_path, capsys):
    root, source = trained
    ckpt = tmp_path / "pretrained_model"
    shutil.copytree(source, ckpt)
    original = (ckpt / "config.json").read_bytes()

    # --dry-run: outputs, and not one byte of the checkpoint changes
    before = _digest(ckpt)
    assert main([str(ckpt), *_args(root, "local/djfm_tiny", tmp_path / "dry"), "--dry-run"]) == 0
    assert _digest(ckpt) == before and not (ckpt / "config.json.orig").exists()
    dry = json.loads((tmp_path / "dry" / "tune.json").read_text())
    assert dry["written"] is None and (tmp_path / "dry" / "tune.png").stat().st_size > 10_000

    assert main([str(ckpt), *_args(root, "local/djfm_tiny", tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "tune.json").read_text())
    chosen = summary["chosen"]
    assert chosen == dry["chosen"]  # same seed, same data: the dry run predicted what gets written
    assert summary["heldout_episodes"] == [2] and summary["heldout_frames"] == 20 and summary["action_dim"] == 3
    assert len(summary["profile"]) == K and [e["n"] for e in summary["errors"]] == [1, 2, 4, 8, 16, 32, 64]
    assert summary["previous"] == {"solver": "dense_jump", "jump_t": 0.5, "num_inference_steps": 4}
    # the choices follow the documented rules from the recorded numbers
    rule = summary["jacobian_rule"]
    assert 0.05 <= chosen["jump_t"] <= 0.95 and chosen["jump_t"] == rule["jump_t"]
    level = [r["jacobian_mean"] for r in summary["profile"]]
    assert all(x <= rule["threshold"] for r, x in zip(summary["profile"], level) if r["t"] <= chosen["jump_t"])
    assert rule["threshold"] == pytest.approx(2.0 * sum(level[:7]) / 7)  # t <= 0.1: 0, 1/64, .., 6/64
    errors = {e["n"]: e["mse"] for e in summary["errors"]}
    assert chosen["num_inference_steps"] == min(n for n, e in errors.items() if e <= 1.02 * min(errors.values()))
    assert all(r["jacobian_mean"] > 0 and r["path_change_mean"] >= 0 for r in summary["profile"])

    config = json.loads((ckpt / "config.json").read_text())
    assert (config["solver"], config["jump_t"], config["num_inference_steps"]) == (
        "dense_jump", chosen["jump_t"], chosen["num_inference_steps"])
    assert (ckpt / "config.json.orig").read_bytes() == original
    assert not list(ckpt.glob("*.tmp"))
    # it loads and acts with the new values: N velocity calls on the tuned grid
    policy = DenseJumpFlowPolicy.from_pretrained(ckpt)
    cfg = policy.config
    assert (cfg.solver, cfg.jump_t, cfg.num_inference_steps) == ("dense_jump", chosen["jump_t"], chosen["num_inference_steps"])
    obs = policy.preprocessor({"observation.state": torch.randn(4, 5, generator=torch.Generator().manual_seed(5))})
    noise = torch.randn(4, 3, generator=torch.Generator().manual_seed(6))
    acted = policy.predict_action_chunk(obs, noise=noise)[:, 0]
    with torch.no_grad():
        feat = policy.model.encode_obs(obs["observation.state"])
        grid = dense_jump_grid(chosen["num_inference_steps"], chosen["jump_t"])
        expected = euler_integrate(lambda a, t: policy.model.velocity(a, t, feat), noise, grid)
    assert torch.allclose(acted, expected, atol=1e-5)

    # a second run keeps the first backup (the pre-tune config), not the tuned one
    assert main([str(ckpt), *_args(root, "local/djfm_tiny", tmp_path / "out2"), "--tolerance", "0.5"]) == 0
    assert (ckpt / "config.json.orig").read_bytes() == original
    again = json.loads((tmp_path / "out2" / "tune.json").read_text())
    assert again["previous"]["num_inference_steps"] == chosen["num_inference_steps"]
    assert again["chosen"]["num_inference_steps"] <= chosen["num_inference_steps"]
    assert json.loads((ckpt / "config.json").read_text())["num_inference_steps"] == again["chosen"]["num_inference_steps"]
    out = capsys.readouterr().out
    assert f"jump_t = {chosen['jump_t']:g}, num_inference_steps = {chosen['num_inference_steps']}" in out


@pytest.mark.parametrize("noise_scale", [0.0, 0.5])
def test_djfm_tune_measures_the_start_noise_the_policy_acts_from(trained, tmp_path, noise_scale):
    # a checkpoint with noise_scale != 1 acts from noise_scale x N(0, I): the held-out error table
    # must be that of the actions predict_action_chunk returns, not of N(0, I) starts
    from lerobot_djfm.analysis.heldout import dataset_keys, load_frames, normalised_frames

    root, source = trained
    ckpt = tmp_path / "pretrained_model"
    shutil.copytree(source, ckpt)
    config = json.loads((ckpt / "config.json").read_text())
    (ckpt / "config.json").write_text(json.dumps({**config, "noise_scale": noise_scale}))
    assert main([str(ckpt), *_args(root, "local/djfm_tiny", tmp_path / "out"), "--n-values", "1", "2", "4",
                 "--seed", "3", "--dry-run"]) == 0
    summary = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert summary["noise_scale"] == noise_scale

    policy = DenseJumpFlowPolicy.from_pretrained(ckpt)
    frames, episodes = load_frames(root, "local/djfm_tiny", dataset_keys(root, "local/djfm_tiny"))
    state, target = normalised_frames(policy, frames, episodes == 2)
    noise = torch.randn(target.shape, generator=torch.Generator().manual_seed(3))
    policy.config.jump_t = summary["chosen"]["jump_t"]
    for row in summary["errors"]:
        policy.config.num_inference_steps = row["n"]
        acted = policy.predict_action_chunk({"observation.state": state}, noise=noise)[:, 0]
        assert row["mse"] == pytest.approx(float((acted.double() - target.double()).pow(2).mean()), rel=1e-5)
    if noise_scale == 0.0:  # every start is the origin: one action per state whatever the noise
        assert torch.equal(acted, policy.predict_action_chunk({"observation.state": state}, noise=-noise)[:, 0])


def test_djfm_tune_on_an_exactly_known_field(tmp_path):
    # v = g(o) - a_t exactly: ||dv/da||_F = sqrt(2) for every t (never stiffer), so the jacobian rule
    # runs to --t-max (the last 1/64 grid time below it); one step 0 -> 1 is exact, so N = 1; the
    # error rule's best jump is the earliest candidate (see test_sample_errors_and_error_rule...).
    weights, bias, states, actions = affine_dataset(tmp_path / "data")
    ckpt = known_field_checkpoint(tmp_path / "field", weights, bias, states, actions)
    assert main([str(ckpt), *_args(tmp_path / "data", "local/affine", tmp_path / "out"), "--t-max", "0.7"]) == 0
    summary = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert all(r["jacobian_mean"] == pytest.approx(math.sqrt(2), rel=1e-5) for r in summary["profile"])
    assert summary["chosen"] == {"solver": "dense_jump", "jump_t": 44 / 64, "num_inference_steps": 1}
    assert summary["jacobian_rule"]["clamped"] == "t_max"
    assert main([str(ckpt), *_args(tmp_path / "data", "local/affine", tmp_path / "err"), "--method", "error",
                 "--n-values", "1", "2", "4", "--jacobian", "hutchinson", "--probes", "2", "--dry-run"]) == 0
    summary = json.loads((tmp_path / "err" / "tune.json").read_text())
    assert summary["chosen"] == {"solver": "dense_jump", "jump_t": 0.05, "num_inference_steps": 1}
    assert [s["jump_t"] for s in summary["error_rule"]["scores"]][:2] == [0.05, 0.1]
    assert json.loads((ckpt / "config.json").read_text())["jump_t"] == 44 / 64  # the dry run left it


def test_djfm_tune_refuses_bad_input(trained, tmp_path, capsys):
    weights, bias, states, actions = affine_dataset(tmp_path / "data")
    ckpt = known_field_checkpoint(tmp_path / "field", weights, bias, states, actions)
    common = _args(tmp_path / "data", "local/affine", tmp_path / "out")

    def refused(args, code, message):
        if code == 2:
            with pytest.raises(SystemExit) as exit_info:
                main(args)
            assert exit_info.value.code == 2
        else:
            assert main(args) == code
        err = capsys.readouterr().err
        assert message in err, err

    for flags, message in [
        (["--ratio", "0.5"], "--ratio must be > 1 (a stiffness increase over the early part), got 0.5"),
        (["--t-min", "0.9", "--t-max", "0.5"], "--t-min and --t-max must satisfy 0 < t-min < t-max < 1, got 0.9 and 0.5"),
        (["--early-t", "0.99"], "--early-t must be in [0, --t-max=0.95), got 0.99"),
        (["--n-values", "0", "4"], "--n-values must be distinct integers >= 1, got [0, 4]"),
        (["--tolerance", "-0.1"], "--tolerance must be >= 0 (relative to the best N's error), got -0.1"),
        (["--method", "error", "--n-values", "1"], "--method error needs an N >= 2 in --n-values"),
        (["--path-steps", "2"], "--path-steps must be an integer >= 4, got 2"),
        (["--method", "newton"], "argument --method: invalid choice: 'newton'"),
    ]:
        refused([str(ckpt), *common, *flags], 2, message)
    refused([str(tmp_path / "nowhere"), *common], 1, f"checkpoint folder {tmp_path / 'nowhere'} does not exist")
    refused([str(ckpt), *_args(tmp_path / "data", "local/affine", tmp_path / "out", "--heldout-episodes", "3")], 1,
            "--heldout-episodes must be in [1, 2] for a dataset of 3 episodes, got 3")
    # a checkpoint for other data (5-dim state) on this dataset (4-dim state); one trained on the held-out episode
    refused([str(trained[1]), *common], 1, f"'observation.state' has 4 values per frame in local/affine but 5 in {trained[1]}")
    (ckpt / "train_config.json").write_text(json.dumps({"dataset": {"root": str(tmp_path / "data"), "episodes": [0, 1, 2]}}))
    refused([str(ckpt), *common], 1, "was trained on held-out episodes [2]")
    (ckpt / "train_config.json").unlink()
    text = (ckpt / "config.json").read_text()
    (ckpt / "config.json").write_text(text.replace('"type": "djfm"', '"type": "act"', 1))
    refused([str(ckpt), *common], 1, "is a 'act' checkpoint; djfm-tune tunes the solver of a 'djfm' checkpoint")
    (ckpt / "config.json").write_text(text)
    (ckpt / "policy_preprocessor.json").rename(ckpt / "moved.json")
    refused([str(ckpt), *common], 1, "lacks policy_preprocessor.json: expected a djfm pretrained_model folder")
    assert not (ckpt / "config.json.orig").exists() and not (tmp_path / "out").exists()


def test_console_script_is_installed():
    from importlib.metadata import entry_points

    scripts = {ep.name: ep.value for ep in entry_points(group="console_scripts")}
    assert scripts.get("djfm-tune") == "lerobot_djfm.analysis.tune_cli:main"
