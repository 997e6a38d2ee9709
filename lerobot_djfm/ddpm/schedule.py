"""Pure DDPM math for the paper's Diffusion baseline: no LeRobot import, each function tested on exact cases.

Convention (DDPM's, not the flow's): integer diffusion steps k = 0 .. T-1, k = T-1 is (almost) pure
noise, x_k = sqrt(abar_k) x0 + sqrt(1 - abar_k) eps, and the network predicts eps.

Sampling spends N network evaluations on a strided ("trailing") subsequence of the T training steps
that always starts at k = T-1, where the sampler's N(0, I) start matches the forward process, and
moves between consecutive kept steps with the DDIM update (Song et al. 2021, eq. 12). With eta = 1
that update is exactly DDPM's ancestral posterior step on the respaced chain (Nichol & Dhariwal
2021), the paper's DDPM baseline; eta = 0 is deterministic DDIM.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch

from lerobot_djfm.checks import is_int, is_real

EpsilonFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]

# The last training step must leave (almost) no signal, or the sampler's pure-noise start is wrong.
MAX_FINAL_ALPHA_BAR = 1e-2


def linear_betas(num_train_timesteps: int, beta_start: float, beta_end: float) -> torch.Tensor:
    """DDPM's linear schedule: beta_k evenly spaced from beta_start (k=0) to beta_end (k=T-1), float64."""
    check_schedule(num_train_timesteps, beta_start, beta_end)
    return torch.linspace(beta_start, beta_end, num_train_timesteps, dtype=torch.float64)


def alpha_bars(betas: torch.Tensor) -> torch.Tensor:
    """abar_k = prod_{j <= k} (1 - beta_j): the signal fraction kept at step k."""
    return torch.cumprod(1.0 - betas, dim=0)


def check_schedule(num_train_timesteps: int, beta_start: float, beta_end: float) -> None:
    """Rejects schedules that are not a valid DDPM chain ending in noise."""
    if not is_int(num_train_timesteps) or num_train_timesteps < 2:
        raise ValueError(f"num_train_timesteps must be an integer >= 2, got {num_train_timesteps!r}")
    for name, value in (("beta_start", beta_start), ("beta_end", beta_end)):
        if not is_real(value) or not 0 < value < 1:
            raise ValueError(f"{name} must be a number in (0, 1), got {value!r}")
    if beta_end < beta_start:
        raise ValueError(f"beta_end ({beta_end}) must be >= beta_start ({beta_start})")
    log_final = sum(
        math.log1p(-(beta_start + (beta_end - beta_start) * k / (num_train_timesteps - 1)))
        for k in range(num_train_timesteps)
    )
    if math.exp(log_final) > MAX_FINAL_ALPHA_BAR:
        raise ValueError(
            f"this schedule keeps abar_(T-1) = {math.exp(log_final):.3g} of the signal at its last step (> "
            f"{MAX_FINAL_ALPHA_BAR}): sampling starts from pure noise, so the chain must end in noise. Use more "
            "steps or larger betas (DDPM: T = 1000, beta 1e-4 .. 0.02)"
        )


def check_num_inference_steps(num_inference_steps: int, num_train_timesteps: int) -> None:
    if not is_int(num_inference_steps) or not 1 <= num_inference_steps <= num_train_timesteps:
        raise ValueError(
            f"num_inference_steps must be an integer in [1, num_train_timesteps = {num_train_timesteps}] "
            f"(network evaluations per action), got {num_inference_steps!r}"
        )


def inference_timesteps(num_train_timesteps: int, num_inference_steps: int) -> list[int]:
    """The N kept steps, strictly decreasing, first T-1: k_j = round((N - j) T / N) - 1, j = 0..N-1.

    "Trailing" spacing: N = T is the full chain T-1 .. 0; N = 1 is [T-1], one evaluation at pure noise.
    (diffusers' default "leading" spacing starts at T - T/N instead, e.g. at k = 0 for N = 1, which
    denoises pure noise as if it were almost clean.)
    """
    check_num_inference_steps(num_inference_steps, num_train_timesteps)
    steps = [round((num_inference_steps - j) * num_train_timesteps / num_inference_steps) - 1 for j in range(num_inference_steps)]
    return steps


