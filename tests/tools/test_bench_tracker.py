"""benchmarks/bench_tracker.py: suite parsing, the fast-pass targets, one suite's table."""
import contextlib
import io

import numpy as np
import pytest

from ctrl_plugin.structures import FrameDetections, SequenceDetections
from tests.conftest import load_tool


def test_parse_suite_flags():
    bench = load_tool('bench_tracker', 'benchmarks')
    assert bench.parse_suite('a=G,D') == ('a', 'G', 'D', False, False)
    assert bench.parse_suite('a=G,D,nopose,fast') == ('a', 'G', 'D', True, True)
    for bad in ('a=G', 'a=G,D,fast,fast', 'a=G,D,other', '=G,D'):
        with pytest.raises(SystemExit, match='expected name=GT_DIR,DET_DIR'):
            bench.parse_suite(bad)
    assert any(',fast' in s for s in bench.DEFAULT_SUITES)


def test_urban_targets():
    bench = load_tool('bench_tracker', 'benchmarks')
    urban = {c: (0.5, 10, 3) for c in bench.CLASSES}
    halved = dict(urban, Car=(0.6, 5, 3))
    assert bench.urban_targets('f', urban, halved, fast=True)[0][1]
    assert not bench.urban_targets('f', urban, dict(urban, Car=(0.6, 6, 3)), fast=True)[0][1]
    worse = dict(urban, Pedestrian=(0.5, 10, 4))  # one more T-FN box
    assert [ok for _, ok in bench.urban_targets('b', urban, worse, fast=False)] == [
        True, False, True]


def test_quality_table_on_a_tiny_sequence(tiny_sequence):
    bench = load_tool('bench_tracker', 'benchmarks')
    _, seq = tiny_sequence
    dets = SequenceDetections(seq.name, [FrameDetections(f.gt.bboxes_3d, [0.9], f.gt.labels)
                                         for f in seq.frames], timestamps=seq.timestamps)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        lines = bench.quality_table('tiny', [seq], [dets], ablation=False, fast=True)
    out = buf.getvalue()
    assert 'default, no fast pass' in out and 'flick%' in out
    assert any('no fast pass' in text for text, _ in lines)
    assert np.all([isinstance(ok, (bool, np.bool_)) for _, ok in lines])


def test_parse_variant():
    bench = load_tool('bench_tracker', 'benchmarks')
    assert bench.parse_variant('plain 25={"max_speeds": [25, 3, 12]}') == (
        'plain 25', {'max_speeds': [25, 3, 12]})
    for bad in ('x', 'x=[1]', 'x={bad'):
        with pytest.raises(SystemExit, match='--variant'):
            bench.parse_variant(bad)
    with pytest.raises(TypeError):
        bench.parse_variant('x={"no_such_argument": 1}')
