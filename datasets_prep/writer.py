"""The one writer both sources feed: checks every episode, writes a LeRobotDataset v3, publishes atomically.

Atomicity: the dataset is built in a hidden sibling directory of the output (same filesystem) and
renamed into place only after `finalize()`; any failure, including Ctrl-C, removes it, so a user never
finds a half-written dataset that LeRobot would load.

Speed: LeRobot's `add_frame` path runs about 1,100 frames/s, mostly in `embed_images`, which LeRobot
0.6.1 runs on every episode even without images. The default `method="episodes"` hands LeRobot's
writer whole episodes through `save_episode(episode_data=...)` (the buffer `add_frame` would have
built) and skips that no-op for state-only data: ~15,000 frames/s. `method="frames"` keeps LeRobot's
per-frame path; tests check both write identical files. Figures: docs/datasets_prep.md.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import os
import shutil
import sys
import time
import uuid
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from itertools import chain
from pathlib import Path

import numpy as np

from datasets_prep import __version__
from datasets_prep.corrective import Corrective, corrective_episodes, layout_for
from datasets_prep.envs import EnvInfo, env_info
from datasets_prep.episodes import (
    Episode,
    EpisodeSource,
    Selection,
    filter_by_return,
    iter_selected,
    repeat_failures,
    select_episodes,
    trim_failures,
)
from datasets_prep.errors import DatasetPrepError
from datasets_prep.metadata import write_source_metadata
from datasets_prep.mirror import Mirror, mirror_for, mirror_frames
from datasets_prep.rollouts import Rollouts, env_family, policy_rollouts

METHODS = ("episodes", "frames")


@dataclass(frozen=True)
class Frames:
    """An episode after validation, in the dtypes the LeRobot features declare."""

    source_id: int
    state: np.ndarray  # (T, D) float32
    action: np.ndarray  # (T, A) float32
    reward: np.ndarray  # (T, 1) float32
    done: np.ndarray  # (T, 1) bool
    success: np.ndarray | None  # (T, 1) bool

    def __len__(self) -> int:
        return len(self.action)


@dataclass(frozen=True)
class ConversionResult:
    """What was written, for the CLI summary and the benchmark."""

    root: Path
    repo_id: str
    num_episodes: int
    num_frames: int
    seconds: float
    dropped: tuple[int, ...] = ()  # source ids --min-return left out
    trimmed: tuple[int, ...] = ()  # source ids --trim-failed cut short
    repeated: tuple[int, ...] = ()  # source ids whose last steps --repeat-failed appended
    corrective: dict | None = None  # --corrective: its settings and what the labelling did
    rollouts: dict | list[dict] | None = None  # --rollouts: the policy, its settings and what was kept (a list: rounds)

    @property
    def frames_per_second(self) -> float:
        return self.num_frames / self.seconds if self.seconds > 0 else float("inf")


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------


def _check_finite(values: np.ndarray, what: str, source_id: int) -> None:
    """Names the first non-finite value by episode and step, since one NaN poisons the normalisation stats."""
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    first = np.argwhere(bad)[0]
    where = f"step {int(first[0])}" + (f", index {int(first[1])}" if values.ndim > 1 else "")
    n_steps = int(bad.reshape(len(bad), -1).any(axis=1).sum())
    raise DatasetPrepError(
        f"episode {source_id}, {where}: {what} is {values[tuple(first)]}; expected finite values "
        f"({n_steps} step(s) of this episode have non-finite {what}s)"
    )


def _check_width(values: np.ndarray, what: str, expected: tuple[int, ...], ep: Episode, env_id: str) -> None:
    """Obs/action widths must match the env, or a policy trained on the data cannot run in it."""
    if values.ndim != 2 or tuple(values.shape[1:]) != expected:
        raise DatasetPrepError(
            f"episode {ep.source_id}: {what} have shape {tuple(values.shape)}, but env {env_id} expects "
            f"(steps, {', '.join(map(str, expected))}); is --env right for this data?"
        )


def _check_lengths(ep: Episode) -> None:
    """Every per-step array must have one entry per action."""
    n = len(ep.actions)
    fields = {"observations": ep.observations, "rewards": ep.rewards, "dones": ep.dones}
    if ep.successes is not None:
        fields["successes"] = ep.successes
    for name, arr in fields.items():
        if len(arr) != n:
            raise DatasetPrepError(
                f"episode {ep.source_id}: {len(arr)} {name} for {n} actions; expected one per step"
            )
    if n == 0:
        raise DatasetPrepError(f"episode {ep.source_id} has 0 steps; expected at least 1")


def validate_episode(ep: Episode, env: EnvInfo) -> Frames:
    """Checks one episode against the env and casts it to the dataset's dtypes.

    Finiteness is checked after the float32 cast: a finite float64 beyond float32's range would
    otherwise become inf in the dataset.
    """
    _check_lengths(ep)
    obs = np.asarray(ep.observations)
    act = np.asarray(ep.actions)
    _check_width(obs, "observations", env.observation_shape, ep, env.env_id)
    _check_width(act, "actions", env.action_shape, ep, env.env_id)
    with np.errstate(over="ignore"):  # an overflow to inf is reported below, by episode and step
        state = np.ascontiguousarray(obs, dtype=np.float32)
        action = np.ascontiguousarray(act, dtype=np.float32)
        reward = np.asarray(ep.rewards, dtype=np.float32).reshape(-1, 1)
    _check_finite(state, "observation", ep.source_id)
    _check_finite(action, "action", ep.source_id)
    _check_finite(reward[:, 0], "reward", ep.source_id)
    done = np.asarray(ep.dones, dtype=bool).reshape(-1, 1)
    success = None if ep.successes is None else np.asarray(ep.successes, dtype=bool).reshape(-1, 1)
    return Frames(ep.source_id, state, action, reward, done, success)


# ---------------------------------------------------------------------------------------------
# LeRobot features and the two write paths
# ---------------------------------------------------------------------------------------------


def lerobot_features(env: EnvInfo, with_success: bool) -> dict:
    """The dataset schema: state-only observation, action, and the per-step outcome columns."""
    features = {
        "observation.state": {"dtype": "float32", "shape": env.observation_shape, "names": None},
        "action": {"dtype": "float32", "shape": env.action_shape, "names": None},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
    }
    if with_success:
        features["next.success"] = {"dtype": "bool", "shape": (1,), "names": None}
    return features


def _columns(frames: Frames) -> dict[str, np.ndarray]:
    cols = {
        "observation.state": frames.state,
        "action": frames.action,
        "next.reward": frames.reward,
        "next.done": frames.done,
    }
    if frames.success is not None:
        cols["next.success"] = frames.success
    return cols


def episode_buffer(
    frames: Frames, episode_index: int, fps: int, task: str, feature_order: Iterable[str]
) -> dict:
    """The buffer `add_frame` would have built for this episode: same keys, same order, same values.

    Key order matters: LeRobot lays out the per-episode stats columns in buffer order. `index` and
    `task_index` are placeholders that `save_episode` fills in.
    """
    n = len(frames)
    values = {
        "episode_index": episode_index,
        "frame_index": np.arange(n),
        "timestamp": np.arange(n) / fps,
        "index": None,
        "task_index": None,
        **_columns(frames),
    }
    return {"size": n, "task": [task] * n, **{key: values[key] for key in feature_order}}


@contextlib.contextmanager
def _state_only_fast_path(features: dict) -> Iterator[None]:
    """Skips LeRobot's `embed_images` while writing a dataset that has no image or video column.

    LeRobot 0.6.1 runs it on every episode: a row-by-row `datasets.map` that copies each frame to
    embed image bytes, about 1 ms per frame (15 minutes for 1M frames) and a no-op without images.
    Patched for the duration of one conversion only; tests check the files are identical to the
    unpatched `add_frame` path. Without the hook (a later LeRobot), this is just the normal path.
    """
    from lerobot.datasets import dataset_writer

    has_media = any(ft["dtype"] in ("image", "video") for ft in features.values())
    original = getattr(dataset_writer, "embed_images", None)
    if has_media or original is None:
        yield
        return
    dataset_writer.embed_images = lambda dataset: dataset
    try:
        yield
    finally:
        dataset_writer.embed_images = original


@contextlib.contextmanager
def _quiet_hf_datasets() -> Iterator[None]:
    """HF datasets prints a progress bar per episode; djfm-prep shows one bar for the whole run."""
    import datasets

    was_enabled = datasets.is_progress_bar_enabled()
    datasets.disable_progress_bars()
    try:
        yield
    finally:
        if was_enabled:
            datasets.enable_progress_bars()


def _write_episode(ds, frames: Frames, task: str, method: str) -> None:
    """Appends one validated episode with the chosen LeRobot write path."""
    if method == "episodes":
        ds.save_episode(
            episode_data=episode_buffer(frames, ds.meta.total_episodes, ds.meta.fps, task, ds.meta.features)
        )
        return
    cols = _columns(frames)
    for i in range(len(frames)):
        ds.add_frame({**{k: v[i] for k, v in cols.items()}, "task": task})
    ds.save_episode()


# ---------------------------------------------------------------------------------------------
# Atomic output
# ---------------------------------------------------------------------------------------------


def check_output(output: Path, overwrite: bool) -> None:
    """Refuses an existing output unless --overwrite, and never overwrites a folder that is not a dataset."""
    if not output.exists() and not output.is_symlink():
        return
    if not overwrite:
        raise DatasetPrepError(f"output {output} already exists; pass --overwrite to replace it")
    if not output.is_dir() or output.is_symlink():
        raise DatasetPrepError(f"output {output} exists and is not a directory; refusing to replace it")
    if any(output.iterdir()) and not (output / "meta" / "info.json").is_file():
        raise DatasetPrepError(
            f"output {output} exists and is not a LeRobot dataset (no meta/info.json); "
            "refusing to delete it even with --overwrite"
        )


def staging_path(output: Path) -> Path:
    """A hidden sibling of the output: same filesystem, so the final rename is atomic."""
    return output.parent / f".{output.name}.djfm-prep-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def _publish(staging: Path, output: Path, overwrite: bool) -> None:
    """Moves the finished dataset into place; an old dataset is removed only after the new one is in."""
    if not output.exists():
        staging.rename(output)
        return
    if not overwrite:  # appeared while we were converting
        raise DatasetPrepError(f"output {output} appeared during the conversion; not replacing it")
    trash = staging.with_name(staging.name + ".old")
    output.rename(trash)
    try:
        staging.rename(output)
    except BaseException:
        trash.rename(output)  # put the old dataset back
        raise
    shutil.rmtree(trash, ignore_errors=True)


def _abandon(ds, staging: Path) -> None:
    """Releases LeRobot's open parquet writers, then deletes the staging folder.

    `finalize()` first: otherwise LeRobot's `__del__` safety net would flush its buffers later and
    re-create files inside the deleted folder.
    """
    if ds is not None:
        with contextlib.suppress(Exception):
            ds.finalize()
    shutil.rmtree(staging, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------------


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total, unit="frame", unit_scale=True, desc="djfm-prep", file=sys.stderr, disable=not enabled
    )


def _write_all(
    frames_iter: Iterator[Frames],
    staging: Path,
    repo_id: str,
    env: EnvInfo,
    task: str,
    method: str,
    bar,
    opened: list,
) -> int:
    """Creates the dataset from the first episode's columns, then appends every episode.

    The dataset object goes into `opened` as soon as it exists, so the caller can release it on failure.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    first = next(frames_iter, None)
    if first is None:
        raise DatasetPrepError("empty selection: the source yielded no episodes")
    with_success = first.success is not None
    ds = LeRobotDataset.create(
        repo_id, fps=env.fps, features=lerobot_features(env, with_success), root=staging, use_videos=False
    )
    opened.append(ds)
    n_episodes = 0
    fast = _state_only_fast_path(ds.meta.features) if method == "episodes" else contextlib.nullcontext()
    with fast, _quiet_hf_datasets():
        for frames in _chain_first(first, frames_iter):
            _check_same_columns(frames, first)
            _write_episode(ds, frames, task, method)
            n_episodes += 1
            bar.update(len(frames))
        ds.finalize()
    return n_episodes


