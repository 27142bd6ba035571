"""Detections refuse labels and scores that would silently give wrong tracks."""
import numpy as np
import pytest

from ctrl_plugin.structures import FrameDetections, SequenceDetections

BOX = np.array([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.1]])


def test_integral_float_labels_are_accepted():
    f = FrameDetections(BOX, [0.5], np.array([2.0]))
    assert f.labels.dtype == np.int64 and f.labels[0] == 2


@pytest.mark.parametrize('labels, scores, match', [
    ([1.7], [0.5], 'frame 3.label: class indices must be integers'),
    ([-1], [0.5], 'frame 3.label: negative class index -1'),
    (['car'], [0.5], 'frame 3.label: class indices must be integers'),
    ([0], [-0.2], 'frame 3.score: negative score -0.2'),
])
def test_bad_labels_and_scores_are_named(labels, scores, match):
    with pytest.raises(ValueError, match=match):
        FrameDetections(BOX, scores, labels, field='frame 3')


def test_label_outside_the_classes_names_the_frame(tmp_path):
    frames = [FrameDetections.empty(), FrameDetections(BOX, [0.5], [7])]
    with pytest.raises(ValueError, match="'seq': frame 1: label 7 outside the 3 classes"):
        SequenceDetections('seq', frames)
    ok = SequenceDetections('seq', frames, dict(classes=[f'c{i}' for i in range(8)]))
    ok.save(tmp_path / 'd.npz')
    assert SequenceDetections.load(tmp_path / 'd.npz').frames[1].labels[0] == 7
