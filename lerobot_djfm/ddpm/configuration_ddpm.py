"""DDPMBaselineConfig: the `djfm_ddpm` policy type, the paper's Diffusion baseline.

"A DDPM epsilon-prediction model on the same network with a linear schedule": the djfm network
(obs encoder + time input + MLP) predicts the noise eps of x_k = sqrt(abar_k) a + sqrt(1 - abar_k) eps
over T linear-beta steps, and sampling spends `num_inference_steps` network evaluations on a
strided subsequence of them (see `lerobot_djfm.ddpm.schedule`). LeRobot's own `diffusion` policy
needs images; this one is state-only, like djfm. `num_inference_steps`, `eta` and
`clip_sample_range` are inference choices: override them at eval time (`--policy.num_inference_steps=16`).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_djfm.checks import is_real
from lerobot_djfm.ddpm.schedule import check_num_inference_steps, check_schedule
from lerobot_djfm.policy_common import StateOnlyConfig, check_positive


@PreTrainedConfig.register_subclass("djfm_ddpm")
@dataclass
class DDPMBaselineConfig(StateOnlyConfig):
    """DDPM with epsilon prediction on state observations, on djfm's network and training setup.

    Defaults: DDPM's linear schedule (T = 1000, beta 1e-4 .. 0.02), ancestral DDPM sampling (eta = 1)
    with N = 16 network evaluations, no clipping, and the paper's MLP, horizon 1, AdamW lr 1e-4.
    """

    # Network and optimizer: djfm's (StateOnlyConfig); the time input is the diffusion step k / (T - 1).

    # Training: the forward process. With T = 100 these betas would keep 36% of the signal at the
    # last step (the sampler starts from pure noise), so the default is DDPM's T = 1000.
    num_train_timesteps: int = 1000
    beta_start: float = 1e-4
    beta_end: float = 0.02

    # Inference: N network evaluations per predicted chunk, on the trailing strided subsequence of the
    # T steps. eta = 1 is DDPM's ancestral sampling, eta = 0 deterministic DDIM. clip_sample_range
    # clips the predicted clean action (in the normalised space) to +-range at every step; None = off
    # (mean/std-normalised expert actions span several units, e.g. -5.7 .. 1.8 on Walker2d).
    num_inference_steps: int = 16
    eta: float = 1.0
    clip_sample_range: float | None = None

    def check_own_fields(self) -> None:
        check_schedule(self.num_train_timesteps, self.beta_start, self.beta_end)
        check_num_inference_steps(self.num_inference_steps, self.num_train_timesteps)
        if not is_real(self.eta) or not 0.0 <= self.eta <= 1.0:
            raise ValueError(f"eta must be a number in [0, 1] (1 = DDPM, 0 = DDIM), got {self.eta!r}")
        if self.clip_sample_range is not None:
            check_positive("clip_sample_range", self.clip_sample_range)

    @property
    def variant(self) -> str:
        """The paper's name for this row."""
        return "Diffusion"
