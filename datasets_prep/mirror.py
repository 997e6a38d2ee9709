"""Left-right mirrored copies of episodes, for envs whose body is exactly left-right symmetric.

Walker2d-v5's two legs are the same bodies, joints, actuators and (since v5) feet friction, lie in the
same plane and never collide with each other, so swapping the right and left leg in a state and in an
action maps a trajectory of the env onto another trajectory of the env with the same rewards. A
mirrored expert episode is then an episode of the mirrored expert: data augmentation that adds no
information beyond the symmetry. Walker2d-v4 is not symmetric (feet friction 0.9 vs 1.9) and is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from datasets_prep.errors import DatasetPrepError

if TYPE_CHECKING:
    from datasets_prep.writer import Frames


@dataclass(frozen=True)
class Mirror:
    """Index permutations: mirrored[..., i] = original[..., perm[i]] (each its own inverse)."""

    state: tuple[int, ...]
    action: tuple[int, ...]

    def to_dict(self) -> dict:
        return {"state_permutation": list(self.state), "action_permutation": list(self.action)}


def _swap(n: int, *blocks: tuple[int, int, int]) -> tuple[int, ...]:
    """The identity on range(n) with each (a, b, length) block pair swapped."""
    perm = list(range(n))
    for a, b, length in blocks:
        for k in range(length):
            perm[a + k], perm[b + k] = b + k, a + k
    return tuple(perm)


# Walker2d-v5 observation: qpos[1:] = (rootz, rooty, thigh, leg, foot, thigh_left, leg_left, foot_left),
# then qvel = (rootx, rootz, rooty, thigh, leg, foot, thigh_left, leg_left, foot_left); actions are
# (thigh, leg, foot, thigh_left, leg_left, foot_left) torques.
MIRRORS: dict[str, Mirror] = {
    "Walker2d-v5": Mirror(state=_swap(17, (2, 5, 3), (11, 14, 3)), action=_swap(6, (0, 3, 3))),
}


def mirror_for(env_id: str) -> Mirror:
    if env_id not in MIRRORS:
        raise DatasetPrepError(
            f"--mirror: no exact left-right symmetry is known for {env_id!r}; expected one of {sorted(MIRRORS)}"
        )
    return MIRRORS[env_id]


def mirror_frames(frames: Frames, mirror: Mirror) -> Frames:
    """The episode with its state and action columns permuted; rewards, ends and success unchanged."""
    state = np.ascontiguousarray(frames.state[:, list(mirror.state)])
    action = np.ascontiguousarray(frames.action[:, list(mirror.action)])
    return replace(frames, state=state, action=action)
