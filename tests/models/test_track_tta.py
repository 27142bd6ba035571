"""Track TTA: views, their exact inverses, the circular-median merge, TrackTTAModel."""
import copy
import math

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS, TRANSFORMS

from ctrl_plugin.datasets.transforms import collate_track_views
from ctrl_plugin.geometry.tta_views import (
    TTAView,
    apply_view_boxes,
    apply_view_points,
    circular_median,
    combined_views,
    double_flip_views,
    invert_view_boxes,
    invert_view_chain,
    rotation_views,
)
from ctrl_plugin.models.tta import merge_views
from tests.models.test_refiner import SMALL_BACKBONE, SMALL_HEAD, track_batch


def random_boxes(n=20, seed=0):
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(-50, 50, (n, 2)), rng.uniform(-2, 1, n), rng.uniform(0.5, 5, (n, 3)),
                 rng.uniform(-math.pi, math.pi, n)]


def test_view_lists():
    assert double_flip_views() == [TTAView(), TTAView(False, True), TTAView(True, False),
                                   TTAView(True, True)]
    assert [v.rotation for v in rotation_views()] == pytest.approx(
        [-2 * math.pi / 3, 0.0, 2 * math.pi / 3])
    assert len(combined_views()) == 12 and TTAView().is_identity
    assert not TTAView(rotation=0.1).is_identity


@pytest.mark.parametrize('view', combined_views())
def test_each_view_inverse_is_exact(view):
    boxes = random_boxes()
    seen = apply_view_boxes(boxes, view)
    back = invert_view_boxes(seen, view)
    np.testing.assert_allclose(back[:, :6], boxes[:, :6], atol=1e-12)
    np.testing.assert_allclose(np.cos(back[:, 6] - boxes[:, 6]), 1.0, atol=1e-12)
    # points and boxes move together: a box's centre is a point
    centre = boxes[:, :3]
    np.testing.assert_allclose(apply_view_points(centre, view)[:, :2], seen[:, :2], atol=1e-9)


def test_flip_golden_values():
    box = np.array([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.3]])
    np.testing.assert_allclose(apply_view_boxes(box, TTAView(flip_x=True)),
                               [[1.0, -2.0, 0.0, 4.0, 2.0, 1.5, -0.3]])
    np.testing.assert_allclose(apply_view_boxes(box, TTAView(flip_y=True)),
                               [[-1.0, 2.0, 0.0, 4.0, 2.0, 1.5, math.pi - 0.3]])
    rot = apply_view_boxes(box, TTAView(rotation=math.pi / 2))
    np.testing.assert_allclose(rot, [[-2.0, 1.0, 0.0, 4.0, 2.0, 1.5, 0.3 + math.pi / 2]],
                               atol=1e-12)


def test_view_chain_inverts_in_reverse_order():
    boxes = random_boxes(5, seed=3)
    chain = [TTAView(True, False), TTAView(rotation=2.0)]
    seen = apply_view_boxes(apply_view_boxes(boxes, chain[0]), chain[1])
    back = invert_view_chain(seen, [tuple(v) for v in chain])
    np.testing.assert_allclose(back[:, :6], boxes[:, :6], atol=1e-12)


def test_circular_median_golden_and_flip_robust():
    # odd count: the middle value
    assert circular_median(np.array([0.1, 0.2, 0.3])) == pytest.approx(0.2)
    # one flipped view: the median stays inside the unflipped cluster. Summed distances
    # (hand computed): 0.1 → π+0.1, 0.15 → π+0.05, 0.2 → π+0.1, 0.25 → π+0.25, 3.44 → more
    assert circular_median(np.array([0.1, 0.2, 0.3 + math.pi, 0.25, 0.15])) == pytest.approx(
        0.15)
    # even count: the two middle angles tie, their circular mean
    assert circular_median(np.array([0.1, 0.2, 0.3, 0.1 + math.pi])) == pytest.approx(0.25)
    # across ±π: the median of (π − 0.1, −π + 0.1, π − 0.05) is near π, not 0
    med = circular_median(np.array([math.pi - 0.1, -math.pi + 0.1, math.pi - 0.05]))
    assert math.cos(med - (math.pi - 0.05)) == pytest.approx(1.0)
    # per column along axis 0
    m = circular_median(np.array([[0.0, 1.0], [0.2, 1.2], [0.1, 1.1]]), axis=0)
    np.testing.assert_allclose(m, [0.1, 1.1], atol=1e-12)


def test_merge_of_identical_views_is_identity():
    boxes = random_boxes(7)
    scores = np.linspace(0.1, 0.9, 7)
    merged = merge_views(np.stack([boxes] * 4), np.stack([scores] * 4))
    np.testing.assert_allclose(merged.boxes[:, :6], boxes[:, :6], atol=1e-12)
    np.testing.assert_allclose(np.cos(merged.boxes[:, 6] - boxes[:, 6]), 1.0, atol=1e-12)
    np.testing.assert_allclose(merged.scores, scores)


def test_merge_of_four_views_hand_golden():
    # one time step, 4 views; z_bottom 0 with heights 1.0 / 1.0 / 2.0 / 2.0
    boxes = np.array([[[0.0, 0.0, 0.0, 4.0, 2.0, 1.0, 0.10]],
                      [[1.0, 0.0, 0.0, 4.0, 2.0, 1.0, 0.20]],
                      [[0.0, 2.0, 0.0, 5.0, 2.0, 2.0, 0.30]],
                      [[0.0, 0.0, 0.0, 4.0, 3.0, 2.0, 0.10 + math.pi]]])
    scores = np.array([[0.4], [0.3], [0.2], [0.1]])
    merged = merge_views(boxes, scores)
    # weights 0.4/0.3/0.2/0.1: x = 0.3, y = 0.4, centre z = 0.7·0.5 + 0.3·1 = 0.65
    # l = 4.2, w = 2.1, h = 1.3 → z_bottom = 0.65 − 0.65 = 0; heading: median 0.25
    np.testing.assert_allclose(merged.boxes[0], [0.3, 0.4, 0.0, 4.2, 2.1, 1.3, 0.25],
                               atol=1e-12)
    assert merged.scores[0] == pytest.approx(0.25)


