"""benchmarks/bench_detector.py summary: the rows of earlier ``--json`` files in one table,
the targets each misses, which rows meet each target, and a clear error on a bad file."""
import json

import pytest

from ..conftest import load_tool


def row(name, car_ap, car_aph, ped_aph, cyc_aph, spf=0.5):
    """A summary row as ``quality --json`` writes it (L2 %, Car APH/AP as a fraction)."""
    return {'name': name, 'frames': 200, 'seconds_per_frame': spf,
            'Car/AP': car_ap, 'Car/APH': car_aph, 'Pedestrian/AP': 70.0,
            'Pedestrian/APH': ped_aph, 'Cyclist/AP': 40.0, 'Cyclist/APH': cyc_aph,
            'Car/APH_over_AP': car_aph / car_ap}


def write(path, seq_root, rows):
    path.write_text(json.dumps(dict(seq_root=seq_root, frame_interval=4, rows=rows)))
    return str(path)


def test_summary_table_targets_and_exit_code(tmp_path, capsys):
    bench = load_tool('bench_detector', 'benchmarks')
    # a: misses Car APH (40 < 50) and Car APH/AP (0.8 < 0.9), meets Ped 36 >= 35, Cyc 30 >= 25
    a = write(tmp_path / 'a.json', 'data/bench/test/', [row('x (cfg.py)', 50.0, 40.0, 36.0, 30.0)])
    # b: two rows in one file; the first meets every target (55 / 60 = 0.917), the second
    # misses only Cyclist APH (24.99 < 25)
    b = write(tmp_path / 'b.json', 'data/bench/val',
              [row('m1', 60.0, 55.0, 35.0, 25.0, None), row('m2', 60.0, 55.0, 40.0, 24.99)])
    assert bench.main(['summary', f'seed 0={a}', b, '--targets']) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].endswith('| s / frame | split | targets missed |')
    assert lines[2] == ('| seed 0 | 50.00 | 40.00 | 70.00 | 36.00 | 40.00 | 30.00 | 0.80 | 0.50 '
                        '| test | Car APH, Car APH/AP |')
    assert lines[3] == ('| m1 | 60.00 | 55.00 | 70.00 | 35.00 | 40.00 | 25.00 | 0.92 |  '
                        '| val | none |')
    assert lines[4].endswith('| val | Cyclist APH |')
    assert 'Car APH: met by m1; m2' in out
    assert 'Pedestrian APH: met by seed 0; m1; m2' in out
    assert 'Cyclist APH: met by seed 0; m1\n' in out
    assert 'Car APH/AP: met by m1; m2' in out
    assert 'every target: met by m1' in out
    # a label on a file of several rows prefixes each row's name
    assert bench.main(['summary', f'run={b}']) == 0
    assert '| run: m1 |' in capsys.readouterr().out


def test_summary_exits_one_when_no_row_meets_every_target(tmp_path, capsys):
    bench = load_tool('bench_detector', 'benchmarks')
    a = write(tmp_path / 'a.json', 'test', [row('x', 50.0, 40.0, 36.0, 30.0)])
    assert bench.main(['summary', a]) == 0  # without --targets: a table only
    assert bench.main(['summary', a, '--targets']) == 1
    assert 'every target: met by none' in capsys.readouterr().out


def test_summary_rejects_a_bad_file_by_name(tmp_path):
    bench = load_tool('bench_detector', 'benchmarks')
    bad = tmp_path / 'bad.json'
    bad.write_text('{"rows": []}')  # no seq_root
    with pytest.raises(ValueError, match='bad.json: not a bench_detector --json file'):
        bench.main(['summary', str(bad)])
    short = dict(row('x', 50.0, 40.0, 36.0, 30.0))
    del short['Cyclist/APH']
    with pytest.raises(ValueError, match="short.json: row 'x' lacks Cyclist/APH"):
        bench.main(['summary', write(tmp_path / 'short.json', 'test', [short])])
    with pytest.raises(ValueError, match='missing.json: not a bench_detector'):
        bench.main(['summary', str(tmp_path / 'missing.json')])
