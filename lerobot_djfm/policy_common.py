"""What the plugin's two state-only policy types share: `djfm` and its Diffusion baseline `djfm_ddpm`.

Config side (`StateOnlyConfig`, a PreTrainedConfig dataclass base): the network, chunking,
optimizer, training-recipe (dropout, layer norm, observation noise, EMA, LR schedule, temporal
ensembling) and training-speed fields with their validation, the state and action features, the
optimizer and scheduler presets and delta indices; each policy type adds its own fields and checks
them in `check_own_fields`. Policy side (`StateOnlyPolicyMixin`): the network and its EMA copy, the
state concatenation and observation noise, the action queue or temporal ensemble, strict loading
with the saved processors, and the Hub push with a model card.
"""

from __future__ import annotations

import copy
import json
import logging
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from tempfile import TemporaryDirectory

import torch
from draccus.utils import ParsingError
from huggingface_hub import HfApi
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.optim.schedulers import (
    ConstantWithWarmupSchedulerConfig,
    CosineDecayWithWarmupSchedulerConfig,
    LRSchedulerConfig,
)
from lerobot.policies.act.modeling_act import ACTTemporalEnsembler
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from safetensors import SafetensorError
from torch import Tensor

from lerobot_djfm.checks import is_int, is_real
from lerobot_djfm.ema import check_ema_decay, ema_decay_at, ema_update_
from lerobot_djfm.hub import load_eval_results, load_processors_for
from lerobot_djfm.networks import VelocityEnsemble, VelocityNetwork
from lerobot_djfm.optim import FusedAdamWConfig

ACTIVATIONS = ("relu", "gelu", "silu", "mish", "tanh")
TIME_EMBEDDINGS = ("scalar", "sinusoidal")
SCHEDULERS = ("none", "cosine", "constant_with_warmup")
STATE_KEYS = (OBS_STATE, OBS_ENV_STATE)

logger = logging.getLogger(__name__)


def check_dims(name: str, dims) -> tuple[int, ...]:
    dims = tuple(dims)
    if not dims or any(not is_int(d) or d < 1 for d in dims):
        raise ValueError(f"{name} must be a non-empty list of positive layer widths, e.g. [256, 256]; got {list(dims)}")
    return dims


def check_choice(name: str, value: str, valid: tuple[str, ...]) -> None:
    if value not in valid:
        raise ValueError(f"unknown {name} {value!r}; valid: {', '.join(valid)}")


def check_positive(name: str, value, *, allow_zero: bool = False) -> None:
    ok = is_real(value) and (value >= 0 if allow_zero else value > 0)
    bound = ">= 0" if allow_zero else "> 0"
    if not ok:
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")


class DjfmConfigError(ParsingError):
    """An invalid config value met while draccus builds the config (CLI or config.json).

    draccus turns a ValueError raised while it instantiates a config into "Couldn't instantiate
    class DenseJumpFlowConfig using the given arguments.", and `lerobot-train --policy.type=djfm`
    prints only that line. A ParsingError passes through with its text, so the user sees which
    field is wrong and why. Built directly in Python, the config raises a plain ValueError.
    """


def _built_by_draccus(depth: int = 6) -> bool:
    """True when the config is being instantiated by draccus's decoder (a few frames up)."""
    frame = sys._getframe(2)
    for _ in range(depth):
        if frame is None:
            return False
        if frame.f_globals.get("__name__", "").startswith("draccus."):
            return True
        frame = frame.f_back
    return False


