"""The report of an auto-labelling run: ``report.md`` and a self-contained ``report.html``
(pictures embedded as base64 PNG), written from one list of blocks.

Contents: the configuration, one row per stage (sequences run / up to date / failed, tracks,
boxes, seconds), failed sequences, and per sequence (at most ``report.max_sequences``) BEV
pictures of ``report.bev_frames`` frames before (proposals) and after refinement and
post-processing (tracks coloured by id; GT solid when present; ego frame, metres) and the
stacked shapes of a few of its longest vehicle tracks (box coordinates). When every frame has
GT, the all-stages table (L2 3D APH, T-FN, H-TP, MOTA per class; our evaluator, the official
Waymo semantics) is added, with the points-free baselines the proposals combine (tracks
smoothed, tracks rescored) when they combine both, and (with a refiner) the proposals
through the same post-processing as the labels: the final labels' baseline without the
refiner. ``result.quality`` and ``quality.txt`` keep it as a text table (all metrics,
:func:`~ctrl_plugin.evaluation.functional.stage_table`).
"""
import base64
import html
import os
from typing import List

import numpy as np

from ...structures import DEFAULT_CLASSES, Sequence, SequenceDetections, TrackSet
from .layout import RunLayout
from .settings import ProposalSettings

STAGE_FILES = (('base detections', 'detections'), ('tracks', 'tracks'),
               ('proposals', 'proposals'), ('refined', 'refined'), ('labels (final)', 'final'))


def _stage_table(result) -> tuple:
    head = ['stage', 'run', 'up to date', 'failed', 'tracks', 'boxes', 'seconds']
    rows = [[s.name, s.run, s.kept, s.failed, s.tracks, s.boxes, f'{s.seconds:.1f}']
            for s in result.stages.values()]
    return head, rows


def _baselines(proposals: ProposalSettings) -> list:
    """``(title, fn(TrackSet) -> TrackSet)`` of the points-free baselines that are one
    part of proposals made of both rescoring and smoothing (each alone, from the tracks)."""
    if not (proposals.rescorer and proposals.smoothing_window):
        return []
    from .stages import proposals as make
    return [('tracks smoothed (baseline)', lambda ts: make(
                ts, ProposalSettings(smoothing_window=proposals.smoothing_window))),
            ('tracks rescored (baseline)', lambda ts: make(
                ts, ProposalSettings(rescorer=proposals.rescorer)))]


def _quality_table(seqs: List[Sequence], layout: RunLayout, proposals,
                   postprocess: tuple = ()) -> tuple:
    """All stages scored against the GT (the sequences must carry GT in every frame), the
    points-free baselines the proposals combine (:func:`_baselines`) after the tracks, and,
    when there are ``postprocess`` steps, the proposals through those same steps after the
    proposals (the baseline of the final labels without the refiner; TCO, when configured,
    runs again for it)."""
    from ...evaluation.functional import (
        detections_eval_set,
        evaluate_all,
        gt_eval_set,
        stage_table,
        trackset_eval_set,
    )
    gt = gt_eval_set(seqs)
    head = ['class', 'stage', 'L2 3D APH %', 'T-FN %', 'H-TP %', 'MOTA %']
    rows = []
    reports = []
    for title, folder in STAGE_FILES:
        paths = [layout.stage_file(folder, s.name) for s in seqs]
        if not all(os.path.isfile(p) for p in paths):
            continue
        if folder == 'detections':
            pred = detections_eval_set(seqs, [SequenceDetections.load(p) for p in paths])
            rep = evaluate_all(gt, pred, with_mot=False)
        else:
            sets = [TrackSet.load(p) for p in paths]
            pred = trackset_eval_set(seqs, sets)
            rep = evaluate_all(gt, pred, with_mot=True)
        reports.append((title, rep, pred))
        if folder == 'tracks':
            for name, fn in _baselines(proposals):
                base = trackset_eval_set(seqs, [fn(ts) for ts in sets])
                reports.append((name, evaluate_all(gt, base, with_mot=True), base))
        if folder == 'proposals' and postprocess:
            from .stages import postprocess as run_steps
            base = trackset_eval_set(seqs, [run_steps(seq, ts, list(postprocess))
                                            for seq, ts in zip(seqs, sets)])
            reports.append(('proposals post-processed (baseline)',
                            evaluate_all(gt, base, with_mot=True), base))
    for c in DEFAULT_CLASSES:
        for title, rep, _ in reports:
            ins = rep.inspection.get(c)
            if ins is None:
                continue
            mot = rep.mot.get(c) if rep.mot else None
            rows.append([c, title, f'{100 * rep.det_3d.aph[(c, 2)]:.2f}', f'{ins.t_fn_pct:.2f}',
                         f'{ins.h_tp_pct:.2f}', 'n/a' if mot is None else f'{100 * mot.mota:.2f}'])
    text = stage_table([(title, rep.flat()) for title, rep, _ in reports],
                       reference='proposals',
                       title='every stage against the GT (ΔL2 APH: against the proposals, '
                       'the refiner\'s input)')
    text += '\n\n' + error_table(gt, reports)
    return head, rows, text


