"""Another actor's actions at recorded states: DAgger's labels, for rollouts and for a source's own episodes.

`Rollouts(relabel=...)` labels the states a policy visits. `RelabelledSource` labels the states of episodes
already recorded, e.g. the expert's own, with a deterministic version of the actor that recorded them: the same
states, the recording's noise taken out (the pen expert recorded with a Gaussian around its mean action).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from datasets_prep.episodes import Episode, EpisodeSource
from datasets_prep.errors import DatasetPrepError


def relabelled_actions(relabel: Callable, obs: np.ndarray, low: np.ndarray, high: np.ndarray, what: str) -> np.ndarray:
    """The relabelling actor's actions at `obs`, clipped as the env would clip them; refuses a wrong shape or NaN."""
    label = np.asarray(relabel(obs.copy()), dtype=np.float64)
    if label.shape != (len(obs), low.shape[0]) or not np.isfinite(label).all():
        raise DatasetPrepError(
            f"{what} returned {label.shape} actions (finite: {bool(np.isfinite(label).all())}) for "
            f"{len(obs)} states; expected finite ({len(obs)}, {low.shape[0]}) actions"
        )
    return np.clip(label, low, high)


class RelabelledSource(EpisodeSource):
    """`source`'s episodes with `relabel`'s action at each recorded state in place of the recorded one,
    clipped to [low, high]; observations, rewards and successes stay the recording's."""

    def __init__(self, source: EpisodeSource, relabel: Callable, name: str, low, high):
        if not name:
            raise DatasetPrepError("RelabelledSource needs a name for its relabelling actor (recorded as relabelled_by)")
        self.source, self.relabel, self.name = source, relabel, name
        self.low, self.high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        self.env_id = source.env_id

    @property
    def episode_ids(self) -> list[int]:
        return self.source.episode_ids

    @property
    def episode_lengths(self) -> list[int]:
        return self.source.episode_lengths

    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        for ep in self.source.read(source_ids):
            what = f"relabel of episode {ep.source_id}"
            yield dataclasses.replace(ep, actions=relabelled_actions(self.relabel, ep.observations, self.low, self.high, what))

    def describe(self) -> dict:
        return {**self.source.describe(), "relabelled_by": self.name}