@dataclass
class StateOnlyConfig(PreTrainedConfig):
    """What a state-only MLP policy config holds whatever its generative model (djfm, djfm_ddpm).

    Subclasses register a policy type, add their own fields and validate them in `check_own_fields`.
    """

    # Network: an observation encoder MLP, then an MLP on [noisy action chunk, time, obs feature].
    obs_encoder_dims: tuple[int, ...] = (128, 128)
    velocity_dims: tuple[int, ...] = (256, 256)
    activation: str = "relu"
    # How t enters the MLP: the raw scalar, or a sinusoidal embedding of `time_embedding_dim`.
    time_embedding: str = "scalar"
    time_embedding_dim: int = 32
    # Regularisation beyond the paper (off by default: the paper's plain MLPs): Dropout(p) after every
    # hidden activation (training only; the identity in eval and inference), and LayerNorm after every
    # hidden Linear, before its activation. Both apply to the obs encoder and the velocity MLP. Under
    # lerobot-train djfm draws the dropout masks from its step-keyed seed, so a resumed run is exact.
    dropout: float = 0.0
    layer_norm: bool = False
    # Std of Gaussian noise added to the (normalised) state in training only (0 = off, the paper): a
    # smoothness prior on the policy. Never in eval or inference. djfm draws it with its step-keyed
    # training noise, so a resumed run draws exactly what the uninterrupted one did.
    obs_noise_std: float = 0.0

    # Action chunking: predict `chunk_size` actions per inference, execute the first `n_action_steps`.
    chunk_size: int = 1
    n_action_steps: int = 1
    # Temporal ensembling (ACT's, None = off): predict a chunk at every step and execute the weighted
    # average of every prediction made for the current step, weights exp(-coeff x i) with i = 0 for
    # the oldest (0 = uniform, > 0 favours older predictions; ACT uses 0.01). Needs n_action_steps = 1.
    # An inference choice: override it at eval time (--policy.temporal_ensemble_coeff=0.01).
    temporal_ensemble_coeff: float | None = None

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # Exponential moving average of the weights (None = off, the paper). After every optimizer step
    # the averaged copy moves towards the trained weights with decay min(ema_decay, (1+k)/(10+k))
    # (lerobot_djfm/ema.py); inference and evaluation use the average. Checkpoints hold both (the
    # average as `model.*`, the trained weights as `raw_model.*`), so --resume=true continues exactly.
    ema_decay: float | None = None

    # Optimizer preset (the paper: AdamW, lr 1e-4; the rest are torch / LeRobot defaults).
    optimizer_lr: float = 1e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 1e-2
    optimizer_grad_clip_norm: float = 10.0
    # Weight decay (AdamW's, decoupled) is `optimizer_weight_decay` above: 0.01 is torch's AdamW
    # default, which the paper does not change; an ablation knob (--policy.optimizer_weight_decay=0).

    # Learning-rate schedule, built by LeRobot from `get_scheduler_preset` (the paper: "none", a
    # constant optimizer_lr). "cosine" is LeRobot's cosine_decay_with_warmup: a linear warm-up from
    # lr / (W + 1) over `scheduler_warmup_steps` W, and a cosine from optimizer_lr at step 0 down to
    # `scheduler_min_lr` at step `scheduler_decay_steps` D (held after it; the warm-up replaces the
    # cosine's first W steps). D = None decays over the run's --steps exactly. A D larger than --steps
    # is LeRobot's auto-scaling case: W and D are both scaled by steps / D, so the schedule still
    # completes. "constant_with_warmup" is LeRobot's: lr x step / W for the first W steps (0 at step
    # 0), then optimizer_lr. Only with lerobot-train's default --use_policy_training_preset=true.
    scheduler: str = "none"
    scheduler_warmup_steps: int = 0
    scheduler_decay_steps: int | None = None
    scheduler_min_lr: float = 0.0

    # A user's local training should not try to reach the Hub unless asked.
    push_to_hub: bool = False

    # --- Training speed (lerobot-train only: no effect on the model, checkpoints or inference) ---
    # Serve training frames from tensors read once, a batch per gather, instead of LeRobotDataset's
    # per-sample reads: the same samples, keys, dtypes, delta-timestamp chunks, padding and shuffling
    # (LeRobot's own sampler). See lerobot_djfm/fast_data.py and docs/performance.md. Datasets with
    # images, videos or language columns, or larger than `in_memory_max_gb`, use LeRobot's reader.
    in_memory_dataset: bool = True
    in_memory_max_gb: float = 4.0

    def __post_init__(self):
        super().__post_init__()
        try:
            self.check_shared_fields()
            self.check_own_fields()
        except ValueError as err:
            if _built_by_draccus():
                raise DjfmConfigError(str(err)) from err
            raise

    def check_own_fields(self) -> None:
        """Validates the subclass's own fields (raise ValueError naming the value and what is allowed)."""

    def check_shared_fields(self) -> None:
        """Validates (and normalises to tuples) the fields every state-only config has."""
        self.obs_encoder_dims = check_dims("obs_encoder_dims", self.obs_encoder_dims)
        self.velocity_dims = check_dims("velocity_dims", self.velocity_dims)
        check_choice("activation", self.activation, ACTIVATIONS)
        check_choice("time_embedding", self.time_embedding, TIME_EMBEDDINGS)
        if not is_int(self.time_embedding_dim) or self.time_embedding_dim < 2 or self.time_embedding_dim % 2:
            raise ValueError(f"time_embedding_dim must be an even integer >= 2, got {self.time_embedding_dim!r}")
        if not is_real(self.dropout) or not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be a number in [0, 1) (0 = off, the paper), got {self.dropout!r}")
        if not isinstance(self.layer_norm, bool):
            raise ValueError(f"layer_norm must be true or false, got {self.layer_norm!r}")
        check_positive("obs_noise_std", self.obs_noise_std, allow_zero=True)
        check_ema_decay(self.ema_decay)
        for name in ("chunk_size", "n_action_steps"):
            value = getattr(self, name)
            if not is_int(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.n_action_steps > self.chunk_size:
            raise ValueError(
                f"n_action_steps ({self.n_action_steps}) cannot exceed chunk_size ({self.chunk_size}): "
                "only chunk_size actions are predicted per inference"
            )
        if self.temporal_ensemble_coeff is not None:
            if not is_real(self.temporal_ensemble_coeff):
                raise ValueError(
                    f"temporal_ensemble_coeff must be a finite number (e.g. 0.01), or null for no ensembling; "
                    f"got {self.temporal_ensemble_coeff!r}"
                )
            if self.n_action_steps != 1:
                raise ValueError(
                    f"temporal_ensemble_coeff needs n_action_steps = 1 (a chunk is predicted at every step and "
                    f"averaged with the earlier chunks' predictions for that step), got n_action_steps = "
                    f"{self.n_action_steps}; set --policy.n_action_steps=1 or temporal_ensemble_coeff=null"
                )
        if self.n_obs_steps != 1:
            raise ValueError(
                f"{self.type} conditions on the current observation only: n_obs_steps must be 1, got {self.n_obs_steps}"
            )
        check_positive("optimizer_lr", self.optimizer_lr)
        check_positive("optimizer_eps", self.optimizer_eps)
        check_positive("optimizer_weight_decay", self.optimizer_weight_decay, allow_zero=True)
        check_positive("optimizer_grad_clip_norm", self.optimizer_grad_clip_norm)
        self.check_scheduler_fields()
        betas = tuple(self.optimizer_betas)
        if len(betas) != 2 or not all(is_real(b) and 0.0 <= b < 1.0 for b in betas):
            raise ValueError(f"optimizer_betas must be two numbers in [0, 1), got {list(betas)}")
        self.optimizer_betas = betas
        if not isinstance(self.in_memory_dataset, bool):
            raise ValueError(f"in_memory_dataset must be true or false, got {self.in_memory_dataset!r}")
        check_positive("in_memory_max_gb", self.in_memory_max_gb)

    def check_scheduler_fields(self) -> None:
        check_choice("scheduler", self.scheduler, SCHEDULERS)
        warmup, decay, min_lr = self.scheduler_warmup_steps, self.scheduler_decay_steps, self.scheduler_min_lr
        if not is_int(warmup) or warmup < 0:
            raise ValueError(f"scheduler_warmup_steps must be an integer >= 0, got {warmup!r}")
        if decay is not None and (not is_int(decay) or decay < 1):
            raise ValueError(f"scheduler_decay_steps must be an integer >= 1, or null for the run's --steps; got {decay!r}")
        if not is_real(min_lr) or not 0.0 <= min_lr <= self.optimizer_lr:
            raise ValueError(
                f"scheduler_min_lr must be a number in [0, optimizer_lr = {self.optimizer_lr}], got {min_lr!r}"
            )
        # A field the chosen schedule ignores is refused (a forgotten --policy.scheduler=cosine).
        unused = {
            "none": {"scheduler_warmup_steps": warmup != 0, "scheduler_decay_steps": decay is not None,
                     "scheduler_min_lr": min_lr != 0.0},
            "constant_with_warmup": {"scheduler_decay_steps": decay is not None, "scheduler_min_lr": min_lr != 0.0},
            "cosine": {},
        }[self.scheduler]
        for name, is_set in unused.items():
            if is_set:
                raise ValueError(
                    f"{name}={getattr(self, name)!r} has no effect with scheduler={self.scheduler!r}: "
                    f"it applies to {'cosine' if name != 'scheduler_warmup_steps' else 'cosine and constant_with_warmup'}"
                )
        if self.scheduler == "cosine" and decay is not None and warmup >= decay:
            raise ValueError(
                f"scheduler_warmup_steps ({warmup}) must be smaller than scheduler_decay_steps ({decay})"
            )

    @property
    def state_keys(self) -> list[str]:
        """The state inputs the policy concatenates, in a fixed order."""
        return [key for key in STATE_KEYS if key in (self.input_features or {})]

    @property
    def state_dim(self) -> int:
        return sum(self.input_features[key].shape[0] for key in self.state_keys)

    @property
    def action_dim(self) -> int:
        return self.output_features[ACTION].shape[0]

    def validate_features(self) -> None:
        """State-only: a 1-D state (and/or environment state) input and a 1-D action output."""
        name = self.type
        features = self.input_features or {}
        images = [key for key, ft in features.items() if ft.type is FeatureType.VISUAL]
        if images:
            raise ValueError(f"{name} is a state-only policy; remove the image inputs {images} (e.g. with a rename map)")
        if not self.state_keys:
            raise ValueError(
                f"{name} needs an '{OBS_STATE}' or '{OBS_ENV_STATE}' input feature; got {sorted(features)}"
            )
        for key in self.state_keys:
            if len(features[key].shape) != 1:
                raise ValueError(f"input '{key}' must be 1-D, got shape {tuple(features[key].shape)}")
        action = (self.output_features or {}).get(ACTION)
        if action is None:
            raise ValueError(f"{name} needs an '{ACTION}' output feature; got {sorted(self.output_features or {})}")
        if len(action.shape) != 1:
            raise ValueError(f"'{ACTION}' must be 1-D, got shape {tuple(action.shape)}")

    def get_optimizer_preset(self) -> FusedAdamWConfig:
        return FusedAdamWConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> LRSchedulerConfig | None:
        """The LR schedule lerobot-train builds (with --steps) and saves in train_config.json."""
        if self.scheduler == "constant_with_warmup":
            return ConstantWithWarmupSchedulerConfig(num_warmup_steps=self.scheduler_warmup_steps)
        if self.scheduler == "cosine":
            common = dict(
                num_warmup_steps=self.scheduler_warmup_steps, peak_lr=self.optimizer_lr, decay_lr=self.scheduler_min_lr
            )
            if self.scheduler_decay_steps is None:
                return CosineDecayToRunEndSchedulerConfig(**common)
            return CosineDecayWithWarmupSchedulerConfig(num_decay_steps=self.scheduler_decay_steps, **common)
        return None

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list[int] | None:
        # Horizon 1 needs no delta timestamps: the dataset returns the current action, (B, A).
        return None if self.chunk_size == 1 else list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None


@LRSchedulerConfig.register_subclass("djfm_cosine_decay_with_warmup")
@dataclass
class CosineDecayToRunEndSchedulerConfig(LRSchedulerConfig):
    """LeRobot's cosine_decay_with_warmup with its decay length set to the run's --steps.

    LeRobot builds a scheduler with `build(optimizer, num_training_steps=cfg.steps)`; this fills in
    `num_decay_steps = num_training_steps` and builds LeRobot's own CosineDecayWithWarmupSchedulerConfig
    (same LambdaLR, same state_dict), so --steps can change without editing the schedule. Registered
    with LeRobot's scheduler choices, so a train_config.json holding it resumes (`--resume=true`).
    """

    num_warmup_steps: int = 0
    peak_lr: float = 1e-4
    decay_lr: float = 0.0

    def build(self, optimizer, num_training_steps: int):
        if self.num_warmup_steps >= num_training_steps:
            raise ValueError(
                f"scheduler_warmup_steps ({self.num_warmup_steps}) must be smaller than the run's --steps "
                f"({num_training_steps}), over which the cosine decays (scheduler_decay_steps = null)"
            )
        return CosineDecayWithWarmupSchedulerConfig(
            num_warmup_steps=self.num_warmup_steps,
            num_decay_steps=num_training_steps,
            peak_lr=self.peak_lr,
            decay_lr=self.decay_lr,
        ).build(optimizer, num_training_steps)


def make_network(config) -> VelocityNetwork | VelocityEnsemble:
    """The paper's MLP on [noisy action chunk, time, obs feature]: djfm reads its output as a
    velocity (or the clean action, with prediction="action"), djfm_ddpm as the noise epsilon.
    With `ensemble_size` K > 1 (djfm), K of them, initialised one after the other (member 0 has
    the init a single network would have)."""
    members = [
        VelocityNetwork(
            state_dim=config.state_dim,
            flat_action_dim=config.chunk_size * config.action_dim,
            obs_encoder_dims=config.obs_encoder_dims,
            velocity_dims=config.velocity_dims,
            activation=config.activation,
            time_embedding=config.time_embedding,
            time_embedding_dim=config.time_embedding_dim,
            dropout=config.dropout,
            layer_norm=config.layer_norm,
            prediction=getattr(config, "prediction", "velocity"),
            step_conditioned=getattr(config, "shortcut_fraction", 0.0) > 0,
        )
        for _ in range(getattr(config, "ensemble_size", 1))
    ]
    # one network keeps the plain keys (`model.obs_encoder.0.weight`): every checkpoint before ensembles
    return members[0] if len(members) == 1 else VelocityEnsemble(members)


def _ema_load_pre_hook(module, state_dict, prefix, *args) -> None:
    """Lets a checkpoint saved with the other ema_decay setting load (load_state_dict pre-hook).

    A checkpoint without an EMA into a policy with one: the averaged and trained copies both start
    from its weights (a fresh average, warm-up from step 0). A checkpoint with an EMA into a policy
    without: its averaged weights (the ones it acted with) load; its trained copy is not used.
    """
    raw, model = prefix + "raw_model.", prefix + "model."
    has_raw = any(key.startswith(raw) for key in state_dict)
    if module.config.ema_decay is not None and not has_raw:
        if not any(key.startswith(model) for key in state_dict):
            return  # not a policy state dict: let load_state_dict report what is missing
        for key in [k for k in state_dict if k.startswith(model)]:
            state_dict[raw + key[len(model):]] = state_dict[key]
        state_dict.setdefault(prefix + "ema_step", torch.zeros(1, dtype=torch.long))
        logger.info("%s: the checkpoint has no EMA; the average starts from its weights", module.name)
    elif module.config.ema_decay is None and has_raw:
        for key in [k for k in state_dict if k.startswith(raw) or k == prefix + "ema_step"]:
            del state_dict[key]
        logger.info("%s: ema_decay is null: loading the checkpoint's averaged weights, not its trained copy", module.name)


class StateOnlyPolicyMixin:
    """Policy behaviour shared by djfm and djfm_ddpm; put it before PreTrainedPolicy in the bases.

    The class using it has `self.config` (a StateOnlyConfig) and `self.model` (from
    `make_network`), and defines `forward`, `predict_action_chunk` and `model_card`.
    """

    @classmethod
    def from_pretrained(
        cls,
        pretrained_name_or_path: str | Path,
        *,
        strict: bool = True,
        load_processors: bool = True,
        **kwargs,
    ):
        """As LeRobot's, with two guards against a policy that looks fine and is not.

        Strict by default: weights that do not fit the config are refused with the tensors named,
        instead of leaving layers at random init. With `load_processors`, the saved pre/post
        processors (normalisation stats) are loaded onto `policy.preprocessor` / `policy.postprocessor`,
        and a checkpoint without them is refused rather than acting unnormalised.
        """
        try:
            policy = super().from_pretrained(pretrained_name_or_path, strict=strict, **kwargs)
        except SafetensorError as err:
            raise ValueError(
                f"model.safetensors in {pretrained_name_or_path} is truncated or corrupted ({err}); "
                "re-copy or re-download the checkpoint"
            ) from err
        except json.JSONDecodeError as err:
            raise ValueError(f"config.json in {pretrained_name_or_path} is not valid JSON ({err})") from err
        except RuntimeError as err:
            if "size mismatch" in str(err) or "Missing key" in str(err) or "Unexpected key" in str(err):
                raise ValueError(
                    f"the weights in {pretrained_name_or_path} do not match its {cls.name} config "
                    f"(layer widths, chunk_size, time_embedding or state/action shapes differ): {err}"
                ) from err
            raise
        if load_processors:
            policy.preprocessor, policy.postprocessor = load_processors_for(
                policy.config, pretrained_name_or_path, revision=kwargs.get("revision")
            )
        return policy

    def push_to_hub(
        self,
        repo_id: str,
        *,
        preprocessor=None,
        postprocessor=None,
        eval_info=None,
        dataset_repo_id: str | None = None,
        commit_message: str | None = None,
        private: bool | None = None,
        token: str | None = None,
        branch: str | None = None,
        **kwargs,
    ) -> str:
        """Pushes config, weights, both processors and a model card in one commit.

        Processors default to the ones loaded by `from_pretrained`; `eval_info` (a lerobot-eval
        eval_info.json path or dict) adds a results table to the card.
        """
        preprocessor = preprocessor if preprocessor is not None else getattr(self, "preprocessor", None)
        postprocessor = postprocessor if postprocessor is not None else getattr(self, "postprocessor", None)
        if preprocessor is None or postprocessor is None:
            raise ValueError(
                "push_to_hub needs the policy's processors (normalisation stats): pass preprocessor= and "
                f"postprocessor=, or load the policy with {type(self).__name__}.from_pretrained(checkpoint_dir)"
            )
        card = self.model_card(
            repo_id=repo_id,
            dataset_repo_id=dataset_repo_id,
            license=self.config.license,
            tags=self.config.tags,
            eval_results=load_eval_results(eval_info),
        )
        api = HfApi(token=token)
        repo_id = api.create_repo(repo_id=repo_id, private=private, exist_ok=True).repo_id
        with TemporaryDirectory(ignore_cleanup_errors=True) as tmp:
            folder = Path(tmp) / "model"
            self.save_pretrained(folder)
            preprocessor.save_pretrained(folder)
            postprocessor.save_pretrained(folder)
            card.save(str(folder / "README.md"))
            return api.upload_folder(
                repo_id=repo_id,
                repo_type="model",
                folder_path=folder,
                commit_message=commit_message or f"Upload {self.name} policy",
                revision=branch,
                **kwargs,
            )

    def generate_model_card(self, dataset_repo_id, model_type, license, tags, cfg=None, dataset_meta=None):
        """The card lerobot-train pushes with `--policy.push_to_hub=true`: this plugin's own, built offline."""
        return self.model_card(
            repo_id=self.config.repo_id,
            dataset_repo_id=dataset_repo_id,
            license=license,
            tags=tags,
            train_cfg=cfg,
            dataset_meta=dataset_meta,
        )

    def get_optim_params(self):
        """What the optimizer trains: every parameter, or with an EMA only the trained copy's."""
        if self.config.ema_decay is not None:
            return self.raw_model.parameters()
        return self.parameters()

    # --- EMA of the weights -------------------------------------------------------------------------
    def _init_ema(self) -> None:
        """Call once `self.model` is built. With `ema_decay`, the network built becomes `raw_model`
        (trained by the optimizer) and `model` an averaged copy (what acts), plus the count of
        averaging updates (`ema_step`) for the warm-up; all three are in the state dict, so
        checkpoints hold both weight sets and resume exactly."""
        self.register_load_state_dict_pre_hook(_ema_load_pre_hook)
        if self.config.ema_decay is None:
            return
        trained = self.model
        self.model = copy.deepcopy(trained).requires_grad_(False)  # no RNG draw: the same init
        self.raw_model = trained
        self.register_buffer("ema_step", torch.zeros(1, dtype=torch.long))

    def _loss_network(self):
        """The network `forward` evaluates: the trained one in training mode, else the one that acts."""
        if self.training and self.config.ema_decay is not None:
            return self.raw_model
        return self.model

    def _update_ema(self) -> None:
        if self.config.ema_decay is None:
            return
        decay = ema_decay_at(self.config.ema_decay, int(self.ema_step))
        ema_update_(list(self.model.parameters()), list(self.raw_model.parameters()), decay)
        self.ema_step += 1

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: the EMA update (nothing without one)."""
        self._update_ema()

    def reset(self) -> None:
        """Drops queued actions and the temporal ensemble: called by LeRobot at every episode start."""
        self._action_queue: deque[Tensor] = deque([], maxlen=self.config.n_action_steps)
        coeff = self.config.temporal_ensemble_coeff
        # LeRobot's own ensembler (ACT's), rebuilt from the current config
        self._temporal_ensembler = None if coeff is None else ACTTemporalEnsembler(coeff, self.config.chunk_size)

    def _state(self, batch: dict[str, Tensor]) -> Tensor:
        parts = [batch[key] for key in self.config.state_keys]
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=-1)

    def _with_obs_noise(self, state: Tensor, noise: Tensor | None = None) -> Tensor:
        """The state the loss conditions on: + obs_noise_std x N(0, I) in training mode, else itself.

        `noise` is the N(0, I) draw to use (djfm's step-keyed one); None draws from torch's RNG.
        """
        std = self.config.obs_noise_std
        if not (self.training and std > 0.0):
            return state
        if noise is None:
            noise = torch.randn_like(state)
        return state + std * noise

    def _flat_actions(self, batch: dict[str, Tensor]) -> Tensor:
        """The training target as (B, chunk_size x A), from (B, A) at horizon 1 or (B, H, A)."""
        cfg = self.config
        actions = batch[ACTION]
        if actions.ndim == 2:  # horizon 1 without delta timestamps: (B, A)
            actions = actions[:, None, :]
        if actions.shape[1] != cfg.chunk_size:
            raise ValueError(f"expected {cfg.chunk_size} actions per sample, got batch action shape {tuple(actions.shape)}")
        return actions.reshape(actions.shape[0], -1)

    def _reduce_loss(self, error: Tensor, batch: dict[str, Tensor], reduction: str) -> tuple[Tensor, dict]:
        """Per-sample mean of a (B, chunk_size x A) squared error over the real (unpadded) steps.

        Steps past the episode end (`action_is_pad`) get no gradient; each sample weighs equally,
        whatever its number of real steps.
        """
        cfg = self.config
        batch_size = error.shape[0]
        error = error.reshape(batch_size, cfg.chunk_size, cfg.action_dim)
        is_pad = batch.get(f"{ACTION}_is_pad")
        if is_pad is not None and is_pad.ndim == 2:
            mask = (~is_pad).to(error.dtype)[:, :, None]
            per_sample = (error * mask).sum(dim=(1, 2)) / (mask.sum(dim=(1, 2)) * cfg.action_dim).clamp_min(1.0)
        else:
            per_sample = error.mean(dim=(1, 2))
        if reduction == "none":
            return per_sample, {"loss": per_sample.mean().item()}
        loss = per_sample.mean()
        return loss, {"loss": loss.item()}

    def _start_noise(self, state: Tensor, noise: Tensor | None) -> Tensor:
        """The sampler's starting point, (B, chunk_size x A): given `noise`, else N(0, I) from torch's RNG."""
        flat_dim = self.config.chunk_size * self.config.action_dim
        if noise is None:
            return torch.randn(state.shape[0], flat_dim, device=state.device, dtype=state.dtype)
        return noise.reshape(state.shape[0], flat_dim).to(device=state.device, dtype=state.dtype)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], noise: Tensor | None = None, **kwargs) -> Tensor:
        """One action per env (B, A); a new chunk is predicted when the queue runs out, or at every
        step with temporal ensembling (then the ensemble's average for this step)."""
        if self.training:
            self.eval()
        if self._temporal_ensembler is not None:
            return self._temporal_ensembler.update(self.predict_action_chunk(batch, noise=noise))
        if len(self._action_queue) == 0:
            chunk = self.predict_action_chunk(batch, noise=noise)[:, : self.config.n_action_steps]
            self._action_queue.extend(chunk.transpose(0, 1))
        return self._action_queue.popleft()
