"""Option value types: out-of-range values stop the tool with the option's name."""

import pytest

from ctrl_plugin.utils.cli import non_negative_float, non_negative_int, positive_int
from tests.conftest import load_tool


def test_value_types():
    assert positive_int('3') == 3 and non_negative_int('0') == 0
    assert non_negative_float('0.5') == 0.5
    for fn, bad in ((positive_int, '0'), (positive_int, '-2'), (positive_int, '1.5'),
                    (non_negative_int, '-1'), (non_negative_float, '-0.1'),
                    (non_negative_float, 'nan'), (non_negative_float, 'inf')):
        with pytest.raises(Exception, match='must be|not'):
            fn(bad)


@pytest.mark.parametrize('tool, argv, option', [
    ('track', ['d', '--seq-root', 's', '--out', 'o', '--workers', '-1'], '--workers'),
    ('create_track_data', ['--seq-root', 's', '--tracks', 't', '--out', 'o',
                           '--max-points', '-5'], '--max-points'),
    ('create_track_data', ['--seq-root', 's', '--tracks', 't', '--out', 'o',
                           '--extra-width', '-1'], '--extra-width'),
    ('smooth_tracks', ['t', '--out', 'o', '--window', '0'], '--window'),
    ('postprocess', ['t', '--seq-root', 's', '--out', 'o', '--steps', 'empty',
                     '--workers', '0'], '--workers'),
])
def test_tools_refuse_out_of_range_options(tool, argv, option, capsys):
    module = load_tool(tool)
    with pytest.raises(SystemExit) as exc:
        module.main(argv)
    assert exc.value.code == 2 and option in capsys.readouterr().err

