"""The velocity network: an observation encoder, a time embedding and an MLP on their concatenation.

The observation encoding is exposed separately (`encode_obs`) so a solver computes it once per
action and reuses it across all N velocity evaluations; `integrate` runs that solver loop with the
step-invariant parts of the first velocity layer computed once. `VelocityEnsemble` holds K such
networks with the same two calls, and averages the actions they integrate to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from lerobot_djfm.flow.integrate import check_grid, euler_integrate
from lerobot_djfm.flow.prediction import lerp_weights, velocity_from_output
from lerobot_djfm.flow.time_grids import step_sizes

_ACTIVATIONS = {"relu": nn.ReLU, "gelu": nn.GELU, "silu": nn.SiLU, "mish": nn.Mish, "tanh": nn.Tanh}
# The same functions the modules above call in their forward (bit-identical outputs).
_FUNCTIONAL = {nn.ReLU: torch.relu, nn.GELU: F.gelu, nn.SiLU: F.silu, nn.Mish: F.mish, nn.Tanh: torch.tanh}


def mlp(
    in_dim: int,
    hidden_dims: Sequence[int],
    out_dim: int | None,
    activation: str,
    *,
    dropout: float = 0.0,
    layer_norm: bool = False,
) -> nn.Sequential:
    """Linear (+ LayerNorm) + activation (+ Dropout) for each hidden width, then an optional linear
    output layer. LayerNorm and Dropout modules exist only when asked for, so the default network
    (and its state-dict keys) is the paper's plain Linear/activation stack."""
    layers: list[nn.Module] = []
    width = in_dim
    for hidden in hidden_dims:
        layers.append(nn.Linear(width, hidden))
        if layer_norm:
            layers.append(nn.LayerNorm(hidden))
        layers.append(_ACTIVATIONS[activation]())
        if dropout > 0.0:
            layers.append(nn.Dropout(dropout))
        width = hidden
    if out_dim is not None:
        layers.append(nn.Linear(width, out_dim))
    return nn.Sequential(*layers)


class SinusoidalTimeEmbedding(nn.Module):
    """Fixed sin/cos features of t in [0, 1] at geometrically spaced frequencies."""

    def __init__(self, dim: int, max_period: float = 1000.0):
        super().__init__()
        half = dim // 2
        freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32) / half)
        self.register_buffer("freqs", freqs * max_period, persistent=False)

    def forward(self, t: Tensor) -> Tensor:
        angles = t[:, None] * self.freqs[None, :]
        return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


class ScalarTime(nn.Module):
    """t enters as one raw input feature: (B,) -> (B, 1)."""

    def forward(self, t: Tensor) -> Tensor:
        return t[:, None]