def error_table(gt, reports: list) -> str:
    """The error decomposition: per class and stage, the rms of the errors of the matched
    boxes (:func:`~ctrl_plugin.evaluation.functional.detector_errors.error_decomposition`:
    matched by BEV centre distance, errors in the GT box frame) beside T-FN and H-FP."""
    from ...evaluation.functional.detector_errors import COMPONENTS, error_decomposition
    stats = [(title, rep, error_decomposition(gt, pred)) for title, rep, pred in reports]
    head = (f'{"class":<12}{"stage":<30}' + ''.join(f'{c:>8}' for c in COMPONENTS)
            + f'{"matched":>9}{"T-FN%":>8}{"H-FP%":>8}')
    lines = ['error decomposition: rms of the matched boxes\' errors (m; size relative; yaw '
             'rad, after folding π flips), matched by BEV centre distance', head,
             '-' * len(head)]
    for c in DEFAULT_CLASSES:
        for title, rep, st in stats:
            ins = rep.inspection.get(c)
            if c not in st or ins is None:
                continue
            comp = st[c].components
            lines.append(f'{c:<12}{title[:29]:<30}' + ''.join(
                f'{comp[k].rms:>8.3f}' for k in COMPONENTS) + f'{st[c].matched:>9d}'
                f'{ins.t_fn_pct:>8.2f}{ins.h_fp_pct:>8.2f}')
    return '\n'.join(lines)


def _pictures(seq: Sequence, layout: RunLayout, folder: str, frames: int, shapes: int) -> list:
    """BEV pictures (before / after) of ``frames`` frames and one shapes picture."""
    from ...geometry import world_to_ego_boxes
    from ...visualization import plot_bev
    before_ts = TrackSet.load(layout.stage_file(folder, seq.name))
    after_ts = TrackSet.load(layout.stage_file('final', seq.name))
    before, after = before_ts.by_frame(), after_ts.by_frame()
    blocks = []
    picks = np.unique(np.linspace(0, len(seq) - 1, frames + 2)[1:-1].round().astype(int)) \
        if len(seq) else []
    for f in picks:
        pts = seq.load_points(int(f))
        gt = seq.frames[f].gt
        for tag, by in (('proposals', before), ('labels', after)):
            ft = by.get(int(f))
            boxes = world_to_ego_boxes(ft.boxes_world, seq.frames[f].ego2world) if ft else None
            path = os.path.join(layout.path('report'), f'{seq.name}_{f:04d}_{tag}.png')
            plot_bev(path, pts, gt.bboxes_3d if gt is not None else None,
                     seq.gt_labels(int(f)) if gt is not None else None,
                     DEFAULT_CLASSES, title=f'{seq.name} frame {f}: {tag}',
                     pred_boxes=boxes, pred_ids=None if ft is None else ft.track_ids)
            blocks.append(('img', path, f'{seq.name}, frame {f}, {tag} (dashed: tracks '
                           'coloured by id; solid: GT when present; ego frame, metres)'))
    shape = _shapes_picture(seq, layout, before_ts, after_ts, shapes)
    if shape:
        blocks.append(('img', shape, f'{seq.name}: stacked points of its {shapes} longest '
                       'vehicle tracks in box coordinates, before and after'))
    return blocks


def _shapes_picture(seq: Sequence, layout: RunLayout, before_ts: TrackSet, after: TrackSet,
                    count: int):
    from ...visualization.shapes import plot_track_shapes, track_shape_panels
    before = {t.track_id: t for t in before_ts}
    chosen = sorted((t for t in after if t.label == 0 and t.track_id in before), key=len,
                    reverse=True)[:count]
    if not chosen:
        return None
    rows = track_shape_panels(seq, [[(f'track {t.track_id}: proposals', before[t.track_id]),
                                     ('labels', t)] for t in chosen])
    path = os.path.join(layout.path('report'), f'{seq.name}_shapes.png')
    return plot_track_shapes(path, rows, title=f'{seq.name}: stacked shapes')


#: what quality.txt and the report say for sequences without GT
NO_GT = 'no GT: quality not scored'


