"""The optimizer preset: LeRobot's AdamW with torch's fused kernel where the parameters' device has one.

LeRobot's `AdamWConfig` builds `torch.optim.AdamW` with torch's defaults, which on the CPU is a Python
loop over the parameter tensors. Our networks are many small tensors (a 5-member ensemble has 90), so
that loop costs 2.4-3.4x the fused kernel's CPU time per step (benchmarks/bench_optimizer.py,
docs/performance.md).
The math (AdamW with decoupled weight decay) and every field are LeRobot's; only the kernel differs,
which moves results by float rounding only. Registered as its own optimizer type (`djfm_adamw`) so that
train_config.json records which kernel trained a checkpoint; a resumed run builds the same one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from lerobot.optim.optimizers import AdamWConfig, OptimizerConfig

try:
    from torch.utils._foreach_utils import _get_fused_kernels_supported_devices
except ImportError:  # a torch without the helper: the two devices fused AdamW has had since torch 2.4

    def _get_fused_kernels_supported_devices() -> list[str]:
        return ["cpu", "cuda"]


def can_fuse(params: list[torch.Tensor]) -> bool:
    """Whether torch's fused AdamW takes these tensors: floating point, all on one device type that has it."""
    kinds = {p.device.type for p in params}
    return (
        len(kinds) == 1
        and kinds <= set(_get_fused_kernels_supported_devices())
        and all(p.is_floating_point() for p in params)
    )


@OptimizerConfig.register_subclass("djfm_adamw")
@dataclass
class FusedAdamWConfig(AdamWConfig):
    """`AdamWConfig` (same fields, same defaults) whose `build` asks for the fused kernel when it can."""

    def build(self, params) -> torch.optim.Optimizer:
        kwargs = asdict(self)
        kwargs.pop("grad_clip_norm")
        groups = [dict(g, params=list(g["params"])) if isinstance(g, dict) else g for g in params]
        tensors = [p for g in groups for p in (g["params"] if isinstance(g, dict) else [g])]
        # fused=None (not False) otherwise: torch's own default, what AdamWConfig builds
        return torch.optim.AdamW(groups, **kwargs, fused=True if tensors and can_fuse(tensors) else None)
