"""Training-time samplers for flow matching.

`uniform` is vanilla FM; `beta` is the paper's U-shaped Beta(alpha, alpha), which spends more
training signal near t=0 (where the first Euler step starts) and t=1 (where the jump lands).
"""

from __future__ import annotations

import torch

from lerobot_djfm.checks import is_real

TIME_SAMPLERS = ("uniform", "beta")


def check_beta_alpha(alpha: float) -> None:
    """Beta(alpha, alpha) exists only for alpha > 0; alpha < 1 makes it U-shaped."""
    if not is_real(alpha) or not alpha > 0:
        raise ValueError(f"beta_alpha must be a finite number > 0 (the paper uses 0.2), got {alpha!r}")


def sample_time(
    kind: str,
    batch_size: int,
    *,
    alpha: float = 0.2,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor:
    """Draws `batch_size` times in [0, 1] from the named sampler, using torch's global RNG.

    Beta samples are drawn in float64 and clamped: with alpha = 0.2 a float32 draw can round to
    exactly 0 or 1, which is harmless, but the gamma ratio behind Beta can produce 0/0 in float32.
    """
    if kind not in TIME_SAMPLERS:
        raise ValueError(f"unknown time sampler {kind!r}; valid: {', '.join(TIME_SAMPLERS)}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    if kind == "uniform":
        return torch.rand(batch_size, device=device, dtype=dtype)
    check_beta_alpha(alpha)
    conc = torch.full((batch_size,), float(alpha), dtype=torch.float64, device=device)
    # alpha is checked above, so skip torch's per-call argument validation (~40 us of a ~90 us call);
    # validation draws no random numbers: the samples are the same.
    t = torch.distributions.Beta(conc, conc, validate_args=False).sample()
    t = torch.nan_to_num(t, nan=0.5).clamp_(0.0, 1.0)
    return t.to(dtype)
