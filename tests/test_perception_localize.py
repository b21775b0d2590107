"""Similarity map -> 3D point, the trackers' odometry hold, and the observation swap (no rendering)."""

import math

import pytest
import torch

from colf_mb.perception.camera import CameraPose, CameraSpec, backproject, mounted_camera_pose
from colf_mb.perception.localize import LocalizeConfig, localize
from colf_mb.perception.pipeline import replace_targets
from colf_mb.perception.tracker import TargetTracker

SPEC = CameraSpec(width=96, height=56)


def _pose() -> CameraPose:
    body = torch.tensor([[0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0]])
    return mounted_camera_pose(body)


def _blob(rows: slice, cols: slice) -> torch.Tensor:
    sim = torch.zeros(1, 224, 224)
    sim[0, rows, cols] = 0.9
    return sim


def test_centroid_and_pixel_depth_back_project_exactly():
    sim = _blob(slice(100, 120), slice(40, 60))  # centroid (109.5, 49.5) on the 224 grid
    depth = torch.full((1, 56, 96), 4.0)
    det = localize(sim, depth, _pose(), SPEC, LocalizeConfig(centre="surface"))
    u, v = (49.5 + 0.5) * 96 / 224, (109.5 + 0.5) * 56 / 224
    assert det.found.item() and det.pixels.item() == 400
    assert det.uv[0].tolist() == pytest.approx([u, v], abs=1e-4)
    expected = backproject(torch.tensor([[u, v]]), torch.tensor([4.0]), _pose(), SPEC)
    assert torch.allclose(det.point, expected, atol=1e-5)
    # camera at (0, 0, 0.7) looking along +x: the point is 4 m ahead
    assert det.point[0, 0].item() == pytest.approx(4.0, abs=1e-5)


def test_depth_is_clipped_and_no_hit_counts_as_10_m():
    sim = _blob(slice(100, 110), slice(100, 110))
    near = localize(sim, torch.full((1, 56, 96), 0.02), _pose(), SPEC, LocalizeConfig(centre="surface"))
    sky = localize(sim, torch.full((1, 56, 96), math.inf), _pose(), SPEC, LocalizeConfig(centre="surface"))
    assert near.depth.item() == pytest.approx(0.1) and sky.depth.item() == pytest.approx(10.0)


def test_extent_centre_moves_the_point_half_the_visible_width_away():
    sim = _blob(slice(100, 120), slice(100, 124))  # 24 map columns wide
    depth = torch.full((1, 56, 96), 3.0)
    surface = localize(sim, depth, _pose(), SPEC, LocalizeConfig(centre="surface"))
    centre = localize(sim, depth, _pose(), SPEC, LocalizeConfig(centre="extent"))
    half_width = 0.5 * (24 * 96 / 224) / SPEC.fx * 3.0
    ray = surface.point[0, :2] / surface.point[0, :2].norm()
    assert torch.allclose(centre.point[0, :2], surface.point[0, :2] + half_width * ray, atol=1e-5)


def test_largest_component_ignores_the_smaller_blob():
    sim = _blob(slice(100, 130), slice(20, 50))
    sim[0, 100:105, 180:185] = 0.95
    depth = torch.full((1, 56, 96), 2.0)
    everything = localize(sim, depth, _pose(), SPEC, LocalizeConfig(centre="surface"))
    largest = localize(sim, depth, _pose(), SPEC, LocalizeConfig(component="largest", centre="surface"))
    assert largest.pixels.item() == 900 and everything.pixels.item() == 925
    assert largest.uv[0, 0].item() == pytest.approx((34.5 + 0.5) * 96 / 224, abs=1e-4)
    assert everything.uv[0, 0].item() > largest.uv[0, 0].item()


def test_largest_component_labels_each_view_on_its_own():
    from colf_mb.perception.localize import largest_component

    mask = torch.zeros(4, 12, 12, dtype=torch.bool)
    mask[0, 0:2, 0:2] = True  # 4 px
    mask[0, 5:8, 5:7] = True  # 6 px: view 0 keeps this one
    mask[1, 0:2, 0:1] = True  # 2 px on view 0's 4 px blob: joined across views that blob would count 6 and win view 0
    mask[1, 9:12, 9:12] = True  # 9 px
    mask[3, 0:2, 0:2] = True  # two equal blobs: the first in raster order is kept
    mask[3, 10:12, 10:12] = True
    mask[3, 11, 0] = True  # one pixel, diagonal to nothing
    keep = largest_component(mask)
    assert keep[0].sum() == 6 and keep[0, 5:8, 5:7].all()
    assert keep[1].sum() == 9 and keep[1, 9:12, 9:12].all()
    assert not keep[2].any()
    assert keep[3].sum() == 4 and keep[3, 0:2, 0:2].all()
    diagonal = torch.zeros(1, 5, 5, dtype=torch.bool)
    diagonal[0, 1, 1] = diagonal[0, 2, 2] = diagonal[0, 3, 3] = True  # 8-connected: one component of 3
    diagonal[0, 0, 4] = True
    assert largest_component(diagonal).sum() == 3


