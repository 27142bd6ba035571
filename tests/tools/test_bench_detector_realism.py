"""benchmarks/bench_detector_realism.py: the real detector meets its own targets; the script
runs on a small sequence and exits 1 when targets are missed."""
from ctrl_plugin.evaluation.functional.detector_errors import (
    COMPONENTS,
    ClassErrorStats,
    ComponentStats,
)
from ctrl_plugin.sequences import write_sequence

from ..conftest import load_tool, make_frames


def real_stats(bench) -> dict:
    out = {}
    for c in bench.CLASSES:
        flip, acc, auc, fp = bench.REAL_CLASS[c]
        comps = {k: ComponentStats(*bench.REAL_COMPONENTS[c][k]) for k in COMPONENTS}
        out[c] = ClassErrorStats(comps, *bench.REAL_TRACKS[c], 0, 0, flip, acc, auc, fp)
    return out


def test_real_reference_values_meet_every_target():
    bench = load_tool('bench_detector_realism', 'benchmarks')
    checks = bench.check_targets(real_stats(bench), car_l1_ap=75.0)
    assert len(checks) == 47
    assert all(ok for _, ok in checks), [t for t, ok in checks if not ok]
    # out of range: the detector-quality target fails
    assert not dict((t.split(' ')[0] + t.split(' ')[1], ok) for t, ok in bench.check_targets(
        real_stats(bench), car_l1_ap=85.0))['CarL1']


def test_script_prints_tables_and_exits_one_on_a_miss(tmp_path, capsys):
    bench = load_tool('bench_detector_realism', 'benchmarks')
    write_sequence(tmp_path / 'seqs', 'tiny', make_frames(30), dict(source='test'))
    assert bench.main(['--seq-root', str(tmp_path / 'seqs'), '--no-targets']) == 0
    out = capsys.readouterr().out
    assert 'Car — ours: 1 tracks' in out and 'score~acc' in out
    assert bench.main(['--seq-root', str(tmp_path / 'seqs')]) == 1
    assert 'MISS' in capsys.readouterr().out
