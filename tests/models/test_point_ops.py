"""FSD's voxel→point neck and pre-voxelization against loops."""
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.models.voxel_encoders import pre_voxelize, voxel_to_point

RANGE = (-4, -4, -2, 4, 4, 2)


def test_neck_gives_each_point_its_voxel_feature_and_centre_offset():
    torch.manual_seed(0)
    vfe = MODELS.build(dict(type='DynamicScatterVFE', voxel_size=(0.5, 0.5, 0.5),
                            point_cloud_range=RANGE)).eval()
    xyz = torch.rand(100, 3) * torch.tensor([8.0, 8, 3.9]) - torch.tensor([4.0, 4, 1.95])
    pts = torch.cat([xyz, torch.rand(100, 2)], 1)
    pts[0, 0] = 9.0  # outside
    out = vfe(pts, torch.zeros(100, dtype=torch.int64))
    f = voxel_to_point(out.features, out.coords, out.point_voxel, pts[:, :3], (0.5,) * 3, RANGE)
    assert f.shape == (99, 67)
    for i in range(1, 100, 17):
        v = out.point_voxel[i]
        c = out.coords[v]
        centre = (torch.tensor([c[3], c[2], c[1]]) + 0.5) * 0.5 + torch.tensor([-4.0, -4, -2])
        torch.testing.assert_close(f[i - 1, :64], out.features[v])
        torch.testing.assert_close(f[i - 1, 64:], pts[i, :3] - centre)


def test_pre_voxelize_averages_every_tensor_per_cube_and_sample():
    xyz = torch.tensor([[0.01, 0.01, 0.01], [0.05, 0.05, 0.05], [0.01, 0.01, 0.01],
                        [0.5, 0.5, 0.5]])
    batch = torch.tensor([0, 0, 1, 0])
    logits = torch.tensor([[1.0, 0.0], [3.0, 2.0], [5.0, 5.0], [7.0, 7.0]])
    res = pre_voxelize(xyz, batch, dict(xyz=xyz, logits=logits), 0.1, RANGE)
    assert res.batch.tolist() == [0, 0, 1]
    assert res.inverse.tolist() == [0, 0, 2, 1]
    torch.testing.assert_close(res.tensors['logits'], torch.tensor([[2.0, 1.0], [7.0, 7.0],
                                                                    [5.0, 5.0]]))
    torch.testing.assert_close(res.tensors['xyz'][0], torch.tensor([0.03, 0.03, 0.03]))
