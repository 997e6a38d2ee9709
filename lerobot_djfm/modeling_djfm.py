"""DenseJumpFlowPolicy: flow-matching loss and sampling, thin over `flow/` and the network.

Inputs arrive normalised (the preprocessor's job) and actions leave normalised (the postprocessor
unnormalises them); this module only sees the model's space.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import time
from pathlib import Path

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from safetensors import safe_open
from safetensors.torch import load_file, save_file
from torch import Tensor

from lerobot_djfm.configuration_djfm import DenseJumpFlowConfig
from lerobot_djfm.flow.prediction import squared_error
from lerobot_djfm.flow.shortcut import shortcut_rows, shortcut_target, shortcut_times
from lerobot_djfm.flow.time_grids import make_time_grid
from lerobot_djfm.flow.time_sampling import sample_time
from lerobot_djfm.flow.warm_start import scale_grid, shifted_chunk, warm_start_point
from lerobot_djfm.hub import make_model_card
from lerobot_djfm.policy_common import StateOnlyPolicyMixin, make_network

logger = logging.getLogger(__name__)


class DenseJumpFlowPolicy(StateOnlyPolicyMixin, PreTrainedPolicy):
    """Flow matching with a Beta(alpha, alpha) time sampler and a dense-jump solver (FM-DJbeta)."""

    config_class = DenseJumpFlowConfig
    name = "djfm"

    def __init__(self, config: DenseJumpFlowConfig, dataset_stats=None, **kwargs):
        # `make_policy` passes dataset_stats / dataset_meta; normalisation lives in the processors.
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = make_network(config)
        self._init_ema()  # with ema_decay: `model` is the average that acts, `raw_model` is trained
        # Optimizer steps taken, counted by `update()` (lerobot-train calls it after every step) and
        # restored from a LeRobot checkpoint's training_state on load: names the step in the
        # non-finite-loss error and keys the training noise (see `_training_draws`).
        self._optimizer_steps = 0
        self._step_keyed_noise = False
        self._forwards_in_step = 0
        _guard_gloo_teardown()
        self.reset()

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, **kwargs):
        """As `StateOnlyPolicyMixin.from_pretrained`, plus two things lerobot-train relies on.

        * Fine-tuning (`--policy.path=CKPT` on another dataset): the checkpoint's state/action
          shapes are compared with the dataset's (and the config's) first, and a mismatch is named.
        * Integrity: a model.safetensors written by djfm records a SHA-256 of its tensors; a file
          whose tensors no longer match it (flipped or overwritten bytes, which the safetensors
          format itself cannot notice) is refused instead of acting with corrupted weights.
        * Resuming (`--resume=true`): when the directory is `<checkpoint>/pretrained_model`, the
          optimizer step in `<checkpoint>/training_state/training_step.json` is restored.
        """
        _check_checkpoint_features(pretrained_name_or_path, kwargs.get("config"), kwargs.get("dataset_meta"))
        _verify_weights_digest(Path(pretrained_name_or_path) / WEIGHTS_FILE)
        policy = super().from_pretrained(pretrained_name_or_path, **kwargs)
        step = _checkpoint_training_step(Path(pretrained_name_or_path))
        if step is not None:
            policy._optimizer_steps = step
            policy._step_keyed_noise = True
        return policy

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: counts it (cheap, no tensor work) and
        updates the EMA of the weights when there is one."""
        self._update_ema()
        self._optimizer_steps += 1
        self._step_keyed_noise = True
        self._forwards_in_step = 0

    def reset(self) -> None:
        """As the mixin's, and forgets the last chunk a warm start would begin from (`warm_start_t`)."""
        super().reset()
        self._last_chunk: Tensor | None = None

    def _save_pretrained(self, save_directory: Path, state_dict: dict[str, Tensor] | None = None) -> None:
        """Refuses to write NaN/inf weights (lerobot-train's checkpoints, save_pretrained, push_to_hub).

        The loss check in `forward` stops training at the first non-finite loss, before its update;
        this is the last line for weights that went non-finite with a finite loss (e.g. overflowing
        gradients): lerobot-train raises here, before `checkpoints/last` is moved, so the last
        checkpoint stays the last good one.
        """
        tensors = state_dict if state_dict is not None else dict(self.named_parameters())
        bad = [name for name, value in tensors.items() if value.is_floating_point() and not torch.isfinite(value).all()]
        if bad:
            raise FloatingPointError(
                f"djfm: refusing to save NaN/inf weights to {save_directory} (after optimizer step "
                f"{self._optimizer_steps}; parameters {bad}). The previous checkpoint is unchanged; lower "
                "--policy.optimizer_lr and check the dataset for extreme values."
            )
        super()._save_pretrained(save_directory, state_dict=state_dict)
        _record_weights_digest(Path(save_directory) / WEIGHTS_FILE)

    def model_card(self, **kwargs):
        """djfm's model card (see `hub.make_model_card`); pushed by `push_to_hub` and lerobot-train."""
        return make_model_card(self.config, **kwargs)

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Conditional flow-matching loss: regress v(a_t, t, o) onto a1 - a0 along a_t = (1-t) a0 + t a1
        (with prediction="action", the network's predicted action onto a1, with "residual" its v + a_t
        onto a1 - a0 + a_t; `loss_space` picks the space the error is measured in). With
        shortcut_fraction, the batch's last rows regress one step of size D onto two half steps."""
        batch = _checked_batch(self.config, batch, self._dtype(), with_action=True)
        state = self._state(batch)
        a1 = self._flat_actions(batch)
        a0, t, obs_noise, dropout_seed, shortcut_uniforms = self._training_draws(a1, state)
        state = self._with_obs_noise(state, obs_noise)
        cfg = self.config
        network = self._loss_network()
        n_sc = 0 if shortcut_uniforms is None else shortcut_rows(a1.shape[0], cfg.shortcut_fraction)
        n_fm = a1.shape[0] - n_sc  # the first n_fm rows are flow matching, the rest consistency rows
        step = None
        if n_sc:
            t_sc, step_sc = shortcut_times(shortcut_uniforms[..., n_fm:, :], cfg.shortcut_max_steps)
            t = torch.cat([t[..., :n_fm], t_sc], dim=-1)
            step = torch.cat([torch.zeros_like(t[..., :n_fm]), step_sc], dim=-1)
        a_t = (1.0 - t[..., None]) * a0 + t[..., None] * a1  # an ensemble's draws have a leading K axis
        with _seeded_rng(dropout_seed, a1.device):  # dropout masks: step-keyed too (None: torch's RNG)
            output = network(a_t, t, state, step)
            if n_sc:
                state_sc = state[n_fm:]
                with torch.no_grad():  # the target: two half steps of the network itself
                    target_sc = shortcut_target(
                        lambda x, tt, d: network(x, tt, state_sc, d),
                        a_t[..., n_fm:, :], t_sc, step_sc, cfg.shortcut_max_steps,
                    )
        error = squared_error(
            cfg.prediction, cfg.loss_space, output[..., :n_fm, :], a0[..., :n_fm, :], a1[:n_fm], t[..., :n_fm]
        )
        if n_sc:
            error = torch.cat([error, (output[..., n_fm:, :] - target_sc) ** 2], dim=-2)
        if error.ndim == 3:  # (K, B, A): the ensemble's loss is the mean of its members'
            error = error.mean(0)
        loss, info = self._reduce_loss(error, batch, reduction)
        if self.training and not math.isfinite(info["loss"]):
            raise FloatingPointError(self._non_finite_loss_message(info["loss"], batch))
        return loss, info

    def _dtype(self) -> torch.dtype:
        # = next(self.parameters()).dtype (the obs encoder's first weight is the first parameter), read
        # directly: the generator walks every submodule, ~25 us per call, a sixth of an N=4 action.
        encoder = getattr(self.model, "obs_encoder", None)  # an ensemble's are its members'
        first = encoder._modules.get("0") if encoder is not None else None
        weight = getattr(first, "weight", None)
        return weight.dtype if isinstance(weight, Tensor) else next(self.parameters()).dtype

    def _training_draws(
        self, a1: Tensor, state: Tensor | None = None
    ) -> tuple[Tensor, Tensor, Tensor | None, int | None, Tensor | None]:
        """The random draws of one loss evaluation: the noise a0 ~ N(0, I), the times t, the
        observation noise N(0, I) of `state`'s shape (with `obs_noise_std` > 0 in training, given
        `state`; else None), the seed of the network's dropout masks (None: torch's RNG) and, with
        shortcut_fraction > 0, uniforms (..., B, 2) for the consistency rows' step and time (else
        None). An ensemble of K draws a0 (K, B, A), t (K, B) and the uniforms (K, B, 2): each member
        its own; the state noise is shared.

        Under lerobot-train (once `update()` has counted a step, or a checkpoint's step was
        restored), the draws are a pure function of (torch's seed, optimizer step, rank): they do
        not depend on how many numbers other code took from torch's global RNG. That makes a run
        resumed from a checkpoint draw exactly what the uninterrupted run drew (torch's DataLoader
        takes one number from the global RNG whenever an iterator starts, which a resumed run does
        mid-epoch and an uninterrupted run does not), and gives each DDP rank its own noise
        (accelerate seeds every rank alike). Otherwise (plain `forward` calls, eval) they come from
        torch's global RNG as usual. The observation noise and the shortcut uniforms are drawn last
        and the dropout masks from a seed of their own, so a0 and t are the same with these options
        or without them.
        """
        cfg = self.config
        k = cfg.ensemble_size
        shape = a1.shape if k == 1 else torch.Size((k, *a1.shape))  # K = 1 draws exactly what one network always did
        with_obs = state is not None and self.training and cfg.obs_noise_std > 0.0
        sc_shape = (*shape[:-1], 2) if cfg.shortcut_fraction > 0.0 else None
        if not (self.training and self._step_keyed_noise):
            a0 = torch.randn(shape, dtype=a1.dtype, device=a1.device)
            t = sample_time(cfg.time_sampling, shape[:-1].numel(), alpha=cfg.beta_alpha, device=a1.device, dtype=a1.dtype)
            obs = torch.randn_like(state) if with_obs else None
            sc = torch.rand(sc_shape, dtype=a1.dtype, device=a1.device) if sc_shape else None
            return a0, t.reshape(shape[:-1]), obs, None, sc
        key = (torch.initial_seed(), self._optimizer_steps, self._forwards_in_step, _rank())
        self._forwards_in_step += 1  # a second forward in the same step (no update() between) draws anew
        with torch.random.fork_rng(devices=[]):  # CPU generator only; restored on exit
            torch.random.default_generator.manual_seed(_mix_seed(*key))
            a0 = torch.randn(shape, dtype=a1.dtype)
            t = sample_time(cfg.time_sampling, shape[:-1].numel(), alpha=cfg.beta_alpha, device="cpu", dtype=a1.dtype)
            t = t.reshape(shape[:-1])
            obs = torch.randn(state.shape, dtype=state.dtype) if with_obs else None
            sc = torch.rand(sc_shape, dtype=a1.dtype) if sc_shape else None
        obs = obs.to(state.device, non_blocking=True) if obs is not None else None
        sc = sc.to(a1.device, non_blocking=True) if sc is not None else None
        dropout_seed = _mix_seed(*key, 1) if cfg.dropout > 0.0 else None
        return a0.to(a1.device, non_blocking=True), t.to(a1.device, non_blocking=True), obs, dropout_seed, sc

    def _non_finite_loss_message(self, value: float, batch: dict[str, Tensor]) -> str:
        inputs = [*self.config.state_keys, ACTION]
        bad = [key for key in inputs if key in batch and not torch.isfinite(batch[key]).all()]
        if bad:
            cause = (
                f"the normalised batch has NaN/inf in {bad}: the dataset holds NaN/inf or values so large "
                "that normalising them overflows float32, or its stats (std = 0, NaN) are broken"
            )
        elif any(not torch.isfinite(p).all() for p in self.parameters()):
            cause = "the weights are NaN/inf (the previous steps diverged)"
        else:
            cause = (
                "the inputs and weights are finite, so the loss itself overflowed float32: the dataset has "
                "extreme values after normalisation"
            )
        return (
            f"djfm: non-finite training loss ({value}) at optimizer step {self._optimizer_steps + 1}"
            f"{_rank_note()}: {cause}. Training stopped before this step's update, so no NaN/inf weights "
            "were applied or saved and the last checkpoint written is unchanged. Check the dataset "
            "(and its meta/stats.json) for NaN/inf or extreme values."
        )

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], noise: Tensor | None = None, **kwargs) -> Tensor:
        """Integrates the learned field from noise_scale x `noise` (t=0) to actions (t=1): (B, chunk_size, A).

        With warm_start_t > 0, every call after the first since `reset()` starts at t = warm_start_t,
        toward the last call's chunk (flow/warm_start.py).
        """
        if self.training:  # eval() walks every submodule: ~50 us per call at batch 1 (no layer here depends on it)
            self.eval()
        cfg = self.config
        batch = _checked_batch(cfg, batch, self._dtype(), with_action=False)
        state = self._state(batch)
        batch_size = state.shape[0]
        noise = self._start_noise(state, noise)
        if cfg.noise_scale != 1.0:
            noise = noise * cfg.noise_scale
        obs_feature = self.model.encode_obs(state)  # once per action, not once per velocity call
        grid = make_time_grid(cfg.solver, cfg.num_inference_steps, cfg.jump_t)
        start = noise
        if cfg.warm_start_t > 0.0 and self._last_chunk is not None:
            guess = self._warm_start_guess(batch_size)
            start = warm_start_point(guess, noise, cfg.warm_start_t)
            grid = scale_grid(grid, cfg.warm_start_t)
        # = euler_integrate(lambda a, t: self.model.velocity(a, t, obs_feature), start, grid), with the
        # step-invariant parts of the first velocity layer computed once (networks.VelocityNetwork.integrate)
        actions = self.model.integrate(start, obs_feature, grid, sized=cfg.shortcut_solver)
        chunk = actions.reshape(batch_size, cfg.chunk_size, cfg.action_dim)
        if cfg.warm_start_t > 0.0:
            self._last_chunk = chunk.clone()
        return chunk

    def _warm_start_guess(self, batch_size: int) -> Tensor:
        """The last chunk moved on by the n_action_steps executed since, flat (B, chunk_size x A)."""
        last = self._last_chunk
        if last.shape[0] != batch_size:
            raise ValueError(
                f"warm_start_t > 0 starts from the last prediction's actions, which were for a batch of "
                f"{last.shape[0]}, but this batch has {batch_size}: call policy.reset() when a new episode "
                "(or a new set of envs) starts"
            )
        return shifted_chunk(last, self.config.n_action_steps).reshape(batch_size, -1)


