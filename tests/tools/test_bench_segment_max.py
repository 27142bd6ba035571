"""benchmarks/bench_segment_max.py prints its table with values and gradients equal to torch's
``scatter_reduce`` in every case (the timing target is the benchmark's, not checked here)."""
import contextlib
import io

from tests.conftest import load_tool


def test_bench_segment_max_table():
    bench = load_tool('bench_segment_max', 'benchmarks')
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = bench.main(['--repeats', '1'])
    text = buf.getvalue()
    rows = [line for line in text.splitlines() if line.startswith('| ') and '|---' not in line]
    assert len(rows) == 4  # header + SIR, RoI head, VFE
    assert all(row.rstrip().endswith('| yes |') for row in rows[1:])
    assert rc in (0, 1) and 'target (faster in every case' in text
