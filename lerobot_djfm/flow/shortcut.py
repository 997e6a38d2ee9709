"""Shortcut self-consistency (Frans et al., 2024, "One Step Diffusion via Shortcut Models").

Why: a flow's instantaneous velocity is only right for small Euler steps, so one or two steps land
somewhere else than the ODE does. A network that also sees the step size d can learn the average
velocity over [t, t + d]: trained so that one step of size D equals two of size D / 2 (its own,
without gradient), and at the finest size 1 / M two tiny steps of the instantaneous field, one
step of any size then lands where the fine ODE would. d = 0 is the instantaneous velocity (the
plain flow-matching target), which stays the main part of every batch.

Step sizes of the consistency rows are powers of two, D = 2^k / M for k = 0..log2(M), drawn
uniformly over the levels, and t is a uniformly drawn multiple of D with t + D <= 1, so every
Euler grid of N = 2^j <= M steps sees trained (t, d) pairs; other step sizes (dense-jump's
jump_t / (N - 1)) are interpolated by the network.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch

from lerobot_djfm.checks import is_int, is_real

# velocity_fn(x, t, d): the average velocity over [t, t + d] (d = 0: instantaneous)
StepVelocityFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


def check_shortcut(fraction: float, max_steps: int) -> None:
    """A fraction of the batch in [0, 1) (0 = off, the paper) and a power-of-two finest level >= 2."""
    if not is_real(fraction) or not 0.0 <= fraction < 1.0:
        raise ValueError(
            f"shortcut_fraction must lie in [0, 1) (0 = off, the paper; Frans et al. use 0.25), got {fraction!r}"
        )
    if not is_int(max_steps) or not 2 <= max_steps <= 2**16 or max_steps & (max_steps - 1):
        raise ValueError(
            f"shortcut_max_steps must be a power of two in [2, 65536] (the finest step is 1 / it), got {max_steps!r}"
        )


def shortcut_rows(batch_size: int, fraction: float) -> int:
    """How many of a batch's rows train self-consistency: round(batch_size x fraction)."""
    return int(round(batch_size * fraction))


def shortcut_levels(max_steps: int) -> list[float]:
    """The consistency step sizes [1/M, 2/M, 4/M, ..., 1] (M = max_steps)."""
    return [2**k / max_steps for k in range(int(math.log2(max_steps)) + 1)]


def shortcut_times(uniforms: torch.Tensor, max_steps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(t, D) from uniforms in [0, 1) of shape (..., 2): the level D from the first, t = D x
    floor(u / D) from the second, a multiple of D with t + D <= 1."""
    levels = int(math.log2(max_steps)) + 1
    k = (uniforms[..., 0] * levels).floor().clamp_(0, levels - 1)
    step = torch.exp2(k) / max_steps
    t = (uniforms[..., 1] / step).floor().clamp_(min=0) * step
    t = torch.minimum(t, 1.0 - step)  # u just below 1 in float: keep t + D <= 1
    return t.to(uniforms.dtype), step.to(uniforms.dtype)


def half_step_condition(step: torch.Tensor, max_steps: int) -> torch.Tensor:
    """The step size the two half steps of a consistency target query: D / 2, or 0 (the
    instantaneous velocity) below the finest level 1 / M."""
    half = step / 2
    return torch.where(half * max_steps >= 1.0, half, torch.zeros_like(half))


def shortcut_target(
    velocity_fn: StepVelocityFn, x_t: torch.Tensor, t: torch.Tensor, step: torch.Tensor, max_steps: int
) -> torch.Tensor:
    """The average velocity over [t, t + D] that two half steps take: (v1 + v2) / 2 with
    v1 = f(x_t, t, D/2) and v2 = f(x_t + D/2 v1, t + D/2, D/2) (f queried at 0 below 1 / M).
    One Euler step of size D with it lands exactly where the two half steps do. Call it without
    gradient: it is a regression target."""
    half = step / 2
    condition = half_step_condition(step, max_steps)
    v1 = velocity_fn(x_t, t, condition)
    v2 = velocity_fn(x_t + half[..., None] * v1, t + half, condition)
    return (v1 + v2) / 2
