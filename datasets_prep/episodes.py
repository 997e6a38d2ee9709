"""The plain-numpy episode both sources yield, and the episode selection (`--episodes` / `--max-frames`).

Sources only read; the selection and all checks live here and in `writer.py`, so Minari and D4RL
inputs are treated exactly the same way.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from datasets_prep.errors import DatasetPrepError


@dataclass(frozen=True)
class Episode:
    """One episode, aligned per step: observation before the action, reward/done/success after it.

    `source_id` is the episode's id in the source (the Minari episode id, or its position in the
    D4RL file), so error messages and metadata can point back at the original data.
    """

    source_id: int
    observations: np.ndarray  # (T, obs_dim), any float dtype
    actions: np.ndarray  # (T, act_dim)
    rewards: np.ndarray  # (T,)
    dones: np.ndarray  # (T,) bool: terminated or truncated after this step
    successes: np.ndarray | None = None  # (T,) bool, only where the source records success
    # the source flags the last step a termination (the env ended it, e.g. a fall), not a time limit;
    # None where the source cannot tell the two apart
    terminated: bool | None = False

    def __len__(self) -> int:
        return len(self.actions)

    def head(self, n: int) -> Episode:
        """The first n steps (`--max-frames`, `--trim-failed`); the cut keeps the per-step values as they are.

        A cut episode no longer ends where the source's did, so it is not `terminated`.
        """
        return self._steps(slice(0, n), self.terminated if n >= len(self) else False)

    def tail(self, n: int) -> Episode:
        """The last n steps (`--repeat-failed`): they end where the episode does, termination included."""
        return self._steps(slice(len(self) - n, len(self)), self.terminated)

    def _steps(self, cut: slice, terminated: bool | None) -> Episode:
        """The steps in `cut`, every per-step array sliced alike."""
        succ = None if self.successes is None else self.successes[cut]
        obs, act, rew, done = self.observations[cut], self.actions[cut], self.rewards[cut], self.dones[cut]
        return Episode(self.source_id, obs, act, rew, done, succ, terminated)


@dataclass(frozen=True)
class Selection:
    """Which source episodes to convert, in order, and how many steps of each (the last may be cut)."""

    source_ids: tuple[int, ...]
    lengths: tuple[int, ...]
    episodes: int | None = None  # the user's --episodes, for the record
    max_frames: int | None = None  # the user's --max-frames, for the record
    last_cut: bool = False  # True when --max-frames cut the last episode short
    min_return: float | None = None  # the user's --min-return, for the record
    dropped: tuple[tuple[int, float], ...] = ()  # (source id, return) of the episodes --min-return dropped
    trim_failed: int | None = None  # the user's --trim-failed, for the record
    trimmed: tuple[tuple[int, int], ...] = ()  # (source id, length before the trim) of the trimmed episodes
    repeat_failed: tuple[int, int] | None = None  # the user's --repeat-failed K C, for the record
    repeated: tuple[int, ...] = ()  # source ids whose last K steps are appended C times

    @property
    def num_frames(self) -> int:
        return int(sum(self.lengths))

    def to_dict(self) -> dict:
        return {
            "episodes": self.episodes,
            "max_frames": self.max_frames,
            "source_episode_ids": list(self.source_ids),
            "num_episodes": len(self.source_ids),
            "num_frames": self.num_frames,
            "last_episode_cut": self.last_cut,
            "min_return": self.min_return,
            "dropped_by_min_return": [{"source_id": sid, "return": ret} for sid, ret in self.dropped],
            "trim_failed": self.trim_failed,
            "trimmed_episodes": [{"source_id": sid, "length": n} for sid, n in self.trimmed],
            "repeat_failed": None
            if self.repeat_failed is None
            else {
                "steps": self.repeat_failed[0],
                "copies": self.repeat_failed[1],
                "source_ids": list(self.repeated),
            },
        }

    @property
    def repeated_frames(self) -> int:
        """Frames `--repeat-failed` appends after the selected episodes (and their mirrors)."""
        return (
            0
            if self.repeat_failed is None
            else self.repeat_failed[0] * self.repeat_failed[1] * len(self.repeated)
        )


def select_episodes(
    source_ids: Sequence[int],
    lengths: Sequence[int],
    *,
    episodes: int | None = None,
    max_frames: int | None = None,
) -> Selection:
    """The first `episodes` episodes, or the first `max_frames` steps (cutting the last episode).

    "First" means the order the source defines (numeric episode id for Minari, file order for D4RL):
    the paper trains on the first 8 Walker2d and 30 pen episodes.
    """
    if episodes is not None and max_frames is not None:
        raise DatasetPrepError("give either --episodes or --max-frames, not both")
    total = len(source_ids)
    if episodes is not None:
        if episodes < 1:
            raise DatasetPrepError(f"--episodes {episodes}: empty selection, expected at least 1 episode")
        if episodes > total:
            raise DatasetPrepError(f"--episodes {episodes}: the source has only {total} episodes")
        return Selection(tuple(source_ids[:episodes]), tuple(lengths[:episodes]), episodes=episodes)
    if max_frames is not None:
        return _select_frames(source_ids, lengths, max_frames)
    if total == 0 or sum(lengths) == 0:
        raise DatasetPrepError("empty selection: the source has no episodes (0 frames)")
    return Selection(tuple(source_ids), tuple(lengths))


def filter_by_return(selection: Selection, returns: Sequence[float], min_return: float) -> Selection:
    """Keeps the selected episodes whose return (over their selected steps) is >= `min_return`.

    Filtered behaviour cloning: leaves out the expert's failed episodes (a Walker2d fall, a pen that
    never reaches the goal) so the policy does not imitate them; docs/results.md measures it (it hurt
    Walker2d, it was level on pen). The pool stays the user's selection (the paper's first K), so the
    kept episodes are a subset of it, in the same order; what was dropped is recorded.
    """
    if not np.isfinite(min_return):
        raise DatasetPrepError(f"--min-return {min_return}: expected a finite number")
    if len(returns) != len(selection.source_ids):
        raise DatasetPrepError(f"{len(returns)} returns for {len(selection.source_ids)} selected episodes")
    for sid, ret in zip(selection.source_ids, returns, strict=True):
        if not np.isfinite(ret):
            raise DatasetPrepError(f"episode {sid}: its return is {ret}; --min-return needs finite rewards")
    keep = [i for i, ret in enumerate(returns) if ret >= min_return]
    if not keep:
        raise DatasetPrepError(
            f"--min-return {min_return:g} drops all {len(returns)} selected episodes "
            f"(returns {min(returns):,.1f} to {max(returns):,.1f}); expected at least one to be kept"
        )
    last = len(returns) - 1
    return replace(
        selection,
        source_ids=tuple(selection.source_ids[i] for i in keep),
        lengths=tuple(selection.lengths[i] for i in keep),
        last_cut=selection.last_cut and last in keep,
        min_return=float(min_return),
        dropped=tuple(
            (int(selection.source_ids[i]), float(ret)) for i, ret in enumerate(returns) if ret < min_return
        ),
    )


def _select_frames(source_ids: Sequence[int], lengths: Sequence[int], max_frames: int) -> Selection:
    """Whole episodes while they fit, then the head of the next one, so the total is exactly min(M, all)."""
    if max_frames < 1:
        raise DatasetPrepError(f"--max-frames {max_frames}: empty selection, expected at least 1 frame")
    ids, lens, left = [], [], max_frames
    for sid, n in zip(source_ids, lengths, strict=True):
        if left <= 0:
            break
        take = min(int(n), left)
        if take > 0:
            ids.append(sid)
            lens.append(take)
        left -= take
    if not ids:
        raise DatasetPrepError("empty selection: the source has no episodes (0 frames)")
    cut = lens[-1] < lengths[len(ids) - 1]
    return Selection(tuple(ids), tuple(lens), max_frames=max_frames, last_cut=cut)


class EpisodeSource(abc.ABC):
    """What the writer needs from a source: ids and lengths up front (cheap), then episodes on demand."""

    #: the gymnasium env id the data comes from, if the source knows it (Minari does, D4RL files do not)
    env_id: str | None = None

    @property
    @abc.abstractmethod
    def episode_ids(self) -> list[int]:
        """Episode ids in the order "first K" refers to."""

    @property
    @abc.abstractmethod
    def episode_lengths(self) -> list[int]:
        """Steps per episode (actions, not observations), aligned with `episode_ids`."""

    @abc.abstractmethod
    def read(self, source_ids: Sequence[int]) -> Iterator[Episode]:
        """Yields the given episodes in the given order."""

    @abc.abstractmethod
    def describe(self) -> dict:
        """Provenance recorded in the output's metadata (kind, dataset id or file, versions)."""


