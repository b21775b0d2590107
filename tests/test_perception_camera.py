"""Onboard camera: intrinsics, extrinsics, and the renderer's own depth against known geometry."""

import math

import pytest
import torch

from colf_mb.perception.camera import (
    CameraPose, CameraSpec, OnboardCameras, backproject, matrix_to_quat, mounted_camera_pose, project, quat_to_matrix,
)
from physics import EnvConfig, TransportEnv
from physics.scene import BOX_SIZE


def test_intrinsics_follow_the_fields_of_view():
    spec = CameraSpec(width=1280, height=720)
    assert spec.fx == pytest.approx(640 / math.tan(0.75))
    assert spec.fy == pytest.approx(360 / math.tan(0.5))
    # the image edges are the field-of-view edges: a ray at hfov/2 lands on u = W
    rays = spec.pixel_rays_cv()
    assert math.atan(rays[0, -1, 0] * 1) == pytest.approx(0.75, abs=spec.fx ** -1)
    assert math.atan(-rays[0, 0, 1]) == pytest.approx(0.5, abs=spec.fy ** -1)


def test_quaternion_matrix_round_trip():
    gen = torch.Generator().manual_seed(0)
    q = torch.randn(64, 4, generator=gen)
    q = q / q.norm(dim=-1, keepdim=True)
    q = torch.where(q[:, 3:] < 0, -q, q)
    assert torch.allclose(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-5)


def test_mounted_camera_looks_forward_from_0_4_m_above_the_base():
    yaw = 0.7
    body_q = torch.tensor([[1.0, 2.0, 0.3, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]])
    pose = mounted_camera_pose(body_q)
    assert pose.position[0].tolist() == pytest.approx([1.0, 2.0, 0.7], abs=1e-6)
    ahead = pose.position + 3.0 * torch.tensor([[math.cos(yaw), math.sin(yaw), 0.0]])
    uv, z = project(ahead, pose, CameraSpec())
    assert uv[0].tolist() == pytest.approx([48.0, 28.0], abs=1e-4)  # the principal point
    assert z.item() == pytest.approx(3.0, abs=1e-5)
    left = pose.position + torch.tensor([[-math.sin(yaw), math.cos(yaw), 0.0]]) + 3.0 * torch.tensor([[math.cos(yaw), math.sin(yaw), 0.0]])
    assert project(left, pose, CameraSpec())[0][0, 0] < 48.0  # the robot's left is the image's left


def test_projection_then_backprojection_through_the_rendered_depth_returns_the_point():
    """Pixel-centre rays hitting the box's front face at known points: projecting those points gives
    the pixel centres back, and back-projecting the pixels with the renderer's depth gives the
    points (within 2 cm)."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset_to(torch.tensor([[0.0, 0.0, 0.0]]), torch.tensor([[[-2.5, 0.3, 0.0], [-3.0, 3.0, 1.5]]]), torch.tensor([[[3.0, 3.0]]]))
    cams = OnboardCameras(env, CameraSpec(width=160, height=96))
    frame = cams.render()
    spec, pose = cams.spec, CameraPose(frame.pose.position[0, 0], frame.pose.rotation[0, 0])
    face_x = -0.5 * BOX_SIZE[0]
    rays = spec.pixel_rays_cv() @ pose.rotation.T  # world directions of the pixel centres
    t = (face_x - pose.position[0]) / rays[..., 0]
    hit = pose.position + t[..., None] * rays
    on_face = (hit[..., 1].abs() < 0.25) & (hit[..., 2] > 0.03) & (hit[..., 2] < BOX_SIZE[2] - 0.03)
    rows, cols = on_face.nonzero(as_tuple=True)
    assert rows.numel() > 50
    points = hit[rows, cols]
    uv, z = project(points, pose, spec)
    assert torch.allclose(uv, torch.stack([cols + 0.5, rows + 0.5], -1).float(), atol=1e-3)
    depth = frame.depth[0, 0][rows, cols]
    back = backproject(torch.stack([cols + 0.5, rows + 0.5], -1).float(), depth, pose, spec)
    err = (back - points).norm(dim=-1)
    assert err.max() < 0.02, f"max back-projection error {err.max():.4f} m"


def test_cameras_see_the_scene_colours_and_sky():
    env = TransportEnv(EnvConfig(num_envs=2, scenario="one_goal"))
    env.reset_to(torch.tensor([[0.0, 0.0, 0.0]] * 2), torch.tensor([[[-2.0, 0.0, 0.0], [-3.0, 3.0, 1.5]]] * 2), torch.tensor([[[3.0, 3.0]]] * 2))
    cams = OnboardCameras(env)
    frame = cams.render(shape_index=True)
    assert frame.rgb.shape == (2, 2, 56, 96, 3) and frame.rgb.dtype == torch.uint8
    face_centre = torch.tensor([-0.5 * BOX_SIZE[0], 0.0, 0.5 * BOX_SIZE[2]])
    uv, _ = project(face_centre, CameraPose(frame.pose.position[0, 0], frame.pose.rotation[0, 0]), cams.spec)
    u, v = int(uv[0]), int(uv[1])
    patch = (slice(v - 2, v + 3), slice(u - 3, u + 4))
    colour = frame.rgb[0, 0][patch].float().mean((0, 1))
    assert colour[0] > 2 * colour[1] and colour[0] > 2 * colour[2]  # the box is red
    assert torch.isinf(frame.depth[0, 0, 0]).all()  # the top row sees the sky
    box_shape = env.layout.shape_index("box")[0]
    assert (frame.shape_index[0, 0][patch] == box_shape).all()
