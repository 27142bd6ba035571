"""benchmarks/bench_fsd_cuda.py: the Waymo-sized FSD measurement says SKIPPED without CUDA, runs
the same code path on the CPU with the smoke config, and on CUDA where a device is visible."""
import contextlib
import io
from pathlib import Path

import pytest
import torch

from tests.conftest import load_tool

REPO = Path(__file__).resolve().parents[2]
FSD_SMOKE = str(REPO / 'configs' / 'smoke' / 'fsd_smoke.py')


def run(argv):
    bench = load_tool('bench_fsd_cuda', 'benchmarks')
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = bench.main(argv)
    return rc, buf.getvalue()


def table_row(text, device):
    row = [line for line in text.splitlines() if line.startswith(f'| {device}')]
    assert len(row) == 1, text
    return [float(v) for v in row[0].strip('|').split('|')[1:]]


@pytest.mark.skipif(torch.cuda.is_available(), reason='the skip path needs a machine without CUDA')
def test_skipped_visibly_without_cuda():
    rc, text = run([])
    assert rc == 0 and text.startswith('SKIPPED: no CUDA device visible')


def test_cpu_path_measures_train_and_inference():
    rc, text = run(['--device', 'cpu', '--config', FSD_SMOKE, '--steps', '1', '--warmup', '0'])
    assert rc == 0
    train_s, infer_s, peak = table_row(text, 'CPU')
    assert train_s > 0 and infer_s > 0 and peak > 0.1  # GiB: the process holds torch + a model
    assert 'x 5 channels' in text and 'GT boxes' in text


def test_frame_channels():
    bench = load_tool('bench_fsd_cuda', 'benchmarks')
    frame = bench.synthetic_frame(1, 5)
    assert frame.points.shape[1] == 5 and frame.points.dtype.name == 'float32'
    assert (frame.points[:, 4] == 0).all() and abs(frame.points[:, 3]).max() <= 1
    assert frame.boxes.shape == (len(frame.labels), 7) and len(frame.labels) > 0
    with pytest.raises(ValueError, match='at least x, y, z'):
        bench.synthetic_frame(1, 2)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_waymo_config_on_cuda():
    rc, text = run(['--steps', '2', '--warmup', '1'])
    assert rc == 0
    name = torch.cuda.get_device_name(0)
    train_s, infer_s, peak = table_row(text, name)
    assert train_s > 0 and infer_s > 0 and peak > 0
