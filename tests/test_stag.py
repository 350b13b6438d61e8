"""STag markers drawn from their codebooks are found by stag-python with the right id and corners, from the flange."""

import dataclasses

import numpy as np
import pytest

from armstrong.calibration.eye_in_hand import view_poses
from armstrong.camera import distort_pixels, project_points
from armstrong.errors import ImageError, TagNotVisibleError
from armstrong.markers import stag
from armstrong.markers.pose import MarkerSpec, marker_corners_mm
from armstrong.robots.mycobot import coords_from_transform
from armstrong.sim.eye_in_hand import EyeInHandWorld
from armstrong.transforms import pose_error, transform_points


def _true_corners(world):
    T = world.camera.true_T_camera_marker()
    corners = transform_points(T, marker_corners_mm(world.rig.marker.size_mm))
    return T, project_points(world.camera.intrinsics(), corners)


@pytest.mark.parametrize("library_hd", [21, 19, 15])
def test_every_flat_render_of_a_library_is_read_with_its_id(library_hd):
    import stag as stag_python

    ids = range(stag.LIBRARIES[library_hd]) if library_hd == 21 else range(0, stag.LIBRARIES[library_hd], 19)
    for marker_id in ids:
        image = np.pad(stag.stag_image(marker_id, library_hd, 300), 60, constant_values=255)
        _, found, _ = stag_python.detectMarkers(image, library_hd)
        assert np.asarray(found).reshape(-1).tolist() == [marker_id]


def test_stag_python_finds_the_flange_cameras_renders_over_many_poses():
    world = EyeInHandWorld(4)
    poses = view_poses(
        24, world.rig.T_base_marker, seed=4, T_ee_camera=world.rig.T_ee_camera, plan=world.arm.plan_coords
    )
    corner_errors, rotation_errors = [], []
    for i, T_base_ee in enumerate(poses):
        # A different marker each time: every id of HD21 is drawn and read at two poses.
        world.rig = dataclasses.replace(world.rig, marker=MarkerSpec("stag", i % 12, 50.0, 21))
        world.arm.send_coords(coords_from_transform(T_base_ee), 50)
        color, _ = world.camera.render()
        found = stag.detect_stags(color, world.camera.intrinsics(), 50.0, 21)
        assert [d.marker_id for d in found] == [i % 12], f"pose {i}"
        T_true, uv_true = _true_corners(world)
        corner_errors.append(np.abs(found[0].corners_px - uv_true).max())
        rotation_errors.append(pose_error(found[0].T_camera_marker, T_true)[0])
    # Corners in the kit's order: a wrong order would put a corner tens of px off, a half-pixel
    # shift every corner >= 0.5 px off (the median). The planner's steepest views reach ~0.56 px.
    assert max(corner_errors) < 1.0, corner_errors
    assert np.median(corner_errors) < 0.25
    assert np.median(rotation_errors) < 1.0


def test_the_apriltag_corners_come_in_the_kits_order_too():
    from armstrong.calibration.eye_in_hand import detect_marker

    world = EyeInHandWorld(2, marker="apriltag")
    poses = view_poses(
        6, world.rig.T_base_marker, seed=2, T_ee_camera=world.rig.T_ee_camera, plan=world.arm.plan_coords
    )
    for T_base_ee in poses:
        world.arm.send_coords(coords_from_transform(T_base_ee), 50)
        corners = detect_marker(world.camera.render()[0], world.camera.intrinsics(), world.rig.marker)
        assert np.abs(corners - _true_corners(world)[1]).max() < 0.6


def test_a_hidden_half_or_a_missing_id_says_what_to_do():
    world = EyeInHandWorld(0)
    color, _ = world.camera.render()
    intr, spec = world.camera.intrinsics(), world.rig.marker
    assert stag.find_stag(color, intr, spec.size_mm, spec.marker_id).marker_id == spec.marker_id
    with pytest.raises(TagNotVisibleError, match="is the id right"):
        stag.find_stag(color, intr, spec.size_mm, (spec.marker_id + 1) % 12)
    uv = _true_corners(world)[1]
    covered = color.copy()
    covered[:, : int(uv[:, 0].mean())] = 120  # a hand over the left half of the marker
    with pytest.raises(TagNotVisibleError, match="7 cm"):
        stag.find_stag(covered, intr, spec.size_mm, spec.marker_id)


def test_bad_inputs_are_explained():
    with pytest.raises(ImageError, match="ids 0..11"):
        stag.codeword(12, 21)
    with pytest.raises(ImageError, match="not shipped"):
        stag.codeword(0, 13)
    world = EyeInHandWorld(0)
    color, _ = world.camera.render()
    with pytest.raises(ImageError, match="intrinsics are for"):
        stag.detect_stags(color[:240], world.camera.intrinsics(), 50.0)


def test_depth_is_the_table_and_none_inside_the_d405_minimum_range():
    from armstrong.sim.render import DEPTH_UNITS_M

    world = EyeInHandWorld(0)
    _, depth = world.camera.render()
    z_marker_mm = world.camera.true_T_camera_marker()[2, 3]
    centre = depth[200:280, 280:360].astype(float) * DEPTH_UNITS_M * 1000
    assert abs(np.median(centre[centre > 0]) - z_marker_mm) < 40  # the table is tilted in view, not flat
    x, y, _, rx, ry, rz = world.arm.get_coords()
    world.arm.send_coords([x, y, 100.0, rx, ry, rz], 30)  # camera about 45 mm above the table
    _, near = world.camera.render()
    assert np.count_nonzero(near) < 0.01 * near.size


@pytest.mark.parametrize("kind", ["stag", "apriltag"])
def test_through_a_d405_lens_the_corners_are_kept_undistorted_and_the_pose_is_the_pinhole_one(kind):
    # A real D405 reports its colour lens (inverse Brown-Conrady); the eye-in-hand refinement projects
    # pinhole. So the detections must come undistorted (as AprilTag's always did) and the pose from them
    # must not undo the lens a second time. Views tilted so the marker sits off-centre, where the lens
    # moves the corners by a pixel or more.
    from armstrong.calibration.eye_in_hand import detect_marker, measure_marker
    from armstrong.transforms import invert, make_transform, rot_x

    world = EyeInHandWorld(3, marker=kind)
    world.errors = dataclasses.replace(world.errors, lens=True)
    intr = world.camera.intrinsics()
    assert intr.model == "inverse_brown_conrady" and intr.distorted
    X = world.rig.T_ee_camera
    poses = view_poses(4, world.rig.T_base_marker, seed=3, T_ee_camera=X, plan=world.arm.plan_coords)
    lens_moves, errors = [], []
    for T_base_ee in poses:
        tilted = T_base_ee @ X @ make_transform(rot_x(0.3)) @ invert(X)  # the marker ~120 px off the centre
        world.arm.send_coords(coords_from_transform(tilted), 50)
        T_true, uv_true = _true_corners(world)
        color = world.camera.render()[0]
        corners = detect_marker(color, intr, world.rig.marker)
        errors.append(np.abs(corners - uv_true).max())
        lens_moves.append(np.abs(distort_pixels(intr, uv_true) - uv_true).max())
        T_camera_marker, _ = measure_marker(lambda c=color: c, intr, world.rig.marker, frames=1)
        rotation_deg, translation_mm = pose_error(T_camera_marker, T_true)
        assert rotation_deg < 1.5 and translation_mm < 1.5, (rotation_deg, translation_mm)
    assert max(lens_moves) > 1.0, lens_moves  # the lens matters here ...
    assert max(errors) < 0.6, errors  # ... and the corners are where a pinhole camera sees them