def _checkpoint_training_step(pretrained_dir: Path) -> int | None:
    """The step of a LeRobot checkpoint `<ckpt>/pretrained_model` (None outside that layout).

    Also reads the other training_state files: a damaged one only matters to `--resume=true`
    (evaluating or fine-tuning the weights does not need it), so it is a warning naming the file
    and the way out, where LeRobot's resume would fail with a bare safetensors/JSON error.
    """
    state_dir = pretrained_dir.parent / "training_state"
    step_file = state_dir / "training_step.json"
    if not step_file.is_file():
        return None
    damaged = []
    step = None
    try:
        step = int(json.loads(step_file.read_text())["step"])
    except (ValueError, KeyError, TypeError) as err:
        damaged.append(f"{step_file.name} ({err!r})")
    for file in sorted(state_dir.glob("*.safetensors")):
        try:
            load_file(str(file))
        except Exception as err:  # noqa: BLE001 - any unreadable file is the same user error
            damaged.append(f"{file.name} ({err})")
    if damaged:
        logger.warning(
            "djfm: %s holds damaged files: %s. --resume=true from this checkpoint will fail; resume from "
            "an earlier one (its pretrained_model/train_config.json) instead. The weights themselves are usable.",
            state_dir, "; ".join(damaged),
        )
    return step