def test_merge_rejects_bad_input():
    with pytest.raises(ValueError, match='expected boxes'):
        merge_views(np.zeros((2, 3, 7)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match='NaN'):
        merge_views(np.full((1, 1, 7), np.nan), np.ones((1, 1)))
    with pytest.raises(ValueError, match='no view'):
        merge_views(np.zeros((0, 1, 7)), np.zeros((0, 1)))
    # all-zero scores: equal weights
    b = np.array([[[0.0, 0, 0, 1, 1, 1, 0]], [[2.0, 0, 0, 1, 1, 1, 0]]])
    assert merge_views(b, np.zeros((2, 1))).boxes[0, 0] == pytest.approx(1.0)


def test_tta_view_transform_from_registry_keeps_input():
    sample = dict(points=np.array([[1.0, 2.0, 0.5, 0.1]], np.float32),
                  proposals=np.array([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.3]]))
    t = TRANSFORMS.build(dict(type='TrackTTAView', flip_x=True, rotation=0.5))
    out = t(dict(sample))
    assert out['tta_view'] == ((True, False, 0.5),)
    np.testing.assert_allclose(sample['points'][0, :2], [1.0, 2.0])  # input untouched
    np.testing.assert_allclose(out['proposals'], apply_view_boxes(sample['proposals'],
                                                                  TTAView(True, False, 0.5)))
    assert out['points'].dtype == np.float32
    # chained views (TestTimeAug's product) accumulate
    out2 = TRANSFORMS.build(dict(type='TrackTTAView', flip_y=True))(out)
    assert out2['tta_view'] == ((True, False, 0.5), (False, True, 0.0))


def view_batches(views):
    """The packed track batch of test_refiner seen in each view, then collated per view."""
    base = track_batch(n_tracks=2)
    offsets = base['point_offset'].tolist()
    poffs = base['proposal_offset'].tolist()
    samples = []
    for b in range(2):
        ins, metas = [], []
        for v in views:
            pts = base['points'][offsets[b]:offsets[b + 1]].numpy()
            props = base['proposals'][poffs[b]:poffs[b + 1]].numpy()
            inputs = dict(points=torch.tensor(apply_view_points(pts, v)),
                          point_frame=base['point_frame'][offsets[b]:offsets[b + 1]],
                          proposals=torch.tensor(apply_view_boxes(props, v),
                                                 dtype=torch.float32),
                          proposal_frame=base['proposal_frame'][poffs[b]:poffs[b + 1]],
                          proposal_scores=base['proposal_scores'][poffs[b]:poffs[b + 1]])
            ins.append(inputs)
            metas.append(dict(base['metas'][b], tta_view=(tuple(v),)))
        samples.append(dict(inputs=ins, metas=metas))
    return collate_track_views(samples)


def build_tta(seed=0):
    torch.manual_seed(seed)
    model = MODELS.build(dict(type='TrackTTAModel', module=dict(
        type='TrackRefiner', backbone=SMALL_BACKBONE, head=SMALL_HEAD)))
    return model.eval()


def test_tta_model_of_identical_views_equals_the_refiner():
    model = build_tta()
    with torch.no_grad():
        plain = model.module.test_step({k: v[0] for k, v in view_batches([TTAView()]).items()})
        data = view_batches([TTAView()] * 4)
        assert len(data['points']) == 4
        merged = model.test_step(data)
    assert len(merged) == len(plain) == 2
    for m, p in zip(merged, plain):
        np.testing.assert_allclose(m.pred_instances_3d.boxes_world,
                                   p.pred_instances_3d.boxes_world, atol=1e-4)
        np.testing.assert_allclose(m.pred_instances_3d.scores_3d.numpy(),
                                   p.pred_instances_3d.scores_3d.numpy(), atol=1e-5)
        assert m.metainfo['track_id'] == p.metainfo['track_id']
        assert 'tta_view' not in m.metainfo and len(m.metainfo['tta_views']) == 4


def test_tta_model_double_flip_runs_and_maps_back():
    """With the 4 flip views each view's boxes come back near the unflipped proposals (the
    untrained refiner makes small corrections), not mirrored."""
    model = build_tta()
    with torch.no_grad():
        merged = model.test_step(view_batches(double_flip_views()))
    props = track_batch(n_tracks=2)['proposals'].numpy()
    got = np.concatenate([m.pred_instances_3d.bboxes_3d.tensor.numpy() for m in merged])
    assert np.abs(got[:, :2] - props[:, :2]).max() < 3.0
    assert np.cos(got[:, 6] - props[:, 6]).min() > 0.5


def test_tta_model_loads_a_plain_refiner_state_dict():
    model = build_tta(seed=1)
    other = build_tta(seed=2).module
    model.load_state_dict(other.state_dict())
    for (k, a), b in zip(model.module.state_dict().items(), other.state_dict().values()):
        assert torch.equal(a, b), k


def test_tta_model_rejects_views_with_different_proposals():
    model = build_tta()
    with torch.no_grad():
        a = model.module.test_step({k: v[0] for k, v in view_batches([TTAView()]).items()})
    b = [copy.deepcopy(s) for s in a]
    b[0].pred_instances_3d.frame_idx = b[0].pred_instances_3d.frame_idx + 1
    with pytest.raises(ValueError, match='different proposals'):
        model.merge_preds([[a[0], b[0]]])
