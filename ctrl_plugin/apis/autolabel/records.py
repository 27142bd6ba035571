"""Book-keeping of :class:`~.labeler.AutoLabeler`: the key file next to every output, the
per-stage summaries, and the chained keys (:func:`~ctrl_plugin.utils.io.content_key`).

An output ``X`` is finished for ``key`` when ``X`` exists and ``X.key.json`` (written after
``X``) records that key; the record also keeps the output's counts (tracks, boxes), so
summaries need not read the outputs again.
"""
import json
import os
from dataclasses import dataclass
from typing import Dict, Optional

from ...structures import SequenceDetections, TrackSet
from ...utils.io import atomic_write, content_key


def stage_key(settings, upstream: str = '') -> str:
    """The key of a stage's output: its ``settings`` (JSON-able) chained with the key of what
    it was made from."""
    return content_key([], [settings, upstream])


def file_key(path: Optional[str]) -> str:
    """A key of a file's bytes (``''`` when there is no such file)."""
    return content_key([path]) if path and os.path.isfile(path) else ''


def read_key(path: str) -> Optional[dict]:
    """The key record of output ``path`` (None when missing or unreadable)."""
    try:
        with open(path + '.key.json') as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def write_key(path: str, key: str, counts: dict) -> None:
    """Record that output ``path`` is finished for ``key`` (after the output itself)."""
    with atomic_write(path + '.key.json', 'w') as fh:
        json.dump(dict(key=key, counts=counts), fh)


def up_to_date(path: str, key: str) -> bool:
    """``path`` exists and its key record says it was made for ``key``."""
    rec = read_key(path)
    return os.path.exists(path) and rec is not None and rec.get('key') == key


def recorded_counts(path: str) -> dict:
    """The counts the key record of ``path`` keeps (empty when none)."""
    return (read_key(path) or {}).get('counts', {})


def counts_of(obj) -> dict:
    """``tracks`` and ``boxes`` of a TrackSet, detections, or a track-database manifest
    entry."""
    if isinstance(obj, TrackSet):
        return dict(tracks=len(obj), boxes=sum(len(t) for t in obj))
    if isinstance(obj, SequenceDetections):
        return dict(tracks=0, boxes=sum(len(f) for f in obj.frames))
    return dict(tracks=int(obj.get('tracks', 0)), boxes=int(obj.get('proposals', 0)))


@dataclass
class StageSummary:
    """What one stage did: sequences run / kept (up to date) / failed, boxes and tracks of
    its outputs, seconds spent running."""

    name: str
    run: int = 0
    kept: int = 0
    failed: int = 0
    boxes: int = 0
    tracks: int = 0
    seconds: float = 0.0

    def add(self, ran: bool, seconds: float, counts: dict) -> None:
        """Count one sequence's outcome."""
        self.run += int(ran)
        self.kept += int(not ran)
        self.seconds += seconds
        self.boxes += counts.get('boxes', 0)
        self.tracks += counts.get('tracks', 0)

    def line(self) -> str:
        """One summary line."""
        return (f'[autolabel] {self.name:<11} {self.run} run, {self.kept} up to date, '
                f'{self.failed} failed; {self.tracks} tracks, {self.boxes} boxes; '
                f'{self.seconds:.1f} s')


def gather_outcomes(outcomes: Dict[str, dict]) -> Dict[str, dict]:
    """The per-sequence outcomes of every rank (``torch.distributed`` all-gather of the
    small outcome dicts; this rank's own when not distributed), so that each rank's summary
    counts every sequence once."""
    from mmengine.dist import all_gather_object, get_world_size
    if get_world_size() == 1:
        return outcomes
    merged: Dict[str, dict] = {}
    for part in all_gather_object(outcomes):
        merged.update(part)
    return merged


def tally(outcomes: Dict[str, dict], stages, result) -> None:
    """Add the per-sequence ``outcomes`` (``{stage: (ran, seconds, counts)}`` or
    ``{'error': message}``) of the ``stages`` to ``result`` and print a line per stage."""
    for name in stages:
        result.stages[name] = StageSummary(name)
    for seq, res in outcomes.items():
        if 'error' in res:
            result.errors.setdefault(seq, res['error'])
            continue
        for name, (ran, sec, counts) in res.items():
            result.stages[name].add(ran, sec, counts)
    for name in stages:
        result.stages[name].failed = len(result.errors)
        print(result.stages[name].line())


class FileKeys:
    """Keys of files' bytes (:func:`file_key`), each file read once until :meth:`forget`:
    ``keys(path_a, path_b)`` → ``'<key a>+<key b>'``."""

    def __init__(self) -> None:
        self._cache: Dict[str, str] = {}

    def __call__(self, *paths: Optional[str]) -> str:
        """The joined keys of ``paths`` (None or a missing file: an empty key)."""
        for p in paths:
            if p not in self._cache:
                self._cache[p] = file_key(p)
        return '+'.join(self._cache[p] for p in paths)

    def forget(self) -> None:
        """Read the files again next time (a model or operating-point file was written)."""
        self._cache.clear()