WEIGHTS_FILE = "model.safetensors"
DIGEST_KEY = "djfm_weights_sha256"


def _weights_digest(tensors: dict[str, Tensor]) -> str:
    """SHA-256 over every tensor's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        value = tensors[name].detach().cpu().contiguous()
        digest.update(f"{name}|{value.dtype}|{tuple(value.shape)}|".encode())
        digest.update(value.view(torch.uint8).numpy().tobytes() if value.numel() else b"")
    return digest.hexdigest()


def _record_weights_digest(path: Path) -> None:
    """Rewrites `path` (atomically) with the digest of its own tensors in the safetensors metadata."""
    with safe_open(str(path), framework="pt") as f:
        metadata = dict(f.metadata() or {})
    tensors = load_file(str(path))
    metadata[DIGEST_KEY] = _weights_digest(tensors)
    tmp = path.with_name(path.name + ".tmp")
    save_file(tensors, str(tmp), metadata=metadata)
    os.replace(tmp, path)


def _verify_weights_digest(path: Path) -> None:
    """Raises if a local model.safetensors no longer holds the tensors its recorded digest describes."""
    if not path.is_file():
        return  # a Hub id (the Hub checks its own hashes) or a missing file (LeRobot's error)
    try:
        with safe_open(str(path), framework="pt") as f:
            expected = (f.metadata() or {}).get(DIGEST_KEY)
        if expected is None:
            return  # written before djfm recorded digests, or by another tool
        actual = _weights_digest(load_file(str(path)))
    except Exception as err:  # noqa: BLE001 - any unreadable file is the same user error
        raise ValueError(
            f"{path.name} in {path.parent} is truncated or corrupted ({err}); re-copy or re-download the checkpoint"
        ) from err
    if actual != expected:
        raise ValueError(
            f"{path.name} in {path.parent} is corrupted: its tensors' SHA-256 is {actual[:16]}..., but {expected[:16]}... was "
            "recorded when it was saved (bytes changed on disk or in transfer); re-copy or re-download "
            "the checkpoint"
        )


_MASK64 = (1 << 64) - 1


def _mix_seed(*parts: int) -> int:
    """A 63-bit seed from integers (splitmix64 finaliser over each part): distinct keys, unrelated streams."""
    x = 0x9E3779B97F4A7C15
    for part in parts:
        x = (x ^ (int(part) & _MASK64)) & _MASK64
        x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
        x ^= x >> 31
    return x >> 1


def _guard_gloo_teardown() -> None:
    """Works around a PyTorch gloo deadlock at the end of CPU multi-process lerobot-train runs.

    When `train()` returns, the DDP Reducer drops the last reference to the ProcessGroupGloo, whose
    destructor joins its worker threads while holding the GIL. A worker still freeing a finished
    collective's tensors needs the GIL, so both wait forever (seen once in ~10 two-process runs:
    after "End of training", with the checkpoint written). Releasing the GIL briefly right after
    `destroy_process_group` (which lerobot-train calls through accelerate's `end_training`) lets
    the workers finish first. Installed only in a process that builds a djfm policy while a gloo
    process group is up; costs 50 ms once per run. NCCL (GPU) runs are not affected.
    """
    dist = torch.distributed
    if not (dist.is_available() and dist.is_initialized()) or dist.get_backend() != "gloo":
        return
    original = dist.destroy_process_group
    if getattr(original, "_djfm_gloo_guard", False):
        return

    def destroy_process_group(*args, **kwargs):
        result = original(*args, **kwargs)
        time.sleep(0.05)  # releases the GIL: gloo workers finish freeing their last work items
        return result

    destroy_process_group._djfm_gloo_guard = True
    destroy_process_group.__wrapped__ = original
    destroy_process_group.__doc__ = original.__doc__
    dist.destroy_process_group = destroy_process_group


@contextlib.contextmanager
def _seeded_rng(seed: int | None, device: torch.device):
    """Runs the block with torch's CPU generator (and `device`'s, if CUDA) seeded with `seed`, and
    restores both after it; `seed` None runs it on torch's RNG as it is. Other devices' generators
    are left alone (their dropout masks then come from their own RNG)."""
    if seed is None:
        yield
        return
    cuda = device.type == "cuda"
    index = (device.index if device.index is not None else torch.cuda.current_device()) if cuda else None
    with torch.random.fork_rng(devices=[index] if cuda else [], device_type="cuda"):
        torch.random.default_generator.manual_seed(seed)
        if cuda:
            torch.cuda.default_generators[index].manual_seed(seed)
        yield


def _rank() -> int:
    dist = torch.distributed
    return dist.get_rank() if dist.is_available() and dist.is_initialized() else 0


def _rank_note() -> str:
    dist = torch.distributed
    if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
        return f" on rank {dist.get_rank()} of {dist.get_world_size()}"
    return ""


def _checked_batch(cfg: DenseJumpFlowConfig, batch: dict[str, Tensor], dtype: torch.dtype, *, with_action: bool):
    """The batch with its state/action inputs checked against the policy's features.

    Refuses a last dimension that differs from what the policy was built for (naming both), and
    casts other dtypes (float64 from numpy, float16, integers) to the weights' dtype, as
    LeRobot's env observation path does, instead of failing inside a matmul.
    """
    keys = [*cfg.state_keys, ACTION] if with_action else cfg.state_keys
    cast = {}
    for key in keys:
        feature = (cfg.output_features if key == ACTION else cfg.input_features)[key]
        value = batch.get(key)
        if value is None:
            raise KeyError(f"djfm needs '{key}' in the batch (its config's features); got keys {sorted(batch)}")
        if not isinstance(value, Tensor):
            raise TypeError(f"'{key}' must be a torch.Tensor, got {type(value).__name__} (use torch.as_tensor)")
        if value.ndim == 0 or value.shape[-1] != feature.shape[0]:
            raise ValueError(
                f"'{key}' has shape {tuple(value.shape)} but this djfm policy was built for {feature.shape[0]} "
                f"values per step (its config's features): the data or env does not match the one the policy "
                "was trained on"
            )
        if value.dtype != dtype:
            if value.dtype == torch.bool or value.is_complex():
                raise TypeError(f"'{key}' must hold real numbers, got a {value.dtype} tensor")
            cast[key] = value.to(dtype)
    return {**batch, **cast} if cast else batch


def _feature_shapes(features) -> dict[str, tuple[int, ...]]:
    """{key: shape} from PolicyFeature objects, dataset-meta feature dicts or config.json dicts."""
    shapes = {}
    for key, ft in (features or {}).items():
        shape = ft.get("shape") if isinstance(ft, dict) else getattr(ft, "shape", None)
        if shape is not None:
            shapes[key] = tuple(int(d) for d in shape)
    return shapes


def _check_checkpoint_features(path, config, dataset_meta) -> None:
    """Fine-tuning guard: the checkpoint's state/action shapes must be the dataset's and the config's."""
    config_file = Path(path) / "config.json"
    if not config_file.is_file():
        return  # a Hub id, or no config: LeRobot's loader reports what is missing
    try:
        saved = json.loads(config_file.read_text())
        trained = {**_feature_shapes(saved.get("input_features")), **_feature_shapes(saved.get("output_features"))}
    except (json.JSONDecodeError, AttributeError, TypeError, ValueError):
        return  # the loader gives the clear error for an invalid config.json
    keys = [k for k in trained if k == ACTION or k.startswith("observation.")]
    problems = []
    if dataset_meta is not None:
        data = _feature_shapes(getattr(dataset_meta, "features", None))
        for key in keys:
            # a key the dataset lacks may come through --rename_map: checked per batch in forward
            if key in data and data[key] != trained[key]:
                problems.append(f"'{key}' is {data[key]} in the dataset but {trained[key]} in the checkpoint")
    if config is not None and not problems:
        current = {**_feature_shapes(config.input_features), **_feature_shapes(config.output_features)}
        for key in keys:
            if key in current and current[key] != trained[key]:
                problems.append(f"'{key}' is {current[key]} in the config but {trained[key]} in the checkpoint")
    if problems:
        raise ValueError(
            f"the checkpoint {path} does not fit this data: {'; '.join(problems)}. Fine-tuning needs the "
            "state and action layout the checkpoint was trained on; for a different layout train from "
            "scratch (--policy.type=djfm) or map keys with --rename_map"
        )