def _check_same_columns(frames: Frames, first: Frames) -> None:
    """The schema is fixed by the first episode: success must be recorded in all episodes or none."""
    if (frames.success is None) != (first.success is None):
        has, lacks = (frames, first) if frames.success is not None else (first, frames)
        raise DatasetPrepError(
            f"episode {has.source_id} records success but episode {lacks.source_id} does not; "
            "expected every episode to record it or none"
        )


def _chain_first(first: Frames, rest: Iterable[Frames]) -> Iterator[Frames]:
    yield first
    yield from rest


def _record(
    source: EpisodeSource,
    env: EnvInfo,
    selection: Selection,
    repo_id: str,
    task: str,
    method: str,
    with_success: bool,
    mirror: Mirror | None = None,
    corrective: dict | None = None,
    rollouts: dict | list[dict] | None = None,
) -> dict:
    """The provenance record written to meta/djfm_source.json."""
    k = len(selection.source_ids)
    mirrored = None
    if mirror is not None:
        mirrored = {**mirror.to_dict(), "episodes": f"episodes {k}..{2 * k - 1} mirror episodes 0..{k - 1}"}
    return {
        "converter": "djfm-prep",
        "converter_version": __version__,
        "created_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "repo_id": repo_id,
        "task": task,
        "write_method": method,
        "env": {**env.to_dict(), "source_env_id": source.env_id},
        "source": source.describe(),
        "selection": selection.to_dict(),
        "features": sorted(lerobot_features(env, with_success)),
        "mirrored": mirrored,
        "corrective": corrective,
        "rollouts": rollouts,
    }


