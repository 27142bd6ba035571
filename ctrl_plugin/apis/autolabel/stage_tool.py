"""The keyed resume of the auto-labeller for the stage tools (``tools/stage_tools/*.py``,
``tools/dataset_converters/create_track_data.py``): one output per sequence, each with its
key file (the stage's settings chained with the keys of its input files, :mod:`.records`).

A rerun keeps an output whose key matches, and redoes — saying so — one whose settings or
input changed (never a silent stale result); ``overwrite`` redoes everything.
"""
import os
from dataclasses import dataclass
from typing import Callable, List, NamedTuple, Optional, Sequence

from ...utils.processes import run_jobs
from .records import file_key, stage_key, up_to_date, write_key


@dataclass(frozen=True)
class KeyedJob:
    """One sequence's output ``out_path`` for the JSON-able ``settings`` and ``inputs`` (the
    files it is made from); ``job`` is what the worker function gets."""

    name: str
    out_path: str
    settings: object
    inputs: Sequence[str]
    job: object

    @property
    def key(self) -> str:
        """The output's key: settings chained with the inputs' file keys."""
        return stage_key(self.settings, '+'.join(file_key(p) for p in self.inputs))


class KeyedRun(NamedTuple):
    """What :func:`run_keyed` did: outputs made, kept (up to date) and redone (made before
    from other settings or inputs)."""

    ran: int
    kept: int
    redone: List[str]


def run_keyed(jobs: List[KeyedJob], fn: Callable, workers: int, *,
              overwrite: bool = False, what: str = 'sequence(s)',
              on_result: Optional[Callable] = None) -> KeyedRun:
    """Run ``fn(job.job)`` for the jobs whose output is not up to date (in ``workers``
    processes); ``fn`` writes ``job.out_path`` and returns its counts
    (:func:`~.records.counts_of` of what it wrote), which go into the key file;
    ``on_result(job, counts)`` is called in this process after each key file."""
    todo, redone, keys = [], [], {}
    for j in jobs:
        keys[j.out_path] = j.key  # the input files are hashed once per job
        if not overwrite and up_to_date(j.out_path, keys[j.out_path]):
            continue
        if os.path.exists(j.out_path) and not overwrite:
            redone.append(j.name)
        todo.append(j)
    kept = len(jobs) - len(todo)
    print(f'{len(todo)} {what} to do, {kept} up to date')
    for name in redone:
        print(f'{name}: made before from other settings or inputs: redone')
    done = iter(todo)

    def record(result) -> None:
        j = next(done)
        write_key(j.out_path, keys[j.out_path], dict(result))
        if on_result is not None:
            on_result(j, result)

    for j in todo:
        os.makedirs(os.path.dirname(os.path.abspath(j.out_path)), exist_ok=True)
    run_jobs(fn, [j.job for j in todo], workers, on_result=record)
    return KeyedRun(len(todo), kept, redone)
