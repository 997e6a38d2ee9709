"""Exponential moving average of weights: the math, on plain tensors (no LeRobot, no modules).

After optimizer step k (k = 0 for the first), the averaged weights move towards the trained ones:

    averaged <- d_k * averaged + (1 - d_k) * trained,    d_k = min(decay, (1 + k) / (10 + k))

The warm-up term (1 + k) / (10 + k) (0.1, 0.18, 0.25, ... -> 1) lets the average forget its random
initialisation quickly early on; once it reaches `decay` (k >= (10 decay - 1) / (1 - decay), e.g.
from step 8,990 for 0.999) the decay is constant. The policies call this from `update()` (see policy_common).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from lerobot_djfm.checks import is_real


def check_ema_decay(decay) -> None:
    """None (no EMA) or a number in the open interval (0, 1)."""
    if decay is None:
        return
    if not (is_real(decay) and 0.0 < decay < 1.0):
        raise ValueError(f"ema_decay must be a number in (0, 1), e.g. 0.999, or null for no EMA; got {decay!r}")


def ema_decay_at(decay: float, step: int) -> float:
    """The decay of the EMA update after optimizer step `step` (0 for the first): min(decay, (1+step)/(10+step))."""
    if step < 0:
        raise ValueError(f"step must be >= 0, got {step}")
    return min(decay, (1.0 + step) / (10.0 + step))


@torch.no_grad()
def ema_update_(averaged: Sequence[Tensor], trained: Sequence[Tensor], decay: float) -> None:
    """In place: averaged[i] <- decay * averaged[i] + (1 - decay) * trained[i], for every i."""
    averaged, trained = list(averaged), list(trained)
    if len(averaged) != len(trained):
        raise ValueError(f"{len(averaged)} averaged tensors for {len(trained)} trained ones")
    for avg, cur in zip(averaged, trained, strict=True):
        if avg.shape != cur.shape:
            raise ValueError(f"averaged tensor of shape {tuple(avg.shape)} for a trained one of shape {tuple(cur.shape)}")
    if not averaged:
        return
    # = decay * averaged + (1 - decay) * trained, as one pass over the weights instead of two
    torch._foreach_lerp_(averaged, trained, 1.0 - decay)
