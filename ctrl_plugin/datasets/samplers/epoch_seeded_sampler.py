"""EpochSeededSampler: mmengine's DefaultSampler that also tells the dataset the epoch.

It yields ``(index, epoch)`` pairs instead of bare indices; :class:`TrackDataset` seeds the
random augmentation of a sample from ``(aug_seed, epoch, index)``. The augmentation of a sample
is then a function of the epoch and the sample only — not of which dataloader worker drew it
or of how many samples that worker drew before — so a run resumed from a checkpoint (fresh
workers, reseeded by mmengine) draws exactly what an uninterrupted run draws. Together with
:class:`~ctrl_plugin.engine.hooks.IterationSeedHook` (main-process randomness keyed by the
iteration) a resumed run reproduces an uninterrupted one.
"""
from typing import Iterator, Tuple

from mmdet3d.registry import DATA_SAMPLERS
from mmengine.dataset import DefaultSampler


@DATA_SAMPLERS.register_module()
class EpochSeededSampler(DefaultSampler):
    """:class:`mmengine.dataset.DefaultSampler` (same arguments: ``dataset``, ``shuffle``,
    ``seed``, ``round_up``) yielding ``(index, epoch)``; the epoch is set by mmengine's
    ``DistSamplerSeedHook`` (``set_epoch``) before every training epoch."""

    def __iter__(self) -> Iterator[Tuple[int, int]]:
        epoch = int(self.epoch)
        return ((int(i), epoch) for i in super().__iter__())