def add_noise(x0: torch.Tensor, noise: torch.Tensor, alpha_bar: torch.Tensor) -> torch.Tensor:
    """The forward process x_k = sqrt(abar_k) x0 + sqrt(1 - abar_k) eps; `alpha_bar` is (B,)."""
    ab = alpha_bar.to(x0.dtype)[:, None]
    return ab.sqrt() * x0 + (1.0 - ab).sqrt() * noise


def ddim_step(
    x: torch.Tensor,
    eps: torch.Tensor,
    alpha_bar: float,
    alpha_bar_prev: float,
    *,
    eta: float = 1.0,
    noise: torch.Tensor | None = None,
    clip_sample_range: float | None = None,
) -> torch.Tensor:
    """One reverse step from a step with abar = `alpha_bar` to one with abar = `alpha_bar_prev`.

    x0_hat = (x - sqrt(1 - abar) eps) / sqrt(abar), optionally clipped to +-clip_sample_range (then
    eps is re-derived from the clipped x0_hat, as diffusers does), and
    x_prev = sqrt(abar') x0_hat + sqrt(1 - abar' - sigma^2) eps + sigma z,
    sigma = eta sqrt((1 - abar') / (1 - abar)) sqrt(1 - abar / abar'). `alpha_bar_prev` = 1 is the
    final step: it returns x0_hat. `noise` (z) is drawn from torch's global RNG when not given.
    """
    if not 0.0 < alpha_bar < alpha_bar_prev <= 1.0:
        raise ValueError(f"need 0 < alpha_bar < alpha_bar_prev <= 1, got {alpha_bar} and {alpha_bar_prev}")
    x0_hat = (x - math.sqrt(1.0 - alpha_bar) * eps) / math.sqrt(alpha_bar)
    if clip_sample_range is not None:
        x0_hat = x0_hat.clamp(-clip_sample_range, clip_sample_range)
        eps = (x - math.sqrt(alpha_bar) * x0_hat) / math.sqrt(1.0 - alpha_bar)
    if alpha_bar_prev == 1.0:
        return x0_hat
    sigma = eta * math.sqrt((1.0 - alpha_bar_prev) / (1.0 - alpha_bar) * (1.0 - alpha_bar / alpha_bar_prev))
    direction = math.sqrt(max(1.0 - alpha_bar_prev - sigma**2, 0.0))
    x_prev = math.sqrt(alpha_bar_prev) * x0_hat + direction * eps
    if sigma > 0.0:
        x_prev = x_prev + sigma * (torch.randn_like(x) if noise is None else noise)
    return x_prev


def sample(
    eps_fn: EpsilonFn,
    x_start: torch.Tensor,
    alpha_bar: torch.Tensor,
    num_inference_steps: int,
    *,
    eta: float = 1.0,
    clip_sample_range: float | None = None,
) -> torch.Tensor:
    """Denoises `x_start` (pure noise at k = T-1) with exactly N calls eps_fn(x, k), k of shape (B,) int64.

    `alpha_bar` is the (T,) training schedule; the chain visits `inference_timesteps(T, N)` and ends
    at the clean sample (abar = 1).
    """
    steps = inference_timesteps(int(alpha_bar.shape[0]), num_inference_steps)
    x = x_start
    for j, k in enumerate(steps):
        k_tensor = torch.full((x.shape[0],), k, dtype=torch.long, device=x.device)
        ab_prev = float(alpha_bar[steps[j + 1]]) if j + 1 < len(steps) else 1.0
        x = ddim_step(x, eps_fn(x, k_tensor), float(alpha_bar[k]), ab_prev, eta=eta, clip_sample_range=clip_sample_range)
    return x


def timestep_input(k: torch.Tensor, num_train_timesteps: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """The network's time input: k / (T - 1) in [0, 1] (the djfm network takes a time in [0, 1])."""
    return k.to(dtype) / float(num_train_timesteps - 1)
