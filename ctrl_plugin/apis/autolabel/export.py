"""Auto-labelling outputs: labels in the project's sequence format, one mmdet3d info pickle,
the Waymo-style interchange npz and per-frame ``Det3DDataSample`` pickles.

Labels are **ego-frame** LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)`` per frame, as the
input's GT would be, so the written sequences train any mmdet3d detector directly
(``SequenceFrameDataset``); each predicted instance carries ``bbox_3d``, ``bbox_label_3d``,
``track_id``, ``num_lidar_pts`` (points inside the box, counted here), ``difficulty``, and ours
``score`` (the label's, i.e. refined), ``proposal_score`` (the refiner's input score of the
same track and frame; the score itself without a refiner) and ``source``
(:class:`~ctrl_plugin.structures.TrackSource`: observed, filled, extended). The input's GT, when
there is any, is not copied (the labels replace it). Point files are referenced by absolute
path, not copied.
"""
import os
import pickle
from typing import Dict, List, Optional

import numpy as np

from ...geometry import count_points_in_boxes, world_to_ego_boxes
from ...sequences.sequence_format import FORMAT_VERSION, dump_index, frame_info
from ...structures import FrameRecord, GTInstances, Sequence, TrackSet
from ...structures.det3d_samples import trackset_to_det3d_samples
from ...utils.io import atomic_directory, atomic_write


def proposal_scores(proposals: Optional[TrackSet]) -> Dict[tuple, float]:
    """``{(track_id, frame): score}`` of a proposals TrackSet (empty for None)."""
    out: Dict[tuple, float] = {}
    for t in proposals or []:
        out.update({(t.track_id, int(f)): float(s) for f, s in zip(t.frame_idx, t.scores)})
    return out


def _proposal_column(ft, frame: int, lookup: Optional[Dict[tuple, float]]) -> np.ndarray:
    if lookup is None:
        return np.asarray(ft.scores, np.float64)
    return np.array([lookup.get((tid, frame), np.nan) for tid in ft.track_ids])


def label_sequence(seq: Sequence, trackset: TrackSet, count_points: bool = True,
                   provenance: Optional[dict] = None,
                   proposals: Optional[Dict[tuple, float]] = None) -> tuple:
    """``(Sequence with predicted instances, per-frame (scores, sources, proposal
    scores))`` of ``trackset`` (world frame) on ``seq``'s frames; point files by absolute
    path; ``provenance`` (:mod:`.provenance`) goes into the metainfo; ``proposals``: the
    :func:`proposal_scores` of the refiner's input (None: the scores themselves)."""
    by_frame = trackset.by_frame()
    frames, extra = [], []
    for i, frame in enumerate(seq.frames):
        ft = by_frame.get(i)
        if ft is None:
            inst = GTInstances.empty()
            extra.append((np.zeros(0), np.zeros(0, np.int8), np.zeros(0)))
        else:
            boxes = world_to_ego_boxes(ft.boxes_world, frame.ego2world)
            pts = count_points_in_boxes(seq.load_points(i), boxes) if count_points else \
                np.full(len(boxes), -1, np.int64)
            inst = GTInstances(boxes, ft.labels, ft.track_ids, pts)
            extra.append((ft.scores, ft.source, _proposal_column(ft, i, proposals)))
        frames.append(FrameRecord(frame.frame_idx, frame.timestamp, frame.ego2world,
                                  os.path.abspath(seq.point_path(i)), frame.num_pts_feats,
                                  inst, frame.sample_idx, frame.num_points))
    meta = dict(seq.metainfo, labels_from='ctrl_plugin autolabel',
                tracker_settings=trackset.metainfo)
    if provenance is not None:
        meta['provenance'] = provenance
    return Sequence(seq.name, frames, seq.root, meta), extra


