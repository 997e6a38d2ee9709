"""DenseJumpFlowConfig: the `djfm` policy type (FM, FM-beta, FM-DJ, FM-DJbeta are flag settings).

The time sampler is a training choice (`time_sampling`), the solver an inference choice (`solver`,
`jump_t`, `num_inference_steps`): one trained model serves two rows of the paper's table, and the
solver fields can be overridden at eval time (`lerobot-eval --policy.solver=euler ...`).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_djfm.checks import is_int
from lerobot_djfm.flow.prediction import LOSS_SPACES, PREDICTIONS
from lerobot_djfm.flow.shortcut import check_shortcut
from lerobot_djfm.flow.time_grids import SOLVERS, check_jump_t, check_num_steps
from lerobot_djfm.flow.time_sampling import TIME_SAMPLERS, check_beta_alpha
from lerobot_djfm.flow.warm_start import check_warm_start_t
from lerobot_djfm.policy_common import DjfmConfigError, StateOnlyConfig, check_choice, check_positive

__all__ = ["DenseJumpFlowConfig", "DjfmConfigError"]


@PreTrainedConfig.register_subclass("djfm")
@dataclass
class DenseJumpFlowConfig(StateOnlyConfig):
    """Dense-Jump Flow Matching policy on state observations.

    Defaults are the paper's FM-DJbeta setting: Beta(0.2, 0.2) training times, dense-jump sampling
    with jump_t = 0.5 and N = 4 velocity evaluations, horizon 1, AdamW lr 1e-4.
    """

    # Training: which distribution the flow time t is drawn from.
    time_sampling: str = "beta"
    beta_alpha: float = 0.2

    # Inference: N velocity evaluations per predicted chunk.
    solver: str = "dense_jump"
    jump_t: float = 0.5
    num_inference_steps: int = 4
    # The sampler starts from noise_scale x N(0, I) (1 = the paper). Below 1 it samples nearer the
    # field's mode (a flow's "temperature"); 0 starts every action at the prior's mean, a deterministic
    # policy. An inference choice, beyond the paper: override it at eval time (--policy.noise_scale=0).
    noise_scale: float = 1.0
    # Warm start (flow/warm_start.py), beyond the paper: from an episode's second prediction on, the
    # sampler starts at t = warm_start_t on the path from its start noise toward the last action (a
    # chunk: the last chunk moved on by n_action_steps), and the N evaluations cover [warm_start_t, 1].
    # 0 = every prediction starts from noise at t = 0 (the paper); `reset()` (each episode start)
    # forgets the last action. An inference choice: override it at eval time (--policy.warm_start_t=0.2).
    warm_start_t: float = 0.0

    # A deep ensemble inside one policy (1 = one network, the paper): K velocity networks, each with
    # its own obs encoder and initialisation, trained together on the same batches, each on its own
    # noise and times (the loss is the mean of theirs); the policy acts with the mean of the K actions
    # they integrate from the same start noise. K x the training and inference cost. Trained models
    # of one config can also be packed into one (`djfm-ensemble`).
    ensemble_size: int = 1

    # What the network outputs: "velocity" (the paper); "action", the clean action a1, from which
    # the velocity (a1 - a_t) / (1 - t) follows (the loss then regresses it onto a1, which for a
    # deterministic expert is the same at every a_t and t); or "residual", v + a_t, whose target is a1
    # at t = 0 and whose error is the velocity's (flow/prediction.py). A training choice: fixed by
    # the checkpoint.
    prediction: str = "velocity"
    # Where the loss measures the error: "velocity" or "action" space (|a1_hat - a1| = (1 - t)
    # |v_hat - v|: the action space weighs late t less). None: the prediction's own space (a
    # residual's is the velocity space).
    loss_space: str | None = None

    # Shortcut self-consistency (Frans et al., 2024; flow/shortcut.py), beyond the paper: the network
    # also takes the step size d, and `shortcut_fraction` of every batch trains one step of size D
    # (2^k / shortcut_max_steps up to 1) to match two of its own half steps, so one or two steps
    # land where many would; the rest of the batch is the paper's loss at d = 0. Every solver step
    # then queries the average velocity over its own size. 0 = off (the paper). A training choice:
    # fixed by the checkpoint. Needs prediction="velocity".
    shortcut_fraction: float = 0.0
    shortcut_max_steps: int = 64
    # Whether the solver gives a shortcut model each step's size (true) or 0, the instantaneous
    # velocity its flow-matching rows learn (false: the paper's solver on the same weights). An
    # inference choice: override it at eval time (--policy.shortcut_solver=false).
    shortcut_solver: bool = True

    def check_own_fields(self) -> None:
        check_choice("time_sampling", self.time_sampling, TIME_SAMPLERS)
        check_beta_alpha(self.beta_alpha)
        check_choice("solver", self.solver, SOLVERS)
        check_choice("prediction", self.prediction, PREDICTIONS)
        if self.loss_space is not None:
            check_choice("loss_space", self.loss_space, LOSS_SPACES)
        check_jump_t(self.jump_t)
        check_num_steps(self.num_inference_steps)
        check_positive("noise_scale", self.noise_scale, allow_zero=True)
        check_warm_start_t(self.warm_start_t)
        check_shortcut(self.shortcut_fraction, self.shortcut_max_steps)
        if not isinstance(self.shortcut_solver, bool):
            raise ValueError(f"shortcut_solver must be true or false, got {self.shortcut_solver!r}")
        if self.shortcut_fraction > 0 and (self.prediction != "velocity" or self.loss_space not in (None, "velocity")):
            raise ValueError(
                f"shortcut_fraction > 0 needs prediction='velocity' with the velocity loss (its targets are "
                f"average velocities), got prediction={self.prediction!r}, loss_space={self.loss_space!r}"
            )
        if not is_int(self.ensemble_size) or self.ensemble_size < 1:
            raise ValueError(
                f"ensemble_size must be an integer >= 1 (1 = one network, the paper), got {self.ensemble_size!r}"
            )

    @property
    def variant(self) -> str:
        """The paper's name for this sampler x solver pair."""
        beta = "beta" if self.time_sampling == "beta" else ""
        return f"FM-DJ{beta}" if self.solver == "dense_jump" else (f"FM-{beta}" if beta else "FM")
