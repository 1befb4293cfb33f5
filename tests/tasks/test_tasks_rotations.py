import math

import torch

from fullbody_grasp.tasks import rotations as R

torch.set_num_threads(1)


def _rand_quat(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    q = torch.randn(n, 4, generator=g, dtype=torch.float64)
    return q / q.norm(dim=-1, keepdim=True)


def test_quat_to_6d_hand_computed():
    # 90 deg about z: R = [[0,-1,0],[1,0,0],[0,0,1]] -> columns (0,1,0), (-1,0,0)
    q = torch.tensor([[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    assert torch.allclose(R.quat_to_6d(q), torch.tensor([[0.0, 1.0, 0.0, -1.0, 0.0, 0.0]]), atol=1e-6)


def test_6d_roundtrip_and_sign():
    q = _rand_quat(64)
    back = R.sixd_to_quat(R.quat_to_6d(q))
    # same rotation up to sign; back has w >= 0
    assert torch.allclose(torch.abs((back * q).sum(-1)), torch.ones(64, dtype=torch.float64), atol=1e-9)
    assert (back[:, 3] >= 0).all()
    # matrix from quaternion matches Gram-Schmidt matrix from 6D
    assert torch.allclose(R.sixd_to_matrix(R.quat_to_6d(q)), R.quat_to_matrix(q), atol=1e-9)


def test_sixd_to_matrix_orthonormalises():
    d6 = torch.tensor([[2.0, 0.0, 0.0, 1.0, 3.0, 0.0]])  # a1 along x (scaled), a2 not orthogonal
    m = R.sixd_to_matrix(d6)[0]
    assert torch.allclose(m, torch.eye(3), atol=1e-6)


def test_quat_rotate_and_mul():
    qz = torch.tensor([[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    v = torch.tensor([[1.0, 0.0, 0.0]])
    assert torch.allclose(R.quat_rotate(qz, v), torch.tensor([[0.0, 1.0, 0.0]]), atol=1e-6)
    # two 90 deg rotations = 180 deg about z: x -> -x
    assert torch.allclose(R.quat_rotate(R.quat_mul(qz, qz), v), torch.tensor([[-1.0, 0.0, 0.0]]), atol=1e-6)
    assert torch.allclose(R.quat_rotate_inverse(qz, R.quat_rotate(qz, v)), v, atol=1e-6)


def test_geodesic_angle_inner_product():
    ident = torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    for ang in (0.0, 0.3, 1.0, 2.5, math.pi):
        q = R.quat_from_axis_angle(torch.tensor([[0.0, 1.0, 0.0]]), torch.tensor([ang]))
        # hand-computed: <q, 1> = cos(ang/2); 2 cos^2(ang/2) - 1 = cos(ang) -> arccos = ang
        assert abs(R.quat_geodesic_angle(q, ident).item() - ang) < 1e-3
        # q and -q are the same rotation
        assert abs(R.quat_geodesic_angle(-q, ident).item() - ang) < 1e-3


def test_heading_quat_keeps_yaw_only():
    yaw = R.quat_from_axis_angle(torch.tensor([[0.0, 0.0, 1.0]]), torch.tensor([0.7]))
    tilt = R.quat_from_axis_angle(torch.tensor([[0.0, 1.0, 0.0]]), torch.tensor([0.4]))
    h = R.heading_quat(R.quat_mul(yaw, tilt))
    assert R.quat_geodesic_angle(h, yaw).item() < 1e-3