class VelocityNetwork(nn.Module):
    """v_theta(a_t, t, o): `flat_action_dim` = chunk_size x action_dim.

    With `prediction="action"` the MLP outputs the clean action a1 (with "residual", v + a_t) and
    `velocity` converts it (`flow.prediction`); `forward` always returns the MLP's own output, what
    the loss regresses.
    """

    def __init__(
        self,
        state_dim: int,
        flat_action_dim: int,
        obs_encoder_dims: Sequence[int],
        velocity_dims: Sequence[int],
        activation: str = "relu",
        time_embedding: str = "scalar",
        time_embedding_dim: int = 32,
        dropout: float = 0.0,
        layer_norm: bool = False,
        prediction: str = "velocity",
        step_conditioned: bool = False,
    ):
        super().__init__()
        self.prediction = prediction
        # a shortcut model (flow/shortcut.py) also takes the step size d as one more input after t
        self.step_conditioned = step_conditioned
        extras = dict(dropout=dropout, layer_norm=layer_norm)
        self.obs_encoder = mlp(state_dim, obs_encoder_dims, None, activation, **extras)
        if time_embedding == "sinusoidal":
            self.time_embed: nn.Module = SinusoidalTimeEmbedding(time_embedding_dim)
            time_dim = time_embedding_dim
        else:
            self.time_embed = ScalarTime()
            time_dim = 1
        in_dim = flat_action_dim + time_dim + int(step_conditioned) + obs_encoder_dims[-1]
        self.velocity_mlp = mlp(in_dim, velocity_dims, flat_action_dim, activation, **extras)

    def encode_obs(self, state: Tensor) -> Tensor:
        return self.obs_encoder(state)

    def time_features(self, t: Tensor, step: Tensor | None = None) -> Tensor:
        """The MLP's time inputs: the embedding of t, then (step-conditioned) the step size d
        (None: 0, the instantaneous velocity)."""
        feature = self.time_embed(t)
        if not self.step_conditioned:
            return feature
        step = torch.zeros_like(t) if step is None else step.to(t.dtype).expand_as(t)
        return torch.cat([feature, step[..., None]], dim=-1)

    def output(self, a_t: Tensor, t: Tensor, obs_feature: Tensor, step: Tensor | None = None) -> Tensor:
        """The MLP's output: a velocity, the clean action (prediction="action") or v + a_t
        ("residual"); a step-conditioned network's velocity is the average over [t, t + step]."""
        return self.velocity_mlp(torch.cat([a_t, self.time_features(t, step), obs_feature], dim=-1))

    def velocity(self, a_t: Tensor, t: Tensor, obs_feature: Tensor, step: Tensor | None = None) -> Tensor:
        out = self.output(a_t, t, obs_feature, step)
        return velocity_from_output(self.prediction, out, a_t, t)

    def forward(self, a_t: Tensor, t: Tensor, state: Tensor, step: Tensor | None = None) -> Tensor:
        return self.output(a_t, t, self.encode_obs(state), step)

    # --- inference: the Euler loop with the step-invariant work done once ---------------------------
    def _fused_layers(self) -> list[tuple[Tensor, Tensor, tuple | None, object]] | None:
        """[(weight, bias, layer norm or None, activation or None)] of the velocity MLP, or None when
        it is not the stock nn.Sequential of Linear [LayerNorm] activation [Dropout] layers without
        hooks (then the reference loop runs, so a wrapped or hooked MLP sees every call). A Dropout
        in training mode also gets the reference loop (it must draw its mask); in eval mode it is the
        identity and is skipped. A layer norm is (normalized_shape, weight, bias, eps)."""
        seq = self.velocity_mlp
        if type(seq) is not nn.Sequential or nn.modules.module._global_forward_hooks or (
            nn.modules.module._global_forward_pre_hooks
        ):
            return None
        layers: list[list] = []
        for module in seq:
            if module._forward_hooks or module._forward_pre_hooks:
                return None
            kind = type(module)
            last = layers[-1] if layers else None
            if kind is nn.Linear and module.bias is not None:
                layers.append([module.weight, module.bias, None, None])
            elif kind is nn.LayerNorm and last is not None and last[2] is None and last[3] is None:
                if module.weight is None or module.bias is None or len(module.normalized_shape) != 1:
                    return None
                last[2] = (module.normalized_shape, module.weight, module.bias, module.eps)
            elif kind in _FUNCTIONAL and last is not None and last[3] is None:
                if kind is nn.GELU and module.approximate != "none":
                    return None
                last[3] = _FUNCTIONAL[kind]
            elif kind is nn.Dropout and last is not None and not module.training:
                continue  # F.dropout(x, training=False) returns x itself
            else:
                return None
        if seq._forward_hooks or seq._forward_pre_hooks or not layers or layers[-1][2:] != [None, None]:
            return None
        return [tuple(layer) for layer in layers]

    def _solver_plan(
        self, grid: list[float], action_dim: int, dtype: torch.dtype, device: torch.device, sized: bool = True
    ):
        """Weight views, step sizes and the first layer's time term for `grid`, or None (reference loop).

        Cached between calls while no gradient is recorded; the key holds each weight's identity,
        storage and in-place version, so an optimizer step or `load_state_dict` invalidates it.
        """
        layers = self._fused_layers()
        if layers is None:
            return None
        grad = torch.is_grad_enabled()
        key = None
        if not grad:
            try:
                key = (tuple(grid), action_dim, dtype, device, sized) + tuple(
                    (id(t), t.data_ptr(), t._version) for layer in layers for t in _layer_tensors(layer)
                )
            except RuntimeError:  # inference tensors keep no version counter: do not cache
                key = None
            cached = getattr(self, "_plan_cache", None)
            if key is not None and cached is not None and cached[0] == key:
                return cached[1]
        first_w, first_b, first_norm, first_act = layers[0]
        times = torch.tensor(grid[:-1], dtype=dtype, device=device)
        dts = step_sizes(grid)
        sizes = torch.tensor(dts, dtype=dtype, device=device) if sized else None
        time_feat = self.time_features(times, sizes)  # (K, time_dim)
        time_dim = time_feat.shape[1]
        plan = {
            "w_action": first_w[:, :action_dim].t(),
            "w_obs": first_w[:, action_dim + time_dim :].t(),
            "bias": first_b,
            "time_term": F.linear(time_feat, first_w[:, action_dim : action_dim + time_dim]).unsqueeze(1),
            "norm": first_norm,
            "act": first_act,
            "rest": [(w.t(), b, norm, act) for w, b, norm, act in layers[1:]],
            "dts": dts,
            "lerps": lerp_weights(self.prediction, grid),
        }
        if key is not None:
            self.__dict__["_plan_cache"] = (key, plan)
        return plan

    def integrate(self, noise: Tensor, obs_feature: Tensor, grid: list[float], *, sized: bool = True) -> Tensor:
        """Euler from `noise` over the increasing time `grid`, conditioned on `obs_feature`; a
        step-conditioned network gets each step's size (`sized`; False: 0, its instantaneous field).

        The same result as `flow.euler_integrate(lambda a, t: self.velocity(a, t, obs_feature), noise,
        grid)` (len(grid) - 1 velocity evaluations) up to float rounding (with prediction="action",
        exactly the predicted action at the last step, which the reference reaches up to rounding),
        with what does not change across steps computed once: the first velocity layer acts on [a_t, time(t), obs_feature], so
        its obs term (plus bias) is computed once per call and its time term once per grid (cached);
        each step then costs one (batch x action_dim) matmul for that layer instead of a concat and a
        full-width matmul, and no per-step tensor creation. Layers run as the `addmm` nn.Linear uses.
        A velocity MLP that is wrapped or hooked gets the reference loop, so it sees every call.
        """
        check_grid(grid)
        plan = None if noise.ndim != 2 else self._solver_plan(grid, noise.shape[1], noise.dtype, noise.device, sized)
        if plan is None:
            if self.step_conditioned and sized:  # each step queries the average velocity over its own size
                return euler_integrate(lambda a, t, dt: self.velocity(a, t, obs_feature, dt), noise, grid, with_step=True)
            return euler_integrate(lambda a, t: self.velocity(a, t, obs_feature), noise, grid)
        # (K, B, H): bias + obs term + time term of the first layer, for every step
        step_bias = torch.addmm(plan["bias"], obs_feature, plan["w_obs"]).unsqueeze(0) + plan["time_term"]
        w_action, first_norm, first_act, rest = plan["w_action"], plan["norm"], plan["act"], plan["rest"]
        lerps = plan["lerps"]
        x = noise
        for i, (bias, dt) in enumerate(zip(step_bias.unbind(0), plan["dts"], strict=True)):
            h = torch.addmm(bias, x, w_action)
            if first_norm is not None:
                h = F.layer_norm(h, *first_norm)
            if first_act is not None:
                h = first_act(h)
            for w_t, b, norm, act in rest:
                h = torch.addmm(b, h, w_t)
                if norm is not None:
                    h = F.layer_norm(h, *norm)
                if act is not None:
                    h = act(h)
            # x + dt * v in one kernel; a predicted action h: x + dt (h - x) / (1 - t) = lerp(x, h, w),
            # a residual h: x + dt (h - x) = lerp(x, h, dt)
            x = torch.add(x, h, alpha=dt) if lerps is None else torch.lerp(x, h, lerps[i])
        return x


