"""Pool workers end with their parent (no orphans after a SIGKILL)."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

PARENT = textwrap.dedent('''
    import os, sys, time
    from concurrent.futures import ProcessPoolExecutor
    from ctrl_plugin.utils.processes import die_with_parent

    def work(_):
        # one write per line: two workers' print() calls (text, then newline) can interleave
        os.write(1, f'{os.getpid()}\\n'.encode())
        time.sleep(60)

    if __name__ == '__main__':
        with ProcessPoolExecutor(2, initializer=die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            list(pool.map(work, range(2)))
''')


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (killed, not yet reaped by init) counts as gone
    try:
        with open(f'/proc/{pid}/stat') as fh:
            return fh.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl is Linux-only')
def test_workers_die_when_the_parent_is_killed(tmp_path):
    script = tmp_path / 'parent.py'
    script.write_text(PARENT)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    pids = [int(proc.stdout.readline()) for _ in range(2)]
    assert all(_alive(p) for p in pids)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), 'workers outlived their killed parent'