def write_report(labeler, seqs: List[Sequence], layout: RunLayout, result) -> str:
    """Write ``report.md`` and ``report.html`` of the run; returns the ``.md`` path."""
    s = labeler.settings
    opts = dict(dict(max_sequences=4, bev_frames=1, shapes=3), **s.report)
    ref = s.refiner
    from .operating_point import describe
    from .provenance import headline
    blocks = [('h1', 'Auto-labelling report'), ('p', headline(labeler.provenance())),
              ('p', describe(labeler.operating_point(), s.export.operating_point)),
              ('p', f'{len(seqs)} sequence(s) labelled, {len(result.errors)} failed. '
                    f'Detector: {s.detector.to_dict()}; tracker: {s.tracker}; proposals: '
                    f'{s.proposals.to_dict()}; refiner: '
                    + ('none (labels from the proposals)' if ref is None else
                       f'{ref.config} @ {ref.checkpoint}, TTA {ref.tta}'
                       + (f', for {", ".join(ref.classes)} only (every other class keeps '
                          'its proposals)' if ref.classes else ''))
                    + f'; post-processing: {[d["type"] for d in s.postprocess] or "none"}.'),
              ('h2', 'Stages'), ('table',) + _stage_table(result)]
    if result.errors:
        blocks += [('h2', 'Failed sequences (skipped)'),
                   ('table', ['sequence', 'error'], [[k, v] for k, v in result.errors.items()])]
    if seqs and all(f.gt is not None for q in seqs for f in q.frames):
        head, rows, result.quality = _quality_table(
            seqs, layout, s.proposals, s.postprocess if ref is not None else ())
        with open(layout.quality, 'w') as fh:
            fh.write(result.quality + '\n')
        blocks += [('h2', 'Quality against the GT (LEVEL_2)'), ('table', head, rows)]
    elif seqs:  # unlabelled (or partly labelled) sequences: the labels are made, not scored
        labelled = sum(all(f.gt is not None for f in q.frames) for q in seqs)
        result.quality = (f'{NO_GT}: {labelled} of {len(seqs)} sequence(s) have GT in every '
                          'frame (the quality table needs it in all of them)')
        with open(layout.quality, 'w') as fh:
            fh.write(result.quality + '\n')
        blocks += [('h2', 'Quality against the GT'), ('p', result.quality)]
    folder = 'proposals'
    for seq in seqs[:int(opts['max_sequences'])]:
        blocks.append(('h2', f'Sequence {seq.name}'))
        blocks += _pictures(seq, layout, folder, int(opts['bev_frames']), int(opts['shapes']))
    md_path = layout.report_md
    with open(md_path, 'w') as fh:
        fh.write(render_markdown(blocks, layout.root))
    with open(layout.report_html, 'w') as fh:
        fh.write(render_html(blocks))
    return md_path


def render_markdown(blocks: list, root: str) -> str:
    """Markdown of the blocks (pictures linked relative to ``root``)."""
    out = []
    for b in blocks:
        if b[0] in ('h1', 'h2'):
            out.append(('# ' if b[0] == 'h1' else '## ') + b[1])
        elif b[0] == 'p':
            out.append(b[1])
        elif b[0] == 'table':
            out.append('| ' + ' | '.join(map(str, b[1])) + ' |')
            out.append('|' + '---|' * len(b[1]))
            out += ['| ' + ' | '.join(map(str, r)) + ' |' for r in b[2]]
        elif b[0] == 'img':
            out.append(f'![{b[2]}]({os.path.relpath(b[1], root)})')
        out.append('')
    return '\n'.join(out)


def render_html(blocks: list) -> str:
    """One self-contained HTML page of the blocks (pictures embedded)."""
    esc = html.escape
    body = []
    for b in blocks:
        if b[0] in ('h1', 'h2'):
            body.append(f'<{b[0]}>{esc(b[1])}</{b[0]}>')
        elif b[0] == 'p':
            body.append(f'<p>{esc(b[1])}</p>')
        elif b[0] == 'table':
            head = ''.join(f'<th>{esc(str(h))}</th>' for h in b[1])
            rows = ''.join('<tr>' + ''.join(f'<td>{esc(str(v))}</td>' for v in r) + '</tr>'
                           for r in b[2])
            body.append(f'<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>')
        elif b[0] == 'img':
            with open(b[1], 'rb') as fh:
                data = base64.b64encode(fh.read()).decode()
            body.append(f'<figure><img alt="{esc(b[2])}" src="data:image/png;base64,{data}">'
                        f'<figcaption>{esc(b[2])}</figcaption></figure>')
    style = ('body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:'
             'collapse}td,th{border:1px solid #999;padding:2px 8px;text-align:right}'
             'img{max-width:540px;display:inline-block}figure{display:inline-block;margin:4px}')
    return ('<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>Auto-labelling '
            f'report</title><style>{style}</style></head><body>\n' + '\n'.join(body)
            + '\n</body></html>\n')
