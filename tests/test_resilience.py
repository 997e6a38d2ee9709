"""Interrupted runs resume exactly; a non-finite loss stops training without touching the last checkpoint.

All through the real `lerobot-train` (subprocesses, a real SIGTERM), plus the policy-level pieces
(step count, step-keyed training noise, the NaN/inf guards) on their own.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from safetensors.torch import load_file

from helpers import cli_env, make_tiny_dataset, run_cli
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy

STEPS, HALF = 400, 200
# epoch = 140 frames / batch 4 = 35 steps: the kill lands mid-epoch 5 (step 200 = 5 x 35 + 25), past epoch 0,
# where LeRobot 0.6.1's own sampler would resume with epoch 0's order (docs/reliability.md, row 60)
EPISODES, EPISODE_LEN = 4, 35


def train_args(root: Path, out: Path, steps: int = STEPS) -> list[str]:
    return [
        "lerobot-train", "--policy.type=djfm", "--dataset.repo_id=local/djfm_tiny", f"--dataset.root={root}",
        f"--steps={steps}", "--batch_size=4", "--num_workers=0", "--log_freq=100", f"--save_freq={HALF}",
        f"--output_dir={out}", "--policy.device=cpu", "--seed=3",
        # A real LR schedule, so that a scheduler that did not resume would show in the weights.
        "--use_policy_training_preset=false", "--optimizer.type=adamw", "--optimizer.lr=1e-3",
        "--scheduler.type=cosine_annealing_with_warmup", "--scheduler.num_warmup_steps=100",
    ]


def tree_hashes(directory: Path) -> dict[str, str]:
    """sha256 of every file under `directory` (symlinks by target), keyed by relative path."""
    out = {}
    for path in sorted(directory.rglob("*")):
        rel = str(path.relative_to(directory))
        if path.is_symlink():
            out[rel] = "-> " + os.readlink(path)
        elif path.is_file():
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run A straight to STEPS; run B SIGTERM-ed after its HALF checkpoint, then resumed to STEPS."""
    tmp = tmp_path_factory.mktemp("resume")
    root = make_tiny_dataset(tmp / "data", n_episodes=EPISODES, episode_len=EPISODE_LEN)
    run_a, run_b = tmp / "A", tmp / "B"
    run_cli(train_args(root, run_a), tmp)

    exe = Path(sys.executable).parent / "lerobot-train"
    log = (tmp / "B_first.log").open("w")
    proc = subprocess.Popen([str(exe), *train_args(root, run_b)[1:]], env=cli_env(tmp), stdout=log, stderr=log)
    last = run_b / "checkpoints" / "last"
    deadline = time.monotonic() + 300
    # `last` moves only once the HALF checkpoint is completely written: then interrupt, as a scheduler would.
    while proc.poll() is None and time.monotonic() < deadline:
        if last.is_symlink() and os.readlink(last) == f"{HALF:06d}":
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.005)
    rc = proc.wait(timeout=60)
    log.close()
    assert rc == -signal.SIGTERM, f"run B was not killed mid-way (exit {rc}):\n{(tmp / 'B_first.log').read_text()[-3000:]}"
    assert sorted(p.name for p in (run_b / "checkpoints").iterdir()) == [f"{HALF:06d}", "last"]

    resumed = run_cli(
        ["lerobot-train", f"--config_path={last}/pretrained_model/train_config.json", "--resume=true"], tmp
    )
    return {"tmp": tmp, "root": root, "A": run_a, "B": run_b, "resume_log": resumed.stdout + resumed.stderr}


@pytest.mark.slow
def test_sigterm_then_resume_reaches_the_same_final_step_and_weights(runs):
    final = f"{STEPS:06d}"
    ckpt_a, ckpt_b = runs["A"] / "checkpoints" / final, runs["B"] / "checkpoints" / final
    assert os.readlink(runs["B"] / "checkpoints" / "last") == final
    assert "Resuming data order at epoch 5, sample 100" in runs["resume_log"]  # (200 - 5 x 35) steps x batch 4
    for ckpt in (ckpt_a, ckpt_b):
        assert json.loads((ckpt / "training_state" / "training_step.json").read_text())["step"] == STEPS

    weights_a = load_file(ckpt_a / "pretrained_model" / "model.safetensors")
    weights_b = load_file(ckpt_b / "pretrained_model" / "model.safetensors")
    assert weights_a.keys() == weights_b.keys()
    max_diff = max((weights_a[k] - weights_b[k]).abs().max().item() for k in weights_a)
    moved = max((weights_a[k] - load_file(runs["A"] / "checkpoints" / f"{HALF:06d}" / "pretrained_model" /
                 "model.safetensors")[k]).abs().max().item() for k in weights_a)
    print(f"max |A - B| over the weights: {max_diff:.3g} (the second half moved them by up to {moved:.3g})")
    assert moved > 1e-3  # the comparison is not vacuous: the resumed half really trained
    assert max_diff <= 1e-6

    # Optimizer moments and the LR schedule resumed too (not just the weights by luck).
    optim_a = load_file(ckpt_a / "training_state" / "optimizer_state.safetensors")
    optim_b = load_file(ckpt_b / "training_state" / "optimizer_state.safetensors")
    assert optim_a.keys() == optim_b.keys()
    assert max((optim_a[k].double() - optim_b[k].double()).abs().max().item() for k in optim_a) <= 1e-6
    sched = "scheduler_state.json"
    assert json.loads((ckpt_a / "training_state" / sched).read_text()) == json.loads(
        (ckpt_b / "training_state" / sched).read_text()
    )

    # The resumed checkpoint loads and acts.
    policy = DenseJumpFlowPolicy.from_pretrained(ckpt_b / "pretrained_model")
    action = policy.postprocessor(policy.select_action(policy.preprocessor({"observation.state": torch.zeros(5)})))
    assert action.shape == (1, 3) and torch.isfinite(action).all()


