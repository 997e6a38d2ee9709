"""D4RL files: the flat `.hdf5` (one array per key) and the decision-transformer `.pkl` (episode list).

D4RL files do not name a gymnasium env (their ids, e.g. `walker2d-expert-v2`, are gym<=0.21 ids), so the
user passes `--env` and the writer checks the data against it.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from datasets_prep.episodes import Episode, EpisodeSource
from datasets_prep.errors import DatasetPrepError

REQUIRED_KEYS = ("observations", "actions", "rewards", "terminals")
# D4RL's per-step success flag (Adroit: infos/goal_achieved); `success` for files written by newer tools.
SUCCESS_KEYS = ("infos/goal_achieved", "infos/success", "goal_achieved", "success")
HDF5_SUFFIXES = (".hdf5", ".h5")
PICKLE_SUFFIXES = (".pkl", ".pickle")


def split_points(terminals: np.ndarray, timeouts: np.ndarray | None) -> list[tuple[int, int]]:
    """[start, end) of each episode: an episode ends after a step flagged terminal or timeout.

    Steps after the last flag form a final, unfinished episode (kept; its last step is not done).
    """
    ends = np.asarray(terminals, dtype=bool).copy()
    if timeouts is not None:
        ends |= np.asarray(timeouts, dtype=bool)
    stops = (np.flatnonzero(ends) + 1).tolist()
    n = len(ends)
    if not stops or stops[-1] != n:
        stops.append(n)
    starts = [0, *stops[:-1]]
    return [(s, e) for s, e in zip(starts, stops, strict=True) if e > s]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


class D4RLSource(EpisodeSource):
    """A D4RL `.hdf5` or `.pkl` file; episodes in file order."""

    env_id = None  # D4RL files do not name a gymnasium env: the writer uses --env

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise DatasetPrepError(f"D4RL file {self.path} not found")
        suffix = self.path.suffix.lower()
        if suffix in HDF5_SUFFIXES:
            self.format = "hdf5"
            self._reader = _FlatHdf5(self.path)
        elif suffix in PICKLE_SUFFIXES:
            self.format = "pkl"
            self._reader = _EpisodePickle(self.path)
        else:
            raise DatasetPrepError(
                f"D4RL file {self.path}: unknown suffix {suffix!r}; expected one of "
                f"{HDF5_SUFFIXES + PICKLE_SUFFIXES}"
            )

    @property
    def episode_ids(self) -> list[int]:
        return list(range(self._reader.num_episodes))

    @property
    def episode_lengths(self) -> list[int]:
        return self._reader.lengths

    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        return self._reader.read(source_ids)

    def describe(self) -> dict:
        return {
            "kind": "d4rl",
            "format": self.format,
            "file": str(self.path.resolve()),
            "file_name": self.path.name,
            "file_bytes": self.path.stat().st_size,
            "sha256": _sha256(self.path),
            "total_episodes": self._reader.num_episodes,
            "total_steps": int(sum(self._reader.lengths)),
        }


class _FlatHdf5:
    """The flat D4RL layout: N steps per key, split into episodes at terminals/timeouts."""

    def __init__(self, path: Path):
        import h5py

        self.path = path
        try:
            with h5py.File(path, "r") as f:
                missing = [k for k in REQUIRED_KEYS if k not in f]
                if missing:
                    raise DatasetPrepError(
                        f"D4RL file {path}: missing {missing}; expected datasets {list(REQUIRED_KEYS)} "
                        "(and optionally timeouts)"
                    )
                n = len(f["actions"])
                self.success_key = next((k for k in SUCCESS_KEYS if k in f), None)
                keys = [
                    *REQUIRED_KEYS,
                    *(["timeouts"] if "timeouts" in f else []),
                    *filter(None, [self.success_key]),
                ]
                for key in keys:
                    if len(f[key]) != n:
                        raise DatasetPrepError(
                            f"D4RL file {path}: {key} has {len(f[key])} entries, actions has {n}; "
                            "expected one per step"
                        )
                timeouts = f["timeouts"][:] if "timeouts" in f else None
                self.bounds = split_points(f["terminals"][:], timeouts)
        except OSError as exc:
            raise DatasetPrepError(f"D4RL file {path}: not a readable HDF5 file ({exc})") from exc

    @property
    def num_episodes(self) -> int:
        return len(self.bounds)

    @property
    def lengths(self) -> list[int]:
        return [e - s for s, e in self.bounds]

    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        import h5py

        with h5py.File(self.path, "r") as f:
            for i in source_ids:
                s, e = self.bounds[i]
                dones = f["terminals"][s:e].astype(bool)
                if "timeouts" in f:
                    dones |= f["timeouts"][s:e].astype(bool)
                succ = f[self.success_key][s:e].astype(bool) if self.success_key else None
                terminated = bool(e > s and f["terminals"][e - 1])
                yield Episode(
                    i, f["observations"][s:e], f["actions"][s:e], f["rewards"][s:e], dones, succ, terminated
                )


def _ends_in_termination(ep: dict, flags: np.ndarray) -> bool | None:
    """Whether a pickled episode's last step is a termination; None when only `dones` is stored."""
    if not len(flags):
        return False
    if "terminals" in ep:
        return bool(flags[-1])
    if "timeouts" in ep:
        return bool(flags[-1] and not np.asarray(ep["timeouts"], dtype=bool)[-1])
    return None


class _EpisodePickle:
    """The decision-transformer layout: a list of per-episode dicts, each a complete episode.

    Each dict was cut at a terminal or a timeout, and the timeout flag is not stored, so the last
    step of every episode is marked done.
    """

    def __init__(self, path: Path):
        # pickle runs code from the file: only convert files you trust (as with any D4RL .pkl).
        try:
            with path.open("rb") as f:
                data = pickle.load(f)
        except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
            raise DatasetPrepError(f"D4RL file {path}: not a readable pickle ({exc})") from exc
        if not isinstance(data, list | tuple) or not all(isinstance(d, dict) for d in data):
            raise DatasetPrepError(
                f"D4RL file {path}: holds {type(data).__name__}; expected a list of per-episode dicts"
            )
        for i, ep in enumerate(data):
            missing = [k for k in ("observations", "actions", "rewards") if k not in ep]
            if missing or not ({"terminals", "dones"} & ep.keys()):
                raise DatasetPrepError(
                    f"D4RL file {path}: episode {i} lacks {missing or ['terminals']}; expected keys "
                    "observations, actions, rewards, terminals"
                )
        self.episodes = data

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    @property
    def lengths(self) -> list[int]:
        return [len(ep["actions"]) for ep in self.episodes]

    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        for i in source_ids:
            ep = self.episodes[i]
            dones = np.asarray(ep.get("terminals", ep.get("dones")), dtype=bool).copy()
            terminated = _ends_in_termination(ep, dones)
            if "timeouts" in ep:
                dones |= np.asarray(ep["timeouts"], dtype=bool)
            if len(dones):
                dones[-1] = True
            succ_key = next((k for k in SUCCESS_KEYS if k in ep), None)
            succ = np.asarray(ep[succ_key], dtype=bool) if succ_key else None
            yield Episode(
                i,
                np.asarray(ep["observations"]),
                np.asarray(ep["actions"]),
                np.asarray(ep["rewards"]),
                dones,
                succ,
                terminated,
            )