def test_largest_component_on_the_device_matches_scipy():
    """The GPU path (label propagation, run here on the CPU) against scipy's labelling: random masks
    of every density, and a snake whose one component is 9 rows long end to end."""
    from colf_mb.perception.localize import _largest_component_propagate, _largest_component_scipy

    gen = torch.Generator().manual_seed(0)
    for density in (1.0, 0.7, 0.55, 0.5, 0.4, 0.1, 0.005):
        mask = torch.rand(30, 24, 32, generator=gen) < density
        mask[::7] = False
        assert torch.equal(_largest_component_propagate(mask), _largest_component_scipy(mask)), density
    snake = torch.zeros(2, 36, 36, dtype=torch.bool)
    snake[0, ::4] = True
    for row in range(0, 32, 8):
        snake[0, row:row + 4, 35] = True
        snake[0, row + 4:row + 8, 0] = True
    snake[0, 20, 10:14] = False  # cut one row: two components of different sizes
    snake[1, 30:, 30:] = True
    keep = _largest_component_propagate(snake)
    assert torch.equal(keep, _largest_component_scipy(snake))
    assert keep[0, 0, 0] and keep[0, 20, 20] and not keep[0, 20, 5] and not keep[0, 32, 20] and keep[1].sum() == 36


def test_nothing_above_the_threshold_is_no_detection():
    sim = torch.full((2, 224, 224), 0.49)
    det = localize(sim, torch.full((2, 56, 96), 2.0), CameraPose(*(t.expand(2, *t.shape[1:]) for t in (_pose().position, _pose().rotation))), SPEC)
    assert not det.found.any()


def test_bad_localize_options_list_the_choices():
    with pytest.raises(ValueError, match="valid choices: all, largest"):
        LocalizeConfig(component="biggest")
    with pytest.raises(ValueError, match="threshold"):
        LocalizeConfig(threshold=1.5)


def test_tracker_holds_the_last_estimate_through_the_robots_odometry():
    tracker = TargetTracker(num_envs=1)
    robot_xy = torch.zeros(1, 2, 2)
    robot_yaw = torch.zeros(1, 2)
    tracker.update(torch.tensor([[False, False]]), torch.zeros(1, 2, 2))
    assert tracker.counts["searching"].sum() == 2
    tracker.update(torch.tensor([[True, False]]), torch.tensor([[[2.0, 1.0], [9.0, 9.0]]]))
    # robot 0 then turns +90 deg and walks 1 m along +x: the point (2, 1) is at (1, -1) in its frame
    robot_xy[0, 0] = torch.tensor([1.0, 0.0])
    robot_yaw[0, 0] = math.pi / 2
    tracker.update(torch.tensor([[False, False]]), torch.zeros(1, 2, 2))
    est = tracker.in_robot_frame(robot_xy, robot_yaw)
    assert est[0, 0].tolist() == pytest.approx([1.0, -1.0], abs=1e-6)
    assert est[0, 1].tolist() == [0.0, 0.0]  # robot 1 has seen nothing
    assert tracker.counts["detected"].tolist() == [[1, 0]]
    assert tracker.counts["held"].tolist() == [[1, 0]]
    assert tracker.counts["searching"].tolist() == [[1, 3]]
    tracker.reset(torch.tensor([True]))
    assert not tracker.seen.any()


def test_replace_targets_swaps_o_obj_and_o_goal_in_every_group():
    obs = {"symmetric": torch.arange(2 * 2 * 13, dtype=torch.float32).view(2, 2, 13), "critic": torch.zeros(2, 20)}
    obs["leader"] = obs["symmetric"][:, 0].clone()
    obs["follower"] = torch.cat([obs["symmetric"][:, 1, :2], obs["symmetric"][:, 1, 4:]], -1)
    o_obj, o_goal = torch.full((2, 2, 2), -1.0), torch.full((2, 2, 2), -2.0)
    out = replace_targets(obs, o_obj, o_goal)
    assert (out["leader"][:, :2] == -1).all() and (out["leader"][:, 2:4] == -2).all()
    assert torch.equal(out["leader"][:, 4:], obs["leader"][:, 4:])
    assert (out["follower"][:, :2] == -1).all() and torch.equal(out["follower"][:, 2:], obs["follower"][:, 2:])
    assert torch.equal(out["critic"], obs["critic"])
    assert obs["leader"][0, 0] == 0.0  # the input is not modified


