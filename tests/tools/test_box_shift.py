"""tools/analysis_tools/box_shift.py: the change between two stages' boxes, in the earlier
box's frame."""
import math

import numpy as np
import pytest

from ctrl_plugin.structures import Track, TrackSet

from ..conftest import load_tool


def test_known_shift_in_the_box_frame(tmp_path, capsys):
    tool = load_tool('box_shift', 'tools')
    before_boxes = np.array([[0.0, 0.0, 0.0, 4.0, 2.0, 1.5, math.pi / 2]] * 3)
    after_boxes = before_boxes.copy()
    after_boxes[:, 1] += 0.3       # along +y = along a heading of +90°
    after_boxes[:, 3] *= 1.1       # 10 % longer
    before = TrackSet('s', [Track('a', 0, np.arange(3), before_boxes, np.ones(3))], 5)
    after = TrackSet('s', [Track('a', 0, np.array([1, 2, 4]), np.r_[after_boxes[1:],
                                                                     after_boxes[:1]],
                                 np.ones(3)), Track('new', 1, np.arange(2),
                                                    before_boxes[:2], np.ones(2))], 5)
    ch = tool.paired_changes(before, after)
    assert list(ch) == [0]  # the new track has no earlier box; frame 4 has none either
    assert ch[0].shape == (2, 7)
    np.testing.assert_allclose(ch[0][:, 0], 0.3, atol=1e-12)
    np.testing.assert_allclose(ch[0][:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(ch[0][:, 3], 0.1, atol=1e-12)
    for name, ts in (('b', before), ('a', after)):
        (tmp_path / name).mkdir()
        ts.save(tmp_path / name / 's.npz')
    assert tool.main([str(tmp_path / 'b'), str(tmp_path / 'a')]) == 0
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith('Car')][0]
    assert line.split()[1] == '0.300' and line.split()[-1] == '2'
    assert tool.main([str(tmp_path / 'a'), str(tmp_path / 'missing')]) == 2
    with pytest.raises(SystemExit):
        tool.main([])