class VelocityEnsemble(nn.Module):
    """K velocity networks (each with its own obs encoder) whose integrated actions are averaged.

    A deep ensemble: the members differ by their initialisation and their own training noise, so
    part of each member's error cancels in the mean action. There is no single velocity field (the
    mean of K flows' actions is not the flow of their mean velocity), so this has `encode_obs` and
    `integrate`, what the policy acts with, but no `velocity`.
    """

    def __init__(self, members: Sequence[VelocityNetwork]):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least 2 members, got {len(members)}")
        self.members = nn.ModuleList(members)

    def encode_obs(self, state: Tensor) -> Tensor:
        """(B, S) -> (K, B, F): each member's own encoding."""
        return torch.stack([member.encode_obs(state) for member in self.members])

    def forward(self, a_t: Tensor, t: Tensor, state: Tensor, step: Tensor | None = None) -> Tensor:
        """Member k's velocity at its own (a_t[k], t[k], step[k]): (K, B, A), (K, B), (B, S), (K, B)
        or None -> (K, B, A)."""
        if a_t.shape[0] != len(self.members) or t.shape[0] != len(self.members):
            raise ValueError(
                f"an ensemble of {len(self.members)} takes a_t (K, B, A) and t (K, B) with K = {len(self.members)}, "
                f"got {tuple(a_t.shape)} and {tuple(t.shape)}"
            )
        steps = [None] * len(self.members) if step is None else step
        return torch.stack(
            [member(a, tk, state, dk) for member, a, tk, dk in zip(self.members, a_t, t, steps, strict=True)]
        )

    def integrate(self, noise: Tensor, obs_feature: Tensor, grid: list[float], *, sized: bool = True) -> Tensor:
        """The mean of the members' actions, each integrated from the same `noise` with its own field
        (`VelocityNetwork.integrate`) and its own `obs_feature[k]`."""
        return torch.stack(
            [member.integrate(noise, f, grid, sized=sized) for member, f in zip(self.members, obs_feature, strict=True)]
        ).mean(0)


def _layer_tensors(layer: tuple) -> tuple[Tensor, ...]:
    """The weight tensors of one fused layer (its Linear's, then its LayerNorm's): the plan cache key."""
    weight, bias, norm, _ = layer
    return (weight, bias) if norm is None else (weight, bias, norm[1], norm[2])
