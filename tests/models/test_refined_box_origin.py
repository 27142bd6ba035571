"""Where each box came from (observed / filled / extended) survives the refiner, Track TTA
and the refined TrackSets: a track seen in frames 2–5 and 8–9 of 12 comes out of
``TrackRefiner.predict`` → ``TrackTTAModel`` merge → ``TrackRefineMetric(out_dir=...)`` with
the sources the tracker gave it, and with its proposal scores beside the refined ones."""
import json

import numpy as np
import torch
from mmdet3d.registry import DATASETS, METRICS, MODELS

from ctrl_plugin.datasets.transforms import collate_tracks
from ctrl_plugin.models.tta.track_tta_model import TrackTTAModel
from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.structures import FrameDetections, SequenceDetections, TrackSet, TrackSource
from ctrl_plugin.track_database import build_sequence_track_data, write_database
from ctrl_plugin.tracking import track_sequence
from tests.conftest import make_frames
from tests.models.test_refiner import SMALL_BACKBONE, SMALL_HEAD

SEEN = [2, 3, 4, 5, 8, 9]


def gapped_track(tmp_path):
    frames = make_frames(12)
    seq = write_sequence(tmp_path / 'seqs', 'gap', frames, {})
    dets = SequenceDetections('gap', [FrameDetections(f.gt.bboxes_3d, [0.9], [0]) if i in SEEN
                                      else FrameDetections.empty()
                                      for i, f in enumerate(frames)])
    ts = track_sequence(dets, seq.timestamps, seq.poses)
    recs, gt, meta, stats = build_sequence_track_data(seq, ts)
    write_database(str(tmp_path / 'gap.npz'), 'gap', recs, gt, meta)
    manifest = tmp_path / 'manifest.json'
    manifest.write_text(json.dumps(dict(split='test', sequences=[dict(
        name='gap', file='gap.npz', tracks=stats.tracks)])))
    return ts, manifest


def test_refined_boxes_keep_their_origin(tmp_path):
    ts, manifest = gapped_track(tmp_path)
    (track,) = ts.tracks
    expected = np.full(12, int(TrackSource.OBSERVED), np.int8)
    expected[[6, 7]] = TrackSource.FILLED
    expected[[0, 1]] = TrackSource.EXTENDED_BACKWARD
    expected[[10, 11]] = TrackSource.EXTENDED_FORWARD
    np.testing.assert_array_equal(track.frame_idx, np.arange(12))
    np.testing.assert_array_equal(track.source, expected)  # what the tracker gave
    ds = DATASETS.build(dict(type='TrackDataset', ann_file=str(manifest), test_mode=True,
                             pipeline=[dict(type='PackTrackInputs')]))
    torch.manual_seed(0)
    model = MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE,
                              head=SMALL_HEAD)).eval()
    with torch.no_grad():
        (sample,) = model.predict(**model.data_preprocessor(collate_tracks([ds[0]]), False))
    inst = sample.pred_instances_3d
    np.testing.assert_array_equal(inst.source.numpy(), expected)
    np.testing.assert_allclose(inst.proposal_scores.numpy(), track.scores, rtol=1e-6)
    merged = TrackTTAModel._merge_track([sample, sample])  # identical views
    np.testing.assert_array_equal(merged.pred_instances_3d.source.numpy(), expected)
    metric = METRICS.build(dict(type='TrackRefineMetric', seq_root=str(tmp_path / 'seqs'),
                                out_dir=str(tmp_path / 'refined'), write_only=True))
    metric.process(None, [merged.to_dict()])
    metric.compute_metrics(metric.results)
    (refined,) = TrackSet.load(tmp_path / 'refined' / 'gap.npz').tracks
    np.testing.assert_array_equal(refined.source, expected)
    np.testing.assert_array_equal(refined.frame_idx, np.arange(12))
