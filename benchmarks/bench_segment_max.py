"""``segment_max`` forward + backward against torch's own ``scatter_reduce`` backward, at the sizes
of FSD's 2-frame CPU training (one thread unless --threads).

    python benchmarks/bench_segment_max.py [--repeats 10] [--threads 1]

Cases (rows × 64 channels into segments; measured on a late-training step of
configs/fsd/fsd_synthetic_2f.py): SIR, 34,761 cluster points into 1,739 clusters; RoI head,
49,747 (point, RoI) pairs into 256 RoIs; VFE, 80,000 points into 30,000 voxels. Random rows with
some exact ties. Per case: median seconds of torch's backward (``scatter_reduce`` amax,
``include_self=False``) and of ours, their ratio, and whether values and gradients are equal.
Target: ours is faster in every case and returns the same values and gradients (exit 1 if
not).
"""
import argparse
import statistics
import sys
import time

import torch

from ctrl_plugin.models.segment_ops import _segment_amax, segment_max

CASES = (('SIR clusters', 34761, 1739), ('RoI head RoIs', 49747, 256),
         ('VFE voxels', 80000, 30000))


def _median_time(fn, x, index, size, grad, repeats):
    times = []
    for i in range(repeats + 1):
        x.grad = None
        start = time.perf_counter()
        fn(x, index, size).backward(grad)
        if i:  # the first is a warm-up
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None) -> int:
    """Print the table; 0 if the target is met, else 1."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=10)
    parser.add_argument('--threads', type=int, default=1)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    gen = torch.Generator().manual_seed(0)
    print(f'segment_max forward + backward, {args.threads} thread(s), median of '
          f'{args.repeats}')
    print('| case | rows | segments | torch s | ours s | ours / torch | same values and '
          'gradients |')
    print('|---|---|---|---|---|---|---|')
    ok = True
    for name, rows, size in CASES:
        x0 = torch.randn(rows, 64, generator=gen)
        x0[1::97] = x0[::97][:len(x0[1::97])]          # some exact ties
        index = torch.randint(0, size, (rows,), generator=gen)
        index[1::97] = index[::97][:len(index[1::97])]
        grad = torch.randn(size, 64, generator=gen)
        ref_x, our_x = x0.clone().requires_grad_(), x0.clone().requires_grad_()
        ref_t = _median_time(_segment_amax, ref_x, index, size, grad, args.repeats)
        our_t = _median_time(segment_max, our_x, index, size, grad, args.repeats)
        same = (torch.equal(_segment_amax(x0, index, size), segment_max(x0, index, size))
                and torch.allclose(ref_x.grad, our_x.grad, rtol=0, atol=1e-6))
        ok &= same and our_t < ref_t
        print(f'| {name} | {rows:,} | {size:,} | {ref_t:.4f} | {our_t:.4f} | '
              f'{our_t / ref_t:.2f} | {"yes" if same else "NO"} |')
    print('target (faster in every case, same values and gradients):',
          'met' if ok else 'MISSED')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