def convert(
    source: EpisodeSource,
    output: str | Path,
    *,
    repo_id: str | None = None,
    env_id: str | None = None,
    episodes: int | None = None,
    max_frames: int | None = None,
    task: str | None = None,
    overwrite: bool = False,
    method: str = "episodes",
    progress: bool = True,
    mirror: bool = False,
    min_return: float | None = None,
    trim_failed: int | None = None,
    repeat_failed: tuple[int, int] | None = None,
    corrective: Corrective | None = None,
    rollouts: Rollouts | Sequence[Rollouts] | None = None,
) -> ConversionResult:
    """Converts the selected episodes of `source` into a LeRobotDataset at `output`, atomically.

    Everything that can be checked before writing is checked first (output, env, selection); each
    episode is validated before it is written; on any error or interrupt nothing is left behind.
    `mirror` appends each selected episode's left-right mirror after them (datasets_prep/mirror.py).
    `min_return` keeps only the selected episodes whose return reaches it (`filter_by_return`);
    `trim_failed` then drops the last steps of those that ended in a termination (`trim_failures`);
    `repeat_failed` (K, C) instead appends C copies of those last K steps, after the mirrors;
    `corrective` appends simulator-labelled copies of the kept episodes (datasets_prep/corrective.py);
    `rollouts` appends a trained policy's successful episodes last (datasets_prep/rollouts.py); several
    (DAgger's rounds, one policy each) append in order, each recorded with its own episode range.
    """
    if method not in METHODS:
        raise DatasetPrepError(f"method {method!r}; expected one of {METHODS}")
    output = Path(output).absolute()
    check_output(output, overwrite)
    env_id = env_id or source.env_id
    if not env_id:
        raise DatasetPrepError("the source does not name its env; pass --env ENV_ID (e.g. Walker2d-v5)")
    env = env_info(env_id)
    mirror_map = mirror_for(env.env_id) if mirror else None
    if corrective is not None:
        layout_for(env.env_id)  # refuse an env without a known state layout before reading anything
    if rollouts is not None:
        env_family(env.env_id)  # refuse an env the rollouts cannot step before reading anything
    selection = select_episodes(
        source.episode_ids, source.episode_lengths, episodes=episodes, max_frames=max_frames
    )
    if min_return is not None:  # one read of the selected episodes' rewards, before anything is written
        returns = [float(np.sum(ep.rewards, dtype=np.float64)) for ep in iter_selected(source, selection)]
        selection = filter_by_return(selection, returns, min_return)
    if trim_failed is not None and repeat_failed is not None:
        raise DatasetPrepError("give either --trim-failed or --repeat-failed, not both")
    # one read of the kept episodes' termination flags, before anything is written
    if trim_failed is not None or repeat_failed is not None:
        terminated = [ep.terminated for ep in iter_selected(source, selection)]
        if trim_failed is not None:
            selection = trim_failures(selection, terminated, trim_failed)
        else:
            selection = repeat_failures(selection, terminated, *repeat_failed)
    corrective_frames, corrective_record = [], None
    if corrective is not None:  # labelled in memory first: every refusal comes before anything is written
        corrective_frames, corrective_record = _corrective_copies(source, selection, env, corrective, progress)
    rounds = [] if rollouts is None else [rollouts] if isinstance(rollouts, Rollouts) else list(rollouts)
    # run in memory first: a refusal or a failure comes before anything is written; (frames, record) per round
    rollout_rounds = [_rollout_episodes(source, selection, env, config, progress) for config in rounds]
    records = [record for _, record in rollout_rounds]
    rollout_record = records[0] if isinstance(rollouts, Rollouts) else records or None
    repo_id = repo_id or f"local/{output.name}"
    task = task or env_id

    output.parent.mkdir(parents=True, exist_ok=True)
    staging = staging_path(output)
    opened: list = []  # the LeRobotDataset once created (to release on failure)
    start = time.perf_counter()
    try:
        frames_iter = (validate_episode(ep, env) for ep in iter_selected(source, selection))
        copies = 1
        if mirror_map is not None:  # a second pass over the source, so the originals keep indices 0..K-1
            again = (validate_episode(ep, env) for ep in iter_selected(source, selection))
            frames_iter, copies = chain(frames_iter, (mirror_frames(f, mirror_map) for f in again)), 2
        if selection.repeated:  # after the originals and mirrors, so those keep their indices
            frames_iter = chain(frames_iter, _repeated_tails(source, selection, env))
        repeats = selection.repeat_failed[1] * len(selection.repeated) if selection.repeated else 0
        if corrective_frames:  # after the originals, mirrors and repeats, so those keep their indices
            first = len(selection.source_ids) * copies + repeats
            corrective_record["episodes"] = f"episodes {first}..{first + len(corrective_frames) - 1}"
            frames_iter = chain(frames_iter, corrective_frames)
        first = len(selection.source_ids) * copies + repeats + len(corrective_frames)
        for frames, record in rollout_rounds:  # after everything else, so every other episode keeps its index
            record["episodes"] = f"episodes {first}..{first + len(frames) - 1}"
            frames_iter = chain(frames_iter, frames)
            first += len(frames)
        total = copies * selection.num_frames + selection.repeated_frames
        total += sum(len(f) for f in corrective_frames) + sum(len(f) for frames, _ in rollout_rounds for f in frames)
        with _progress(total, progress) as bar:
            n_episodes = _write_all(frames_iter, staging, repo_id, env, task, method, bar, opened)
        with_success = "next.success" in opened[0].meta.features
        record = _record(
            source, env, selection, repo_id, task, method, with_success, mirror_map, corrective_record,
            rollout_record,
        )
        write_source_metadata(staging, record)
        _publish(staging, output, overwrite)
    except BaseException:
        _abandon(opened[0] if opened else None, staging)
        raise
    seconds = time.perf_counter() - start
    dropped = tuple(sid for sid, _ in selection.dropped)
    trimmed = tuple(sid for sid, _ in selection.trimmed)
    return ConversionResult(
        output, repo_id, n_episodes, total, seconds, dropped, trimmed, selection.repeated, corrective_record,
        rollout_record,
    )