def label_infos(labelled: Sequence, extra: list) -> List[dict]:
    """The mmdet3d v2 frame infos of a :func:`label_sequence` result, with ``score``,
    ``proposal_score`` and ``source`` in every instance."""
    infos = []
    for i in range(len(labelled)):
        info = frame_info(labelled, i)
        scores, sources, props = extra[i]
        for inst, s, src, p in zip(info.get('instances', []), scores, sources, props):
            inst['score'] = float(s)
            inst['proposal_score'] = float(p)
            inst['source'] = int(src)
        infos.append(info)
    return infos


def write_label_sequence(seq: Sequence, trackset: TrackSet, out_root: str,
                         provenance: Optional[dict] = None,
                         proposals: Optional[Dict[tuple, float]] = None) -> List[dict]:
    """Write ``out_root/<name>/sequence.pkl`` (atomically) with the predicted labels; returns
    its frame infos."""
    labelled, extra = label_sequence(seq, trackset, provenance=provenance, proposals=proposals)
    infos = label_infos(labelled, extra)
    with atomic_directory(os.path.join(out_root, seq.name)) as tmp:
        dump_index(labelled, tmp, infos)
    return infos


def write_infos_pkl(path: str, infos: List[dict], classes,
                    provenance: Optional[dict] = None) -> str:
    """One mmdet3d-style info pickle (``metainfo`` + ``data_list`` of every frame; the
    ``provenance`` in the metainfo)."""
    meta = dict(classes=list(classes), source='ctrl_plugin autolabel',
                format_version=FORMAT_VERSION)
    if provenance is not None:
        meta['provenance'] = provenance
    with atomic_write(path, 'wb') as fh:
        pickle.dump(dict(metainfo=meta, data_list=infos), fh)
    return path


def write_det3d_samples(path: str, seq: Sequence, trackset: TrackSet,
                        provenance: Optional[dict] = None,
                        proposals: Optional[Dict[tuple, float]] = None) -> str:
    """Per-frame ``Det3DDataSample`` list of one sequence, pickled (ego frames); each sample's
    metainfo carries the ``provenance``, its instances ``proposal_scores`` beside
    ``scores_3d``."""
    samples = trackset_to_det3d_samples(trackset, seq.poses)
    by_frame = trackset.by_frame()
    for f, sample in enumerate(samples):
        if provenance is not None:
            sample.set_metainfo(dict(provenance=provenance))
        ft = by_frame.get(f)
        sample.pred_instances_3d.proposal_scores = np.zeros(0) if ft is None else \
            _proposal_column(ft, f, proposals)
    with atomic_write(path, 'wb') as fh:
        pickle.dump(samples, fh)
    return path


def write_waymo_npz(path: str, sequences: List[Sequence], tracksets: List[TrackSet],
                    provenance: Optional[dict] = None,
                    proposals: Optional[List[Optional[Dict[tuple, float]]]] = None) -> str:
    """The Waymo-style interchange npz of all tracks (``tools/analysis_tools/evaluate.py
    --dump-npz``
    layout; the ``provenance`` as its JSON ``meta`` member, the refiner's input scores as
    ``proposal_score``: one :func:`proposal_scores` lookup per trackset, None: the scores)."""
    from ...evaluation.functional import trackset_eval_set
    from ...evaluation.functional.export import export_npz
    from ...structures import Track
    meta = None if provenance is None else dict(provenance=provenance)
    main = trackset_eval_set(sequences, tracksets)
    lookups = proposals or [None] * len(tracksets)
    # the same tracks with the proposal scores: the same boxes in the same order
    alt = [TrackSet(ts.sequence_name, [Track(
        t.track_id, t.label, t.frame_idx, t.boxes_world,
        t.scores if lut is None else [lut.get((t.track_id, int(f)), s)
                                      for f, s in zip(t.frame_idx, t.scores)], t.source)
        for t in ts], ts.num_frames) for ts, lut in zip(tracksets, lookups)]
    columns = dict(proposal_score=trackset_eval_set(sequences, alt).scores)
    return export_npz(main, path, meta, columns)