def test_the_batched_masked_quantile_is_torch_quantile_per_view():
    from colf_mb.perception.localize import masked_quantile

    gen = torch.Generator().manual_seed(0)
    values = torch.rand(40, 12, 18, generator=gen) * 5
    mask = torch.rand(40, 12, 18, generator=gen) < torch.rand(40, 1, 1, generator=gen) * 0.3
    mask[3] = False
    mask[4] = False
    mask[4, 2, 2] = True  # a single pixel
    for q in (0.1, 0.5):
        expected = torch.stack([values[i][mask[i]].quantile(q) if mask[i].any() else torch.tensor(10.0) for i in range(40)])
        torch.testing.assert_close(masked_quantile(values, mask, q, 10.0), expected, atol=1e-6, rtol=0)


def test_goal_tracker_keeps_the_fuller_view_of_a_landmark():
    """keep_ratio 0.5: a detection with less than half the pixels of the largest mask seen (the landmark half
    hidden behind the box) leaves the estimate where the full view put it; keep_ratio 0 takes every detection."""
    full, sliver, again = (torch.tensor([[[2.0, 1.0], [5.0, 5.0]]]), torch.tensor([[[1.7, 1.0], [5.0, 5.0]]]),
                           torch.tensor([[[2.05, 1.0], [5.0, 5.0]]]))
    found = torch.tensor([[True, False]])
    keep, every = TargetTracker(num_envs=1, keep_ratio=0.5), TargetTracker(num_envs=1)
    for tracker in (keep, every):
        tracker.update(found, full, pixels=torch.tensor([[1000.0, 0.0]]))
        tracker.update(found, sliver, pixels=torch.tensor([[300.0, 0.0]]))
    assert keep.world_xy[0, 0].tolist() == [2.0, 1.0]
    assert every.world_xy[0, 0].tolist() == pytest.approx([1.7, 1.0])
    assert keep.counts["rejected"].tolist() == [[1, 0]] and keep.counts["detected"].tolist() == [[1, 0]]
    assert keep.counts["held"].tolist() == [[0, 0]] and every.counts["rejected"].sum() == 0
    keep.update(found, again, pixels=torch.tensor([[600.0, 0.0]]))  # at least half of 1000: taken
    assert keep.world_xy[0, 0].tolist() == pytest.approx([2.05, 1.0])
    keep.reset(torch.tensor([True]))  # a new episode forgets the largest mask too
    keep.update(found, sliver, pixels=torch.tensor([[300.0, 0.0]]))
    assert keep.world_xy[0, 0].tolist() == pytest.approx([1.7, 1.0])
    with pytest.raises(ValueError, match="needs each detection's mask size"):
        keep.update(found, full)
    with pytest.raises(ValueError, match=r"keep_ratio must be in \[0, 1\].*got 1.5"):
        TargetTracker(num_envs=1, keep_ratio=1.5)
    from colf_mb.perception.pipeline import PerceptionConfig

    with pytest.raises(ValueError, match=r"goal_keep_ratio must be in \[0, 1\].*got -0.1"):
        PerceptionConfig(goal_keep_ratio=-0.1)


def test_tracker_sets_the_range_of_touching_robots_on_their_bearing():
    tracker = TargetTracker(num_envs=2)
    robots = torch.tensor([[[0.0, 0.0], [1.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]]])
    tracker.update(torch.tensor([[True, True], [False, False]]), torch.tensor([[[0.6, 0.8], [1.0, 3.0]], [[5.0, 5.0], [5.0, 5.0]]]))
    touching = torch.tensor([[True, False], [True, True]])
    tracker.set_range(robots, 0.5, touching)
    assert tracker.world_xy[0, 0].tolist() == pytest.approx([0.3, 0.4], abs=1e-6)  # 1.0 m out on (0.6, 0.8): now 0.5 m
    assert tracker.world_xy[0, 1].tolist() == [1.0, 3.0]  # not touching: untouched
    assert not tracker.seen[1].any() and tracker.world_xy[1].abs().sum() == 0  # nothing seen yet: no bearing, nothing set
    assert tracker.touched.tolist() == [[1, 0], [0, 0]]
    close = torch.tensor([[[0.1, 0.0], [1.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]]])
    tracker.set_range(close, 0.5, touching)  # an estimate nearer than the range is moved out to it
    assert tracker.world_xy[0, 0].tolist() == pytest.approx([0.1 + 0.5 * 0.2 / math.hypot(0.2, 0.4), 0.5 * 0.4 / math.hypot(0.2, 0.4)], abs=1e-6)
    summary = tracker.summary()
    assert summary["leader"]["touched"] == pytest.approx(2 / 2) and summary["follower"]["touched"] == 0.0


def test_object_touch_options_are_checked():
    from colf_mb.perception.pipeline import PerceptionConfig

    with pytest.raises(ValueError, match=r"object_range must be None or in \(0, 2\] m, got -0.1"):
        PerceptionConfig(object_touch=True, object_range=-0.1)
