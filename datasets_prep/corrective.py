"""Corrective copies of expert episodes, labelled through the simulator (`djfm-prep --corrective`).

Behaviour cloning from a few episodes fails where the policy drifts off the expert's states: the data
hold no action for a state the expert never visited. With the env's own dynamics an action can be
computed for such a state (as CCIL does with a learned model): perturb a recorded state s_t, then find
the correction d that, added to the expert's next `horizon` recorded actions, brings the simulator
closest to the recorded s_{t+horizon} (Gauss-Newton on finite-difference Jacobians, each step a bounded
linear least-squares problem); the label is a_t + d. The pairs (perturbed s_t, a_t + d) are labels the
expert never gave: a tracking controller's, not the expert's. This uses the simulator as a dynamics
oracle, which a real robot does not have; the expert data are still only the selected episodes.
Measured on Walker2d (docs/results.md): the corrections point almost orthogonally to the expert
actor's own response at the perturbed states, and 4 copies cost the ensemble 10-23 points of survival.

Only envs whose observation is the full simulator state are supported (`LAYOUTS`). Walker2d-v5 clips the
velocities it observes to +/-10; those are solved for from the next observation (`recover_state`), and a
step whose state cannot be recovered is left out of the copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datasets_prep.episodes import Episode
from datasets_prep.errors import DatasetPrepError


@dataclass(frozen=True)
class Layout:
    """How an env's observation holds its MuJoCo state: obs = (qpos[skip_qpos:], clip(qvel, +/-vel_clip))."""

    skip_qpos: int  # leading qpos entries the observation leaves out (set to 0: the dynamics ignore them)
    vel_clip: float


LAYOUTS: dict[str, Layout] = {"Walker2d-v5": Layout(skip_qpos=1, vel_clip=10.0)}


@dataclass(frozen=True)
class Corrective:
    """The user's --corrective C NOISE and --corrective-horizon H, for the labelling and the record."""

    copies: int
    noise: float  # perturbation std, as a fraction of each observation dim's std over the selected data
    horizon: int = 8
    seed: int = 0

    def __post_init__(self):
        if self.copies < 1:
            raise DatasetPrepError(f"--corrective copies {self.copies}; expected an integer >= 1")
        if not (np.isfinite(self.noise) and self.noise > 0):
            raise DatasetPrepError(f"--corrective noise {self.noise}; expected a finite fraction > 0")
        if self.horizon < 1:
            raise DatasetPrepError(f"--corrective-horizon {self.horizon}; expected an integer >= 1")

    def to_dict(self) -> dict:
        return {"copies": self.copies, "noise": self.noise, "horizon": self.horizon, "seed": self.seed}


def layout_for(env_id: str) -> Layout:
    if env_id not in LAYOUTS:
        raise DatasetPrepError(
            f"--corrective: the observation of {env_id!r} is not known to hold its full simulator state; "
            f"expected one of {sorted(LAYOUTS)}"
        )
    return LAYOUTS[env_id]


