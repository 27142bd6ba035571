"""Build a config's datasets through the mmdet3d registry and summarise their samples.

Example::

    python tools/analysis_tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py \
        --data-root data/sequences

Runs every sample of the train and test datasets through its pipeline (progress bar) and
prints samples, points per sample after the pipeline and GT boxes per class.
"""
import argparse
import sys

import numpy as np
from mmdet3d.registry import DATASETS
from mmengine.config import DictAction
from mmengine.registry import init_default_scope
from mmengine.utils import ProgressBar


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('config')
    parser.add_argument('--data-root', help='override data_root of every dataset')
    parser.add_argument('--splits', nargs='*', default=['train', 'test'])
    parser.add_argument('--cfg-options', nargs='+', action=DictAction)
    return parser.parse_args(argv)


def summarise(dataset) -> dict:
    """Points per sample and GT boxes per class over the whole dataset."""
    classes = dataset.metainfo['classes']
    counts = np.zeros(len(classes), dtype=np.int64)
    points = []
    bar = ProgressBar(len(dataset))
    for i in range(len(dataset)):
        sample = dataset[i]
        points.append(int(sample['inputs']['points'].shape[0]))
        gt = sample['data_samples'].gt_instances_3d
        if 'labels_3d' in gt:
            counts += np.bincount(gt.labels_3d.numpy(), minlength=len(classes))
        bar.update()
    print()
    return dict(samples=len(dataset), mean_points=float(np.mean(points)) if points else 0.0,
                boxes=dict(zip(classes, counts.tolist())))


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    from ctrl_plugin.apis.runner import read_config
    cfg = read_config(args.config, args.cfg_options)
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    for split in args.splits:
        ds_cfg = cfg[f'{split}_dataloader']['dataset']
        if args.data_root:
            ds_cfg['data_root'] = args.data_root
        dataset = DATASETS.build(ds_cfg)
        info = summarise(dataset)
        print(f'{split}: {info["samples"]} samples, {info["mean_points"]:.0f} points/sample '
              f'after the pipeline, GT boxes the pipeline loads {info["boxes"]}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