def _corrective_copies(
    source: EpisodeSource, selection: Selection, env: EnvInfo, config: Corrective, progress: bool
) -> tuple[list[Frames], dict]:
    """`--corrective`: the labelled copies of the kept episodes, validated, and their record."""
    from tqdm import tqdm

    episodes = list(iter_selected(source, selection))
    steps = sum(max(len(ep) - config.horizon, 0) for ep in episodes)
    with tqdm(total=steps, unit="step", desc="corrective labels", file=sys.stderr, disable=not progress) as bar:
        labelled, stats = corrective_episodes(episodes, env.env_id, config, bar)
    frames = [validate_episode(ep, env) for ep in labelled]
    return frames, {**config.to_dict(), **stats.to_dict(), "num_episodes": len(frames)}


def _rollout_episodes(
    source: EpisodeSource, selection: Selection, env: EnvInfo, config: Rollouts, progress: bool
) -> tuple[list[Frames], dict]:
    """`--rollouts`: the policy's successful episodes, validated, recording success where the source does."""
    from tqdm import tqdm

    first = next(iter_selected(source, selection), None)
    with_success = first is not None and first.successes is not None
    with tqdm(total=config.episodes, unit="episode", desc="rollouts", file=sys.stderr, disable=not progress) as bar:
        kept, record = policy_rollouts(config, env.env_id, env.observation_shape, env.action_shape, bar)
    frames = [validate_episode(ep if with_success else replace(ep, successes=None), env) for ep in kept]
    return frames, {**record, "num_episodes": len(frames)}


def _repeated_tails(source: EpisodeSource, selection: Selection, env: EnvInfo) -> Iterator[Frames]:
    """`--repeat-failed K C`: the last K steps of each failed episode, C times over, each as an episode."""
    steps, copies = selection.repeat_failed
    failed = dict(zip(selection.source_ids, selection.lengths, strict=True))
    only = replace(
        selection, source_ids=selection.repeated, lengths=tuple(failed[s] for s in selection.repeated)
    )
    for ep in iter_selected(source, only):
        frames = validate_episode(ep.tail(steps), env)
        for _ in range(copies):
            yield frames


def push_to_hub(root: Path, repo_id: str, *, private: bool = False, license: str | None = None) -> None:
    """Uploads a finished dataset with LeRobot's own `push_to_hub` (so the Hub layout is LeRobot's)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root)
    ds.push_to_hub(private=private, license=license, tags=["djfm", "state-only", "expert"])
