"""Choosing the dense-jump solver's jump_t and N for a trained field (pure torch; djfm-tune is the CLI).

The field is any callable `v(a, t)`: a (M, D) and t (M,) -> (M, D), each row its own sample (its
conditioning captured by the callable) and no row depending on another (true of the djfm network,
which has no batch statistics); that is what lets one forward-mode pass give every row's Jacobian.

1. `path_profile`: follow a fine Euler path from a0 ~ N(0, I) and, at each of its times, measure
   ||d v / d a||_F per row (exact from D forward-mode products, or a Hutchinson estimate) and
   ||v(a_{i+1}, t_{i+1}) - v(a_i, t_i)|| / dt, how fast the velocity turns along the path.
2. `choose_jump_t` ("jacobian" rule): the dense part must not integrate through a stiff field.
   Let L(t) be the mean over rows of ||d v / d a||_F and L_ref its mean over the early part
   t <= early_t. jump_t is the last grid time in [t_min, t_max] before L first exceeds
   ratio x L_ref. Why: an Euler step of size h multiplies an error in a_t by up to ||I + h J||, so
   the error the dense steps carry grows with the field's Lipschitz constant; once the field is
   `ratio` times stiffer than where sampling starts, the solver should stop evaluating it and jump
   with the velocity it has. Calibration: the exact field towards one action (a deterministic expert)
   is v = (a1 - a)/(1 - t), ||J||_F = sqrt(D)/(1 - t); ratio 2 (the default) places the jump near
   t = 0.5 for it, the paper's choice.
   `choose_jump_t_by_error` ("error" rule): the candidate with the lowest held-out action error,
   averaged over the budgets N >= 2 (N = 1 does not depend on jump_t).
3. `choose_n`: for that jump_t, the smallest N whose held-out action MSE is within a relative
   tolerance of the best N's (`sample_errors`): more velocity calls only where they buy accuracy.

`choose_by_rollouts` ("rollouts" rule) does 2-3 on closed-loop scores (success or return of
validation episodes) instead of open-loop action errors: held-out action error does not rank budgets
the way rollouts do (docs/results.md), so this rule asks the env.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import torch
from torch import Tensor

from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.time_grids import check_jump_t, check_num_steps, dense_jump_grid

VelocityFn = Callable[[Tensor, Tensor], Tensor]  # (a (M, D), t (M,)) -> v (M, D), rows independent
IntegrateFn = Callable[[Tensor, list[float]], Tensor]  # (a0 (M, D), time grid) -> a at grid[-1]

JACOBIAN_ESTIMATORS = ("exact", "hutchinson")
METHODS = ("jacobian", "error", "rollouts")


def jacobian_frobenius(
    velocity_fn: VelocityFn,
    a: Tensor,
    t: Tensor,
    estimator: str = "exact",
    probes: int = 16,
    generator: torch.Generator | None = None,
) -> Tensor:
    """||d v_i / d a_i||_F for every row i: (M,).

    exact: D Jacobian-vector products with the basis vectors e_j (one batched forward-mode pass per
    j, vmapped), whose squared norms sum to ||J||_F^2; cheap for the action sizes here (6, 24).
    hutchinson: sqrt(mean ||J u||^2) over `probes` Rademacher vectors u (E[||J u||^2] = ||J||_F^2),
    for large action chunks; exact for a multiple of the identity.
    """
    if estimator not in JACOBIAN_ESTIMATORS:
        raise ValueError(f"unknown Jacobian estimator {estimator!r}; valid: {', '.join(JACOBIAN_ESTIMATORS)}")
    if a.ndim != 2 or t.shape != (a.shape[0],):
        raise ValueError(f"need a (M, D) and t (M,), got {tuple(a.shape)} and {tuple(t.shape)}")
    rows, dim = a.shape
    if estimator == "exact":
        tangents = torch.eye(dim, dtype=a.dtype, device=a.device)[:, None, :].expand(dim, rows, dim)
    else:
        if probes < 1:
            raise ValueError(f"probes must be >= 1, got {probes}")
        signs = torch.randint(0, 2, (probes, rows, dim), generator=generator, device="cpu").to(a.device, a.dtype)
        tangents = 2.0 * signs - 1.0

    def column(u: Tensor) -> Tensor:
        return torch.func.jvp(lambda x: velocity_fn(x, t), (a,), (u,))[1]

    products = torch.func.vmap(column)(tangents)  # (P, M, D)
    squares = products.pow(2).sum(dim=2)  # (P, M)
    total = squares.sum(0) if estimator == "exact" else squares.mean(0)
    return total.sqrt().detach()


def path_profile(
    velocity_fn: VelocityFn,
    a0: Tensor,
    path_steps: int = 64,
    estimator: str = "exact",
    probes: int = 16,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """The field along its own fine Euler paths from a0 (M, D), at t_i = i / path_steps, i < path_steps.

    Returns {"t": [t_i], "jacobian": (K, M) ||d v / d a||_F at (a_i, t_i), "path_change": (K, M)
    ||v(a_{i+1}, t_{i+1}) - v(a_i, t_i)|| / dt, "end": (M, D) the path's end point a_K}.
    """
    check_num_steps(path_steps)
    generator = torch.Generator().manual_seed(seed)
    dt = 1.0 / path_steps
    rows = a0.shape[0]
    a = a0
    times = [i / path_steps for i in range(path_steps)]
    jac, change = [], []
    with torch.no_grad():
        v_now = velocity_fn(a, torch.full((rows,), 0.0, dtype=a0.dtype, device=a0.device))
    for i, t_now in enumerate(times):
        t_vec = torch.full((rows,), t_now, dtype=a0.dtype, device=a0.device)
        jac.append(jacobian_frobenius(velocity_fn, a, t_vec, estimator, probes, generator))
        with torch.no_grad():
            a = a + dt * v_now
            v_next = velocity_fn(a, torch.full((rows,), (i + 1) / path_steps, dtype=a0.dtype, device=a0.device))
        change.append((v_next - v_now).norm(dim=1) / dt)
        v_now = v_next
        if progress is not None:
            progress(i + 1, path_steps)
    return {"t": times, "jacobian": torch.stack(jac), "path_change": torch.stack(change), "end": a}


def summarize_profile(profile: Mapping) -> list[dict]:
    """One row per t: mean and quartiles over rows of the Jacobian norm and of the path change."""
    out = []
    for i, t in enumerate(profile["t"]):
        row = {"t": float(t)}
        for key in ("jacobian", "path_change"):
            x = profile[key][i].double()
            row[f"{key}_mean"] = float(x.mean())
            row[f"{key}_q25"] = float(x.quantile(0.25))
            row[f"{key}_q75"] = float(x.quantile(0.75))
        out.append(row)
    return out


def check_window(t_min: float, t_max: float, early_t: float) -> None:
    """The jump-point window and early part must be ordered inside (0, 1)."""
    if not 0.0 < t_min < t_max < 1.0:
        raise ValueError(f"need 0 < t_min < t_max < 1 for the jump point, got t_min={t_min!r}, t_max={t_max!r}")
    if not 0.0 <= early_t < t_max:
        raise ValueError(f"early_t must be in [0, t_max={t_max}) (the early part is t <= early_t), got {early_t!r}")


def _candidates(t_grid: Sequence[float], t_min: float, t_max: float) -> list[int]:
    eps = 1e-9
    idx = [i for i, t in enumerate(t_grid) if t_min - eps <= t <= t_max + eps]
    if not idx:
        raise ValueError(f"no grid time lies in [{t_min}, {t_max}]: use a finer path (more path steps)")
    return idx


def choose_jump_t(
    t_grid: Sequence[float],
    level: Sequence[float],
    ratio: float = 2.0,
    early_t: float = 0.1,
    t_min: float = 0.05,
    t_max: float = 0.95,
) -> dict:
    """The "jacobian" rule: the last grid time in [t_min, t_max] before `level` (the mean Jacobian
    norm per t) first exceeds ratio x its mean over t <= early_t. Clamped to t_min when the field
    is already that stiff before t_min, and t_max when it never is before t_max.

    Returns {"jump_t", "reference", "threshold", "first_exceed_t" (None if never), "clamped"
    (None, "t_min" or "t_max")}.
    """
    if len(t_grid) != len(level) or len(t_grid) < 2:
        raise ValueError(f"t grid and level must have the same length >= 2, got {len(t_grid)} and {len(level)}")
    if not ratio > 1.0:
        raise ValueError(f"ratio must be > 1 (a stiffness increase over the early part), got {ratio!r}")
    check_window(t_min, t_max, early_t)
    early = [float(x) for t, x in zip(t_grid, level, strict=True) if t <= early_t + 1e-9]
    if not early:
        raise ValueError(f"no grid time lies in the early part t <= {early_t}")
    reference = sum(early) / len(early)
    threshold = ratio * reference
    first = next((i for i, x in enumerate(level) if float(x) > threshold), None)
    cands = _candidates(t_grid, t_min, t_max)
    below = [i for i in cands if first is None or i < first]
    if below:
        pick, clamped = below[-1], None
        if first is None or first > cands[-1] + 1:
            clamped = "t_max"
    else:
        pick, clamped = cands[0], "t_min"
    return {
        "jump_t": float(t_grid[pick]), "reference": reference, "threshold": threshold,
        "first_exceed_t": None if first is None else float(t_grid[first]), "clamped": clamped,
    }


def euler_integrator(velocity_fn: VelocityFn) -> IntegrateFn:
    """An integrate(a0, grid) from a velocity callable (the reference Euler loop)."""
    return lambda a0, grid: euler_integrate(velocity_fn, a0, grid)


def sample_errors(integrate: IntegrateFn, a0: Tensor, target: Tensor, n_values: Sequence[int], jump_t: float) -> dict[int, float]:
    """{N: MSE between the dense-jump sample with N velocity calls and `target`}, over rows and
    dimensions, from the same a0 for every N (so the N differ only in the solver)."""
    check_jump_t(jump_t)
    if a0.shape != target.shape:
        raise ValueError(f"a0 {tuple(a0.shape)} and target {tuple(target.shape)} must have the same shape")
    out = {}
    with torch.no_grad():
        for n in n_values:
            check_num_steps(n)
            sample = integrate(a0, dense_jump_grid(n, jump_t))
            out[int(n)] = float((sample.double() - target.double()).pow(2).mean())
    return out


def choose_n(errors: Mapping[int, float], tolerance: float = 0.02) -> int:
    """The smallest N whose error is at most (1 + tolerance) x the best error of the table."""
    if not errors:
        raise ValueError("the error table is empty")
    if not tolerance >= 0.0:
        raise ValueError(f"tolerance must be >= 0 (relative to the best error), got {tolerance!r}")
    best = min(errors.values())
    return min(n for n, e in errors.items() if e <= best * (1.0 + tolerance))


def choose_jump_t_by_error(
    integrate: IntegrateFn,
    a0: Tensor,
    target: Tensor,
    candidates: Sequence[float],
    n_values: Sequence[int],
) -> dict:
    """The "error" rule: the candidate jump_t with the lowest held-out MSE averaged over the N >= 2
    of `n_values` (ties: the earliest). Returns {"jump_t", "scores": {jump_t: mean MSE},
    "errors": {jump_t: {N: MSE}}}."""
    budgets = [n for n in n_values if n >= 2]
    if not budgets:
        raise ValueError(f"the error rule needs an N >= 2 in the N values (N = 1 ignores jump_t), got {list(n_values)}")
    if not candidates:
        raise ValueError("no candidate jump_t")
    errors = {float(c): sample_errors(integrate, a0, target, budgets, float(c)) for c in candidates}
    scores = {c: sum(e.values()) / len(e) for c, e in errors.items()}
    best = min(scores.values())
    return {"jump_t": next(c for c, s in scores.items() if s == best), "scores": scores, "errors": errors}


def choose_by_rollouts(scores: Mapping[tuple[float, int], float], tolerance: float = 0.02, prefer_jump_t: float = 0.5) -> dict:
    """The "rollouts" rule, on a table {(jump_t, N): validation score} (higher is better; N = 1
    ignores jump_t, so its cell may carry any jump_t and counts for every candidate).

    jump_t: the candidate with the highest score averaged over its N >= 2 (averaging over budgets
    damps episode noise); ties go to the one nearest `prefer_jump_t` (the paper's 0.5: no move
    without evidence). N: at that jump_t, the smallest N whose score is >= best - tolerance x |best|.
    Returns {"jump_t", "num_inference_steps", "jump_scores": {jump_t: mean score}, "by_n": {N: score}}.
    """
    if not tolerance >= 0.0:
        raise ValueError(f"tolerance must be >= 0 (relative to the best score), got {tolerance!r}")
    if not scores:
        raise ValueError("the rollout score table is empty")
    single = [s for (_, n), s in scores.items() if n == 1]
    jumps = sorted({float(j) for j, n in scores if n >= 2})
    if not jumps:  # only N = 1 was tried: there is no jump point to choose
        return {"jump_t": float(prefer_jump_t), "num_inference_steps": 1, "jump_scores": {}, "by_n": {1: single[0]}}
    jump_scores = {}
    for j in jumps:
        cells = [s for (jj, n), s in scores.items() if n >= 2 and float(jj) == j]
        jump_scores[j] = sum(cells) / len(cells)
    top = max(jump_scores.values())
    jump_t = min((j for j, s in jump_scores.items() if s == top), key=lambda j: (round(abs(j - prefer_jump_t), 9), j))
    by_n = {n: s for (j, n), s in scores.items() if n >= 2 and float(j) == jump_t}
    if single:
        by_n[1] = single[0]
    by_n = dict(sorted(by_n.items()))
    best = max(by_n.values())
    n = min(n for n, s in by_n.items() if s >= best - tolerance * abs(best))
    return {"jump_t": jump_t, "num_inference_steps": n, "jump_scores": jump_scores, "by_n": by_n}