@pytest.mark.slow
def test_non_finite_loss_stops_training_naming_the_step_and_keeps_the_last_checkpoint(runs, tmp_path):
    """Resume run A on data whose actions overflow float32 once normalised: step 401 must refuse."""
    import shutil

    run = tmp_path / "A"
    shutil.copytree(runs["A"], run, symlinks=True)
    config = run / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
    cfg = json.loads(config.read_text())
    cfg["output_dir"] = str(run)
    config.write_text(json.dumps(cfg, indent=4))
    bad_root = make_tiny_dataset(tmp_path / "bad", n_episodes=2, episode_len=10)
    _scale_actions(bad_root, 3.0e38)  # finite float32, but (a - mean) / std with std < 1 is inf

    before = tree_hashes(run / "checkpoints")
    exe = Path(sys.executable).parent / "lerobot-train"
    proc = subprocess.run(
        [str(exe), f"--config_path={config}", "--resume=true", f"--steps={STEPS + 50}", f"--dataset.root={bad_root}"],
        env=cli_env(tmp_path), capture_output=True, text=True, timeout=600,
    )
    output = proc.stdout + proc.stderr
    assert proc.returncode != 0, output[-3000:]
    assert re.search(rf"djfm: non-finite training loss \((nan|inf)\) at optimizer step {STEPS + 1}:", output), output[-3000:]
    assert "the normalised batch has NaN/inf in ['action']" in output
    assert "the last checkpoint written is unchanged" in output
    assert tree_hashes(run / "checkpoints") == before  # same files, same bytes, `last` unmoved


