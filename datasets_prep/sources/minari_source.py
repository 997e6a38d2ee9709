"""Minari datasets, read through the `minari` library (so MINARI_DATASETS_PATH and local ids just work)."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence

import numpy as np

from datasets_prep.episodes import Episode, EpisodeSource
from datasets_prep.errors import DatasetPrepError

# Info keys that mean "the task was solved at this step" (Adroit: success; robotics goal envs: is_success).
SUCCESS_INFO_KEYS = ("success", "is_success")


def _load(dataset_id: str):
    """`minari.load_dataset` without download; a missing id becomes a message that says where it looked."""
    import minari
    from minari.storage.datasets_root_dir import get_dataset_path

    try:
        return minari.load_dataset(dataset_id, download=False)
    except FileNotFoundError as exc:
        root = os.environ.get("MINARI_DATASETS_PATH", "~/.minari/datasets (MINARI_DATASETS_PATH unset)")
        local = sorted(minari.list_local_datasets())
        raise DatasetPrepError(
            f"unknown Minari dataset id {dataset_id!r}: not found at {get_dataset_path(dataset_id)} "
            f"(datasets root {root}); local datasets: {local or 'none'}. "
            f"Download it first with `minari download {dataset_id}`, or set MINARI_DATASETS_PATH"
        ) from exc
    except (ValueError, KeyError, OSError) as exc:
        raise DatasetPrepError(f"cannot read Minari dataset {dataset_id!r}: {exc}") from exc


def _check_box(space, what: str, dataset_id: str) -> None:
    """Only flat Box spaces map to a single state/action vector."""
    import gymnasium as gym

    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise DatasetPrepError(
            f"Minari dataset {dataset_id!r} has {what} space {space}; expected a flat Box (state-only data)"
        )


def success_from_infos(infos: dict | None, n_steps: int) -> np.ndarray | None:
    """Per-step success from Minari infos, which hold T+1 entries (the reset info first)."""
    if not infos:
        return None
    for key in SUCCESS_INFO_KEYS:
        if key in infos:
            values = np.asarray(infos[key]).reshape(-1)
            return values[len(values) - n_steps :].astype(bool)
    return None


class MinariSource(EpisodeSource):
    """A local Minari dataset; episodes come in numeric id order (h5py lists keys alphabetically)."""

    def __init__(self, dataset_id: str):
        self.dataset_id = dataset_id
        self._ds = _load(dataset_id)
        _check_box(self._ds.observation_space, "observation", dataset_id)
        _check_box(self._ds.action_space, "action", dataset_id)
        spec = self._ds.env_spec
        self.env_id = spec.id if spec is not None else None
        self._ids = sorted(int(i) for i in self._ds.episode_indices)
        self._lengths = [int(m["total_steps"]) for m in self._ds.storage.get_episode_metadata(self._ids)]

    @property
    def episode_ids(self) -> list[int]:
        return list(self._ids)

    @property
    def episode_lengths(self) -> list[int]:
        return list(self._lengths)

    @property
    def action_space(self):
        """The dataset's action Box (its bounds clip a relabelled action as the env would)."""
        return self._ds.action_space

    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        """Drops the final observation: Minari stores T+1 (it is the state after the last action)."""
        for ep in self._ds.iterate_episodes(list(source_ids)):
            n = len(ep.actions)
            if len(ep.observations) != n + 1:
                raise DatasetPrepError(
                    f"episode {ep.id}: {len(ep.observations)} observations for {n} actions; "
                    "expected T+1 (Minari stores the final observation)"
                )
            yield Episode(
                source_id=int(ep.id),
                observations=ep.observations[:-1],
                actions=ep.actions,
                rewards=ep.rewards,
                dones=np.logical_or(ep.terminations, ep.truncations),
                successes=success_from_infos(ep.infos, n),
                terminated=bool(n and ep.terminations[-1]),
            )

    def describe(self) -> dict:
        ds = self._ds
        return {
            "kind": "minari",
            "dataset_id": self.dataset_id,
            "minari_version": ds.minari_version,
            "total_episodes": int(ds.total_episodes),
            "total_steps": int(ds.total_steps),
            "env_spec": ds.env_spec.to_json() if ds.env_spec is not None else None,
            "algorithm_name": ds.storage.metadata.get("algorithm_name"),
            "author": _jsonable(ds.storage.metadata.get("author")),
        }


def _jsonable(value):
    """Minari metadata may hold sets or numpy values; the provenance file is JSON."""
    if isinstance(value, set | tuple):
        return sorted(map(str, value))
    if isinstance(value, np.generic):
        return value.item()
    return value