def iter_selected(source: EpisodeSource, selection: Selection) -> Iterator[Episode]:
    """The selected episodes, each cut to its selected length (a `--max-frames` cut, a `--trim-failed` trim).

    An episode whose length differs from the source's own index (Minari's `total_steps`) is an
    inconsistent file: refused rather than silently cut or padded.
    """
    declared = dict(zip(source.episode_ids, source.episode_lengths, strict=True))
    for ep, n in zip(source.read(selection.source_ids), selection.lengths, strict=True):
        if len(ep) != declared[ep.source_id]:
            raise DatasetPrepError(
                f"episode {ep.source_id}: {len(ep)} steps, but the source's index says "
                f"{declared[ep.source_id]}; the file is inconsistent"
            )
        yield ep if len(ep) == n else ep.head(n)


def trim_failures(selection: Selection, terminated: Sequence[bool | None], steps: int) -> Selection:
    """Drops the last `steps` steps of each selected episode that ended in a termination (a fall).

    Filtered BC at the step level: leaves out the expert's approach to a fall but keeps the rest of the
    failed episode, which `--min-return` would throw away (one Walker2d expert episode of the paper's
    first 8 falls at step 477). Measured, it hurt Walker2d: those steps are recovery data the policies
    need (docs/results.md). Episodes that ran to the time limit are kept whole; an episode that `steps`
    would empty is refused, not dropped.
    """
    if steps < 1:
        raise DatasetPrepError(f"--trim-failed {steps}: expected a number of steps >= 1")
    _check_terminations(selection, terminated, "--trim-failed")
    lengths, trimmed = list(selection.lengths), []
    for i, (sid, term) in enumerate(zip(selection.source_ids, terminated, strict=True)):
        if not term:
            continue
        if lengths[i] <= steps:
            raise DatasetPrepError(
                f"--trim-failed {steps}: episode {sid} ended in a termination after {lengths[i]} steps, and "
                f"trimming would leave nothing of it; expected fewer than {lengths[i]} steps"
            )
        trimmed.append((int(sid), lengths[i]))
        lengths[i] -= steps
    return replace(selection, lengths=tuple(lengths), trim_failed=int(steps), trimmed=tuple(trimmed))


