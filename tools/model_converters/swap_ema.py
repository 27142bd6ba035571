"""Swap the two weight sets of a checkpoint that mmengine's ``EMAHook`` wrote.

An ``EMAHook`` checkpoint keeps the **averaged** weights under ``state_dict`` (what
``tools/test.py``, ``benchmarks/bench_detector.py`` and ``load_from`` read) and the **raw**
weights of the last step under ``ema_state_dict``, each key prefixed ``module.`` (plus the
average's ``steps`` counter). This tool writes a new checkpoint with the two swapped, so that
the same commands score the raw weights; swapping twice gives the original back.

    python tools/model_converters/swap_ema.py W/iter_1600.pth W/iter_1600_raw.pth

The input is never changed; an input without ``ema_state_dict``, or an output path equal to
the input, is an error naming the file.
"""
import argparse
import os
import sys
from typing import Dict

import torch
from mmengine.hooks import EMAHook


def swap_ema_weights(checkpoint: Dict) -> Dict:
    """Exchange ``checkpoint``'s ``state_dict`` and ``ema_state_dict`` weights in place, by the
    swap ``EMAHook`` itself applies on saving and resuming (``ema_state_dict['module.' + k]`` ↔
    ``state_dict[k]``; ``steps`` stays); returns ``checkpoint``. In place, each dict keeps its
    ``_metadata`` (the module versions that loaders read: mmdet3d's sparse convolutions take a
    weight without a version for the old mmcv layout and permute it). ValueError on a missing
    field or a key of the average that the model lacks."""
    for field in ('state_dict', 'ema_state_dict'):
        if field not in checkpoint:
            raise ValueError(f'checkpoint has no "{field}" (not written by EMAHook?)')
    try:
        EMAHook()._swap_ema_state_dict(checkpoint)
    except KeyError as err:
        raise ValueError(f'ema_state_dict key "module.{err.args[0]}" has no '
                         f'"{err.args[0]}" in state_dict') from None
    return checkpoint


def main(argv=None) -> int:
    """Command line (module docstring); returns 0 or exits with the error."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('checkpoint', help='an EMAHook checkpoint (.pth)')
    parser.add_argument('out', help='where to write the swapped checkpoint (.pth)')
    args = parser.parse_args(argv)
    if os.path.abspath(args.out) == os.path.abspath(args.checkpoint):
        sys.exit(f'swap_ema: the output {args.out} is the input; write a new file')
    ckpt = torch.load(args.checkpoint, map_location='cpu', weights_only=False)
    try:
        swapped = swap_ema_weights(ckpt)
    except ValueError as err:
        sys.exit(f'swap_ema: {args.checkpoint}: {err}')
    torch.save(swapped, args.out)
    print(f'wrote {args.out} ({len(swapped["state_dict"])} tensors in state_dict)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
