"""DDPMBaselinePolicy: epsilon-prediction loss and strided DDPM/DDIM sampling on the djfm network.

Like djfm, inputs arrive normalised and actions leave normalised (the processors' job); the
network's time input is the diffusion step scaled to [0, 1].
"""

from __future__ import annotations

import torch
from huggingface_hub import ModelCard
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_djfm.ddpm import schedule
from lerobot_djfm.ddpm.configuration_ddpm import DDPMBaselineConfig
from lerobot_djfm.hub import card_metadata, render_model_card
from lerobot_djfm.policy_common import StateOnlyPolicyMixin, make_network


class DDPMBaselinePolicy(StateOnlyPolicyMixin, PreTrainedPolicy):
    """The paper's Diffusion row: DDPM, epsilon prediction, linear betas, N denoising steps."""

    config_class = DDPMBaselineConfig
    name = "djfm_ddpm"

    def __init__(self, config: DDPMBaselineConfig, dataset_stats=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = make_network(config)
        self._init_ema()  # with ema_decay: `model` is the average that acts, `raw_model` is trained
        # Derived from the config, not saved: the checkpoint holds only the network's weights.
        betas = schedule.linear_betas(config.num_train_timesteps, config.beta_start, config.beta_end)
        self.register_buffer("alpha_bar", schedule.alpha_bars(betas), persistent=False)
        self.reset()

    def model_card(
        self,
        *,
        repo_id: str | None = None,
        dataset_repo_id: str | None = None,
        license: str | None = None,
        tags: list[str] | None = None,
        train_cfg=None,
        dataset_meta=None,
        eval_results: dict | None = None,
    ) -> ModelCard:
        cfg = self.config
        card_data = card_metadata(license, tags, {"ddpm", "diffusion"}, "djfm_ddpm (Diffusion baseline)", dataset_repo_id)
        name = repo_id or "PATH_OR_REPO_ID"
        sampler = "DDPM ancestral" if cfg.eta == 1.0 else ("DDIM" if cfg.eta == 0.0 else f"DDIM, eta = {cfg.eta}")
        clip = "no clipping" if cfg.clip_sample_range is None else f"clean action clipped to +-{cfg.clip_sample_range}"
        lines = [
            "# djfm_ddpm policy: Diffusion baseline",
            "",
            "A state-only DDPM policy (epsilon prediction, linear beta schedule) on the djfm network: the "
            "Diffusion baseline of the Dense-Jump Flow Matching paper, trained with "
            "[lerobot_djfm](https://pypi.org/project/lerobot_policy_djfm/) on LeRobot.",
            "",
            "| setting | value |",
            "|---|---|",
            f"| schedule | linear beta {cfg.beta_start} .. {cfg.beta_end}, T = {cfg.num_train_timesteps} |",
            f"| sampler | {sampler} on trailing strided steps, {clip} |",
            f"| network evaluations per action (N) | {cfg.num_inference_steps} |",
            f"| chunk_size / n_action_steps | {cfg.chunk_size} / {cfg.n_action_steps} |",
        ]
        cli = [
            f"lerobot-eval --policy.path={name} --env.type=... --env.task=...",
            "# another step budget, same weights:",
            f"lerobot-eval --policy.path={name} --policy.num_inference_steps=64 ...",
        ]
        return render_model_card(
            card_data, lines, cfg, policy_class="DDPMBaselinePolicy", repo_or_path=name, cli_lines=cli,
            dataset_repo_id=dataset_repo_id, train_cfg=train_cfg, dataset_meta=dataset_meta, eval_results=eval_results,
        )

    def _time_input(self, k: Tensor, dtype: torch.dtype) -> Tensor:
        return schedule.timestep_input(k, self.config.num_train_timesteps, dtype)

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Epsilon-prediction loss: regress eps_theta(x_k, k, o) onto eps, k ~ Uniform{0..T-1}."""
        state = self._state(batch)
        a0 = self._flat_actions(batch)
        eps = torch.randn_like(a0)
        k = torch.randint(0, self.config.num_train_timesteps, (a0.shape[0],), device=a0.device)
        state = self._with_obs_noise(state)  # training only; drawn after eps and k
        x_k = schedule.add_noise(a0, eps, self.alpha_bar[k])
        error = (self._loss_network()(x_k, self._time_input(k, a0.dtype), state) - eps) ** 2
        return self._reduce_loss(error, batch, reduction)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], noise: Tensor | None = None, **kwargs) -> Tensor:
        """Denoises N(0, I) (or `noise`) in N network evaluations: (B, chunk_size, A)."""
        if self.training:
            self.eval()
        cfg = self.config
        state = self._state(batch)
        x = self._start_noise(state, noise)
        obs_feature = self.model.encode_obs(state)  # once per action, not once per denoising step
        actions = schedule.sample(
            lambda x_k, k: self.model.velocity(x_k, self._time_input(k, x_k.dtype), obs_feature),
            x,
            self.alpha_bar,
            cfg.num_inference_steps,
            eta=cfg.eta,
            clip_sample_range=cfg.clip_sample_range,
        )
        return actions.reshape(state.shape[0], cfg.chunk_size, cfg.action_dim)