def _scale_actions(root: Path, value: float) -> None:
    """Rewrites every action of a LeRobotDataset's parquet files to `value` (stats.json untouched)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((root / "data").rglob("*.parquet"))
    assert files
    for file in files:
        table = pq.read_table(file)
        actions = np.full((table.num_rows, len(table.column("action")[0])), value, dtype=np.float32)
        column = pa.array(list(actions), type=table.schema.field("action").type)
        pq.write_table(table.set_column(table.schema.get_field_index("action"), "action", column), file)


# --- the policy-level pieces -----------------------------------------------------------------------
def make_policy(**kw) -> DenseJumpFlowPolicy:
    cfg = DenseJumpFlowConfig(
        device="cpu",
        input_features={"observation.state": PolicyFeature(FeatureType.STATE, (5,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (3,))},
        obs_encoder_dims=(16,),
        velocity_dims=(32,),
        **kw,
    )
    return DenseJumpFlowPolicy(cfg)


def batch(n: int = 8, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {"observation.state": torch.randn(n, 5, generator=g), "action": torch.randn(n, 3, generator=g)}


def test_training_noise_after_update_is_keyed_by_step_not_by_the_global_rng():
    torch.manual_seed(0)
    policy = make_policy()
    policy.train()
    policy.update()
    b = batch()
    torch.manual_seed(0)
    reference = policy.forward(b)[0].item()
    for draws in (1, 7):  # e.g. a DataLoader iterator taking its base seed, only in one of two runs
        torch.manual_seed(0)
        torch.rand(draws)
        policy._forwards_in_step = 0
        assert policy.forward(b)[0].item() == reference
    before = torch.get_rng_state()
    policy.forward(b)
    assert torch.equal(before, torch.get_rng_state())  # the keyed draws leave the global RNG alone
    # A second forward in the same step, and the next step, draw new noise.
    assert policy.forward(b)[0].item() != reference
    policy.update()
    assert policy.forward(b)[0].item() != reference


def test_without_update_forward_still_uses_torchs_global_rng():
    policy = make_policy()
    policy.train()
    b = batch()
    torch.manual_seed(5)
    first = policy.forward(b)[0].item()
    torch.manual_seed(5)
    assert policy.forward(b)[0].item() == first
    torch.manual_seed(6)
    assert policy.forward(b)[0].item() != first


def test_checkpoint_step_is_restored_on_load(tmp_path):
    policy = make_policy()
    for _ in range(3):
        policy.update()
    ckpt = tmp_path / "000003"
    policy.save_pretrained(ckpt / "pretrained_model")
    (ckpt / "training_state").mkdir()
    (ckpt / "training_state" / "training_step.json").write_text(json.dumps({"step": 3}))
    loaded = DenseJumpFlowPolicy.from_pretrained(ckpt / "pretrained_model", load_processors=False)
    assert loaded._optimizer_steps == 3 and loaded._step_keyed_noise
    # The resumed policy draws what the uninterrupted one draws at the same step.
    policy.train(), loaded.train()
    assert policy.forward(batch())[0].item() == loaded.forward(batch())[0].item()
    # Outside a LeRobot checkpoint layout nothing is restored.
    policy.save_pretrained(tmp_path / "plain")
    plain = DenseJumpFlowPolicy.from_pretrained(tmp_path / "plain", load_processors=False)
    assert plain._optimizer_steps == 0 and not plain._step_keyed_noise


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_loss_raises_naming_the_step_before_any_update(bad):
    policy = make_policy()
    policy.train()
    for _ in range(4):
        policy.update()
    b = batch()
    b["observation.state"][2, 1] = bad
    weights = [p.detach().clone() for p in policy.parameters()]
    with pytest.raises(FloatingPointError, match=r"non-finite training loss \(.*\) at optimizer step 5: "
                       r"the normalised batch has NaN/inf in \['observation.state'\]"):
        policy.forward(b)
    assert all(torch.equal(w, p) for w, p in zip(weights, policy.parameters(), strict=True))
    policy.eval()  # an eval-loss forward reports, it does not stop training
    loss, info = policy.forward(b)
    assert not torch.isfinite(loss) and set(info) == {"loss"}


def test_loss_overflow_with_finite_inputs_is_named():
    policy = make_policy()
    policy.train()
    b = batch()
    b["action"][0] = 3.0e38  # finite, but its squared error overflows
    with pytest.raises(FloatingPointError, match=r"at optimizer step 1: the inputs and weights are finite"):
        policy.forward(b)


def test_nan_weights_are_never_saved(tmp_path):
    policy = make_policy()
    policy.save_pretrained(tmp_path / "good")
    with torch.no_grad():
        policy.model.velocity_mlp[0].weight[0, 0] = float("nan")
    with pytest.raises(FloatingPointError, match=r"refusing to save NaN/inf weights .*model.velocity_mlp.0.weight"):
        policy.save_pretrained(tmp_path / "bad")
    assert not (tmp_path / "bad" / "model.safetensors").exists()


def test_forward_logs_the_same_keys_in_every_case():
    """DDP reduces the logged dict collectively: the keys may not depend on the batch or the mode."""
    policy = make_policy(chunk_size=3, n_action_steps=1)
    padded = {"observation.state": torch.randn(4, 5), "action": torch.randn(4, 3, 3),
              "action_is_pad": torch.tensor([[False, False, True]] * 4)}
    all_padded = {**padded, "action_is_pad": torch.ones(4, 3, dtype=torch.bool)}
    unpadded = {k: v for k, v in padded.items() if k != "action_is_pad"}
    keys = set()
    for mode in ("train", "eval"):
        getattr(policy, mode)()
        for b in (padded, all_padded, unpadded):
            for reduction in ("mean", "none"):
                keys.add(tuple(sorted(policy.forward(b, reduction=reduction)[1])))
        policy.update()
    assert keys == {("loss",)}


LEROBOT_RESUME_BUG = pytest.mark.xfail(strict=True, reason=(
    "LeRobot 0.6.1: the resumed EpisodeAwareSampler epoch is reset to 0 by accelerate's "
    "DataLoaderShard.__iter__ (set_epoch(self.iteration) with iteration=0 in a new process), so a run "
    "resumed after epoch 0 replays epoch 0's permutation from the saved offset; see docs/reliability.md"))


@pytest.mark.parametrize("sampler_kind", [pytest.param("lerobot", marks=LEROBOT_RESUME_BUG), "djfm_vectorised"])
def test_resumed_data_order_continues_the_saved_epoch(sampler_kind):
    """lerobot-train's resume path for the sampler, as it builds and wraps it (no Accelerator needed)."""
    from accelerate.data_loader import prepare_data_loader
    from lerobot.datasets import EpisodeAwareSampler, compute_sampler_state

    from lerobot_djfm import fast_data

    cls = EpisodeAwareSampler if sampler_kind == "lerobot" else fast_data._fast_sampler_class()
    starts, ends, batch_size, step = [0, 20, 40], [20, 40, 60], 8, 20  # step 20 = epoch 2, sample 32

    def loader(state=None):
        sampler = cls(starts, ends, shuffle=True, seed=3)
        if state is not None:
            sampler.load_state_dict(state)
        dl = torch.utils.data.DataLoader(list(range(60)), batch_size=batch_size, sampler=sampler)
        return prepare_data_loader(dl, device=torch.device("cpu"), num_processes=1, process_index=0,
                                   put_on_device=False)

    straight = iter(_cycle(loader()))
    expected = [next(straight).tolist() for _ in range(step + 12)][step:]  # into the epoch after the resumed one
    resumed = iter(_cycle(loader(compute_sampler_state(step, 60, batch_size, 1))))
    assert [next(resumed).tolist() for _ in range(12)] == expected


def _cycle(iterable):
    while True:
        yield from iterable