def repeat_failures(
    selection: Selection, terminated: Sequence[bool | None], steps: int, copies: int
) -> Selection:
    """Marks the last `steps` steps of each selected failed episode (a termination) for `copies` repeats.

    Oversampling the approach to a fall: those are the only off-balance states in expert data, and
    trimming them from the Walker2d set hurt (docs/results.md), so this asks whether more weight on them
    helps. The originals stay as they are; each copy is an episode of its own, after them.
    """
    if steps < 1 or copies < 1:
        raise DatasetPrepError(f"--repeat-failed {steps} {copies}: expected K >= 1 steps and C >= 1 copies")
    _check_terminations(selection, terminated, "--repeat-failed")
    repeated = []
    for sid, n, term in zip(selection.source_ids, selection.lengths, terminated, strict=True):
        if not term:
            continue
        if n < steps:
            raise DatasetPrepError(
                f"--repeat-failed {steps} {copies}: episode {sid} ended in a termination after {n} steps; "
                f"expected K <= {n}"
            )
        repeated.append(int(sid))
    return replace(selection, repeat_failed=(int(steps), int(copies)), repeated=tuple(repeated))


def _check_terminations(selection: Selection, terminated: Sequence[bool | None], option: str) -> None:
    """One flag per selected episode, and none unknown: a fall cannot be told from a time limit otherwise."""
    if len(terminated) != len(selection.source_ids):
        raise DatasetPrepError(
            f"{len(terminated)} termination flags for {len(selection.source_ids)} selected episodes"
        )
    unknown = [sid for sid, term in zip(selection.source_ids, terminated, strict=True) if term is None]
    if unknown:
        raise DatasetPrepError(
            f"{option}: the source does not say whether episode(s) {', '.join(map(str, unknown))} ended "
            "in a termination or a time limit (no terminals/terminations flag); expected a source that "
            "records it"
        )
