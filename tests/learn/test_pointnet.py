import numpy as np
import torch

from cfplan.config import load_config
from cfplan.learn.pointnet import PointNet2Regressor, ball_query, farthest_point_sample

NET = load_config().train.network


def test_output_shape_and_permutation_invariance():
    torch.manual_seed(0)
    model = PointNet2Regressor(NET).eval()
    pts = torch.rand(3, 2500, 3)
    task = torch.rand(3, 6)
    with torch.no_grad():
        out = model(pts, task)
        perm = torch.randperm(2500)
        out_perm = model(pts[:, perm], task)
    assert out.shape == (3, 36)
    torch.testing.assert_close(out, out_perm, rtol=1e-5, atol=1e-5)


def test_farthest_point_sample_spreads_points():
    pts = torch.cat([torch.zeros(1, 100, 3), torch.tensor([[[5.0, 0, 0], [-5.0, 0, 0]]])], 1)
    idx = farthest_point_sample(pts, 3)[0].tolist()
    assert {100, 101} <= set(idx)


def test_ball_query_stays_within_radius():
    torch.manual_seed(1)
    pts = torch.rand(2, 200, 3)
    centres = pts[:, :5]
    idx = ball_query(pts, centres, 0.2, 16)
    grouped = torch.gather(pts, 1, idx.reshape(2, -1, 1).expand(-1, -1, 3)).reshape(2, 5, 16, 3)
    dist = (grouped - centres.unsqueeze(2)).norm(dim=-1)
    assert torch.all(dist <= 0.2 + 1e-6)


def test_multi_scale_grouping_option_builds_and_runs():
    from dataclasses import replace

    net = replace(NET, sa1_radii=(0.05, 0.1), sa2_radii=(0.2, 0.3))
    model = PointNet2Regressor(net).eval()
    with torch.no_grad():
        assert model(torch.rand(2, 500, 3), torch.rand(2, 6)).shape == (2, 36)
    assert np.isfinite(sum(p.sum().item() for p in model.parameters()))