class Simulator:
    """Steps an env's MuJoCo model from a given state, exactly as `env.step` does, without its bookkeeping.

    Each rollout starts from freshly reset data, so equal inputs give equal outputs (the finite
    differences need that); the env's own warm start differs from this at the 1e-13 level.
    """

    def __init__(self, env_id: str):
        import gymnasium as gym
        import mujoco

        self.layout = layout_for(env_id)
        env = gym.make(env_id).unwrapped
        self._mujoco, self.model, self.data = mujoco, env.model, mujoco.MjData(env.model)
        self.frame_skip = env.frame_skip
        self.low, self.high = (np.asarray(b, dtype=np.float64) for b in env.model.actuator_ctrlrange.T)
        self.n_pos = env.model.nq - self.layout.skip_qpos

    def split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of an observation; the left-out qpos entries are 0 and the velocities as observed."""
        obs = np.asarray(obs, dtype=np.float64)
        qpos = np.concatenate([np.zeros(self.layout.skip_qpos), obs[: self.n_pos]])
        return qpos, obs[self.n_pos :].copy()

    def observe(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        c = self.layout.vel_clip
        return np.concatenate([qpos[self.layout.skip_qpos :], np.clip(qvel, -c, c)])

    def perturb(self, qpos: np.ndarray, qvel: np.ndarray, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state moved by `dz`, one entry per observation dim (the left-out qpos entries stay)."""
        moved = qpos.copy()
        moved[self.layout.skip_qpos :] += dz[: self.n_pos]
        return moved, qvel + dz[self.n_pos :]

    def rollout(self, qpos: np.ndarray, qvel: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The observation after taking `actions` (n, act_dim) in turn from (qpos, qvel)."""
        m, d, mj = self.model, self.data, self._mujoco
        mj.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = qpos, qvel
        for a in actions:
            d.ctrl[:] = a
            mj.mj_step(m, d, nstep=self.frame_skip)
        return self.observe(d.qpos, d.qvel)


def gauss_newton(residual, x0: np.ndarray, low, high, iters: int, eps: float, r0: np.ndarray | None = None):
    """Bounded Gauss-Newton: argmin ||residual(x)||^2 over low <= x <= high, from x0.

    Each step linearises by forward differences and solves the bounded linear least-squares problem;
    a step that does not lower the true residual is not taken. `r0` is residual(x0) where the caller
    has it already. Returns (x, residual(x)).
    """
    from scipy.optimize import lsq_linear

    x, r = x0.copy(), residual(x0) if r0 is None else r0
    for _ in range(iters):
        jac = np.empty((len(r), len(x)))
        for i in range(len(x)):
            dx = eps if x[i] + eps <= high[i] else -eps
            xi = x.copy()
            xi[i] += dx
            jac[:, i] = (residual(xi) - r) / dx
        step = lsq_linear(jac, -r, bounds=(low - x, high - x)).x
        x_new = np.clip(x + step, low, high)
        r_new = residual(x_new)
        if r_new @ r_new >= r @ r:
            break
        x, r = x_new, r_new
    return x, r


def recover_state(sim: Simulator, obs, action, next_obs, tol: float = 1e-6):
    """The (qpos, qvel) behind `obs`, its clipped velocities solved for so that `action` gives `next_obs`.

    Returns None where no velocity reproduces `next_obs` to within `tol` (max abs error).
    """
    qpos, qvel = sim.split(obs)
    c = sim.layout.vel_clip
    clipped = np.flatnonzero(np.abs(qvel) >= c)
    act, target = np.asarray(action, dtype=np.float64)[None], np.asarray(next_obs, dtype=np.float64)

    def residual(v):
        full = qvel.copy()
        full[clipped] = v
        return sim.rollout(qpos, full, act) - target

    if len(clipped) == 0:
        return (qpos, qvel) if np.abs(residual(qvel[clipped])).max() <= tol else None
    # a clipped velocity lies beyond the clip, on the side it was clipped to
    signs = np.sign(qvel[clipped])
    low = np.where(signs > 0, c, -100 * c)
    high = np.where(signs > 0, 100 * c, -c)
    v, r = gauss_newton(residual, qvel[clipped], low, high, iters=8, eps=1e-6)
    if np.abs(r).max() > tol:
        return None
    qvel[clipped] = v
    return qpos, qvel


def error_weights(std: np.ndarray) -> np.ndarray:
    """Per observation dim, 1 / its std over the data: the state error in units of the data's spread."""
    return 1.0 / np.maximum(std, 1e-6)


def corrective_action(sim: Simulator, qpos, qvel, actions, target, weights, iters: int = 2):
    """The expert's actions[0] plus the bounded correction d that, added to every one of `actions`
    (clipped to the bounds), best reaches `target`; the weighted residual there, and the residual of
    the expert's own actions (d = 0).

    One correction held over the horizon, rather than the first action alone: a single step has too
    little authority over the state, so its least-squares answer saturates (measured on Walker2d).
    `weights` scale each observation dim of the error.
    """
    actions = np.asarray(actions, dtype=np.float64)

    def residual(d):
        return weights * (sim.rollout(qpos, qvel, np.clip(actions + d, sim.low, sim.high)) - target)

    zero = np.zeros(actions.shape[1])
    r0 = residual(zero)
    low, high = sim.low - actions[0], sim.high - actions[0]
    d, r = gauss_newton(residual, zero, low, high, iters=iters, eps=1e-4, r0=r0)
    return np.clip(actions[0] + d, sim.low, sim.high), r, r0


@dataclass(frozen=True)
class CorrectiveStats:
    """What the labelling did, for the record: how many steps it could use and how much it corrected."""

    steps: int  # steps of the selected episodes with a target `horizon` steps ahead
    recovered: int  # of those, steps whose full state was recovered (the rest are left out)
    labels: int  # (perturbed state, action) pairs written
    mean_abs_change: float  # mean |corrective action - expert action| over the labels and action dims
    mean_error_ratio: float  # mean of (error after the corrective action) / (after the expert's action)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def corrective_episodes(
    episodes: list[Episode], env_id: str, config: Corrective, progress=None
) -> tuple[list[Episode], CorrectiveStats]:
    """`config.copies` corrective copies of each episode, in order (copy 0 of every episode, then copy 1...).

    A copy holds one (perturbed state, corrective action) pair per recovered step, with that step's
    reward, and ends (done) at its last pair; it is not a trajectory, so it is only meant for policies
    that read one observation and predict one action (horizon 1, one observation step).
    """
    sim = Simulator(env_id)
    h = config.horizon
    for ep in episodes:
        if len(ep) < h + 1:
            raise DatasetPrepError(
                f"--corrective-horizon {h}: episode {ep.source_id} has {len(ep)} steps; expected at least {h + 1}"
            )
    rng = np.random.default_rng(config.seed)
    all_obs = np.concatenate([np.asarray(ep.observations, dtype=np.float64) for ep in episodes])
    std = all_obs.std(axis=0)
    weights = error_weights(std)
    per_copy: list[list[Episode]] = [[] for _ in range(config.copies)]
    steps = recovered = 0
    changes, ratios = [], []
    for ep in episodes:
        obs = np.asarray(ep.observations, dtype=np.float64)
        act = np.asarray(ep.actions, dtype=np.float64)
        rows: list[list[tuple[int, np.ndarray, np.ndarray]]] = [[] for _ in range(config.copies)]
        for t in range(len(ep) - h):
            steps += 1
            state = recover_state(sim, obs[t], act[t], obs[t + 1])
            if progress is not None:
                progress.update(1)
            if state is None:
                continue
            recovered += 1
            qpos, qvel = state
            for c in range(config.copies):
                q, v = sim.perturb(qpos, qvel, config.noise * std * rng.standard_normal(len(std)))
                a, r, r0 = corrective_action(sim, q, v, act[t : t + h], obs[t + h], weights)
                changes.append(np.abs(a - act[t]).mean())
                ratios.append(np.linalg.norm(r) / max(np.linalg.norm(r0), 1e-12))
                rows[c].append((t, sim.observe(q, v), a))
        for c in range(config.copies):
            if rows[c]:
                per_copy[c].append(_as_episode(ep, rows[c]))
    labels = len(changes)
    if labels == 0:
        raise DatasetPrepError(
            f"--corrective: no step of the selected episodes could be labelled ({steps} steps with a target "
            f"{h} steps ahead, none whose state could be recovered from the observations)"
        )
    stats = CorrectiveStats(steps, recovered, labels, float(np.mean(changes)), float(np.mean(ratios)))
    return [ep for copy in per_copy for ep in copy], stats


def _as_episode(ep: Episode, rows: list[tuple[int, np.ndarray, np.ndarray]]) -> Episode:
    idx = np.array([t for t, _, _ in rows])
    obs = np.stack([o for _, o, _ in rows]).astype(ep.observations.dtype)
    act = np.stack([a for _, _, a in rows]).astype(ep.actions.dtype)
    dones = np.zeros(len(idx), dtype=bool)
    dones[-1] = True
    succ = None if ep.successes is None else ep.successes[idx]
    return Episode(ep.source_id, obs, act, ep.rewards[idx], dones, succ, terminated=False)
