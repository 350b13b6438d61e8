"""Eye-in-hand calibration and tracking on the simulated myCobot: every method, its argument directions, its floor."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from armstrong.calibration import eye_in_hand as eih
from armstrong.calibration.eye_in_hand.model import residuals
from armstrong.errors import TagNotVisibleError
from armstrong.sim.eye_in_hand import EyeInHandWorld, synthetic_samples
from armstrong.transforms import invert, pose_error

#: Synthetic samples' intrinsics are exact: their bounds hold the noise alone.
EXACT = dict.fromkeys(eih.INTRINSICS, 0.0)


def test_every_method_recovers_the_mount_from_exact_data():
    exact = synthetic_samples(8, noise_px=0.0, seed=3)
    for name, T in eih.solve_all(exact).items():
        r_deg, t_mm = pose_error(T, exact.T_ee_camera_true)
        assert r_deg < 1e-3 and t_mm < 1e-2, name


def test_opencv_is_given_eye_in_hands_directions():
    # Handing OpenCV the eye-to-hand directions (base->gripper, camera->target) gives a wrong mount:
    # the wrapper's exactness above is not an accident of symmetric data.
    import cv2

    exact = synthetic_samples(8, noise_px=0.0, seed=3)
    E_inv = [invert(e) for e in exact.T_base_ee]
    C_inv = [invert(c) for c in exact.T_camera_marker]
    R, t = cv2.calibrateHandEye(
        [e[:3, :3] for e in E_inv],
        [e[:3, 3] for e in E_inv],
        [c[:3, :3] for c in C_inv],
        [c[:3, 3] for c in C_inv],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    wrong = np.eye(4)
    wrong[:3, :3], wrong[:3, 3] = R, t.ravel()
    assert pose_error(wrong, exact.T_ee_camera_true)[1] > 20.0


def test_an_opencv_method_without_an_answer_is_nan_not_a_crash():
    import dataclasses

    from armstrong.transforms import make_transform, rot_z

    # A Magician-like session: the flange only turns about the vertical. OpenCV's Park returns NaN here.
    exact = synthetic_samples(6, noise_px=0.0, seed=3)
    E = [
        make_transform(rot_z(a, deg=True) @ exact.T_base_ee[0][:3, :3], exact.T_base_ee[0][:3, 3] + [3 * a, 0, 0])
        for a in (0, 20, 45, 70, 100, 130)
    ]
    C = [invert(e @ exact.T_ee_camera_true) @ exact.T_base_marker_true for e in E]
    flat = dataclasses.replace(exact, T_base_ee=E, T_camera_marker=C)
    for name in [*eih.OPENCV_METHODS, "robot_world_shah", "robot_world_li"]:
        T = eih.solve(flat, name)
        assert T.shape == (4, 4)
        error = eih.method_errors(flat, {name: T})[name]
        assert np.isnan(error["rotation_deg"]) or error["rotation_deg"] >= 0.0
    with pytest.raises(Exception, match="same axis"):
        eih.solve(flat, "least_squares")


def test_the_refinement_reaches_the_cramer_rao_bound_and_beats_the_closed_forms():
    errors = {"refined": [], "least_squares": []}
    bounds = []
    for trial in range(6):
        s = synthetic_samples(15, noise_px=0.5, seed=40 + trial)
        for name in errors:
            errors[name].append(pose_error(eih.solve(s, name), s.T_ee_camera_true))
        bounds.append(list(eih.cramer_rao_bound(s).values()))
    rms = {name: np.sqrt(np.mean(np.square(e), axis=0)) for name, e in errors.items()}
    floor = np.sqrt(np.mean(np.square(bounds), axis=0))
    assert np.all(rms["refined"] < 2.0 * floor), (rms, floor)  # 6 trials: a loose check; the benchmark is tight
    assert np.all(rms["refined"] < rms["least_squares"])


def test_the_bound_falls_with_more_poses_and_rises_with_noise():
    few, many = (synthetic_samples(n, noise_px=0.5, seed=8) for n in (5, 20))
    assert eih.cramer_rao_bound(many)["rotation_deg"] < eih.cramer_rao_bound(few)["rotation_deg"]
    assert eih.cramer_rao_bound(few, 1.0)["translation_mm"] == pytest.approx(
        2 * eih.cramer_rao_bound(few, 0.5)["translation_mm"]
    )


def test_rendered_calibration_meets_the_issues_target():
    # issue #12's target, on the rig without systematic errors (the realistic arm's zero offsets
    # move the flange off its reported pose: docs/simulator.md measures what that costs)
    world = EyeInHandWorld(5, profile="ideal")
    samples = eih.collect_samples(world, 10, frames=3, seed=5)
    T_ee_camera, T_base_marker = eih.refine(samples)
    r_deg, t_mm = pose_error(T_ee_camera, world.rig.T_ee_camera)
    assert r_deg < 0.5 and t_mm < 2.0
    assert pose_error(T_base_marker, world.rig.T_base_marker)[1] < 2.0
    # Many detections per pose: the samples keep each one found (averaged for the pose, all used by the fit);
    # a frame in which the detector misses the marker is left out, not padded.
    assert all(c.shape[1:] == (4, 2) and 2 <= len(c) <= 3 for c in samples.corners_px)
    assert sum(len(c) for c in samples.corners_px) >= 27


def test_measuring_without_the_marker_in_view_explains():
    world = EyeInHandWorld(0)
    x, y, z, rx, ry, rz = world.arm.get_coords()
    world.arm.send_coords([x - 150, y + 150, z, rx, ry, rz], 40)  # looking at bare table
    with pytest.raises(TagNotVisibleError, match="found in 0 of 4 frames"):
        eih.measure_marker(lambda: world.camera.render()[0], world.camera.intrinsics(), world.rig.marker, frames=4)


def _tracking_world(seed=1, path=None):
    from armstrong.jobs.tracking import circle_path
    from armstrong.mycobot import MyCobot

    world = EyeInHandWorld(seed)
    world.set_marker_path(path or circle_path(35.0, 10.0, start_s=world.time_s))
    arm = MyCobot(world.arm, backend="sim", model="320")
    intr, spec = world.camera.intrinsics(), world.rig.marker

    def see():
        return eih.measure_marker(lambda: world.camera.render()[0], intr, spec, frames=1)[0]

    return world, arm, see


def test_the_arm_follows_the_moving_marker():
    from armstrong.jobs.tracking import track

    world, arm, see = _tracking_world()
    log = track(
        arm,
        see,
        world.rig.T_ee_camera,
        duration_s=3.0,
        clock=lambda: world.time_s,
        truth=lambda: (world.T_base_camera(), world.T_base_marker()),
    )
    assert log.summary()["median"] <= 5.0
    assert log.lost == 0 and log.refused == 0
    moved = np.linalg.norm(world.T_base_marker()[:2, 3] - world.rig.T_base_marker[:2, 3])
    assert moved > 20.0  # the marker did move: the small error is the arm following


def test_tracking_is_safe_when_the_marker_runs_out_of_reach_or_a_detection_is_wild():
    from armstrong.jobs.tracking import track

    # The marker slides away at 150 mm/s, out of the arm's reach within a few seconds.
    world, arm, see = _tracking_world(path=lambda t: (150.0 * t, 0.0))
    log = track(arm, see, world.rig.T_ee_camera, duration_s=4.0, clock=lambda: world.time_s, max_step_mm=20.0)
    assert log.refused + log.lost > 0
    assert max(log.step_mm) <= 20.0 + 1e-6
    x, y, z = arm.get_coords()[:3]
    assert np.hypot(x, y) <= 350.0 and z >= 90.0

    world, arm, _ = _tracking_world()
    wild = np.eye(4)
    wild[:3, 3] = [900.0, 0.0, 200.0]  # a false detection 0.9 m away
    log = track(arm, lambda: wild, world.rig.T_ee_camera, duration_s=0.3, clock=lambda: world.time_s, max_step_mm=15.0)
    assert max(log.step_mm) <= 15.0 + 1e-6


def test_the_flange_camera_streams_through_pyrealsense2():
    from armstrong.markers.stag import find_stag
    from armstrong.realsense import get_camera_intrinsics, process_frames
    from armstrong.sim.flange_camera import start_pipeline

    world = EyeInHandWorld(0)
    pipeline, align = start_pipeline(world)
    try:
        color, depth, color_frame, _ = process_frames(pipeline, align)
        fx, fy, ppx, ppy = get_camera_intrinsics(pipeline.get_active_profile())
    finally:
        pipeline.stop()
    assert color.shape == (480, 640, 3) and depth.dtype == np.uint16
    assert (fx, ppx) == pytest.approx((world.camera.intrinsics().fx, world.camera.intrinsics().ppx))
    assert find_stag(color, world.camera.intrinsics(), 50.0, world.rig.marker.marker_id) is not None


def test_demo_json_has_the_contracts_fields():
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "armstrong",
            "demo",
            "--eye-in-hand",
            "--seed",
            "2",
            "--samples",
            "6",
            "--track-seconds",
            "1",
            "--json",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    for key in (
        "backend",
        "seed",
        "samples",
        "T_ee_camera_estimate",
        "T_ee_camera_true",
        "methods",
        "floor",
        "profile",
        "faults",
        "verdict",
        "uncertainty",
        "residuals",
    ):
        assert key in report
    assert len(report["residuals"]["translation_mm"]) == report["samples"]
    assert report["uncertainty"]["translation_mm"] > report["floor"]["translation_mm"]
    # the split noise the bounds use: a pose's mean corner is frame^2 / k + bias^2
    noise = report["corner_noise"]
    assert noise["frames"] == report["frames_per_pose"]
    assert noise["pose_px"] ** 2 == pytest.approx(
        noise["bias_px"] ** 2 + noise["frame_px"] ** 2 / noise["frames"], rel=0.05
    )
    assert set(report["tracking_error_mm"]) == {"median", "max"}
    assert set(report["methods"]) == set(eih.METHODS)
    assert np.array(report["T_ee_camera_estimate"]).shape == (4, 4)


def test_demo_refuses_the_workshop_rigs_options_it_would_ignore():
    # --fault focal=+3% used to run the ideal rig and report profile "ideal", faults {}, without a word.
    done = subprocess.run(
        [sys.executable, "-m", "armstrong", "demo", "--eye-in-hand", "--fault", "focal=+3%", "--json", "--quiet"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert "--fault applies to the workshop rig only" in done.stderr


def test_demo_says_the_environment_s_faults_do_not_reach_the_eye_in_hand_rig():
    done = subprocess.run(
        [sys.executable, "-m", "armstrong", "demo", "--eye-in-hand", "--json", "--quiet", "--track-seconds", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "ARMSTRONG_SIM_FAULTS": "focal=+3%"},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ARMSTRONG_SIM_FAULTS is ignored" in done.stderr
    report = json.loads(done.stdout)
    assert report["faults"]["focal"] != 0.03  # the profile's focal error, not the fault's


# -- pose sets that cannot be degenerate (issue #20, item 5) --------------------------------


@pytest.mark.parametrize("model", ["320", "280"])
def test_views_planned_for_200_seeds_on_each_arm_are_never_degenerate(model):
    # The myCobot's coordinate box and flange height (no IK: 400 plans with IK would take minutes; the
    # IK case is the next test). Every set must pass AX = XB's own check with room to spare.
    from armstrong.calibration.eye_in_hand import MIN_SECOND_AXIS_DEG, motion_spread, view_poses
    from armstrong.exercises import load
    from armstrong.methods import axxb
    from armstrong.robots.mycobot import MIN_FLANGE_Z_MM, check_coords
    from armstrong.sim.eye_in_hand import make_eye_in_hand_rig

    three_pose = load("solutions").solve_three_pose_eye_in_hand  # the closed form is the exercise's reference

    def plan(coords):
        return check_coords(coords, model, min_z_mm=MIN_FLANGE_Z_MM)

    for seed in range(200):
        rig = make_eye_in_hand_rig(seed, model=model)
        poses = view_poses(8, rig.T_base_marker, seed=seed, plan=plan)
        turn, second = motion_spread(poses)
        assert second >= MIN_SECOND_AXIS_DEG, (seed, turn, second)
        C = [invert(E @ rig.T_ee_camera) @ rig.T_base_marker for E in poses]
        assert max(pose_error(axxb.eye_in_hand(poses, C)[0], rig.T_ee_camera)) < 1e-6, seed
        # the first three too: the three-pose closed form (and a session cut short) uses them
        assert motion_spread(poses[:3])[1] >= MIN_SECOND_AXIS_DEG, seed
        assert max(pose_error(three_pose(poses[:3], C[:3]), rig.T_ee_camera)) < 1e-6, seed


@pytest.mark.parametrize("model", ["320", "280"])
def test_views_the_arm_can_reach_are_not_degenerate(model):
    from armstrong.calibration.eye_in_hand import MIN_SECOND_AXIS_DEG, motion_spread, view_poses
    from armstrong.sim.eye_in_hand import make_eye_in_hand_rig
    from armstrong.sim.mycobot_arm import SimMyCobot

    for seed in range(3):
        rig = make_eye_in_hand_rig(seed, model=model)
        poses = view_poses(8, rig.T_base_marker, seed=seed, plan=SimMyCobot(model).plan_coords)
        assert motion_spread(poses)[1] >= MIN_SECOND_AXIS_DEG


def test_a_degenerate_view_set_names_the_condition_and_the_arm_in_use():
    from armstrong.calibration.eye_in_hand import view_poses
    from armstrong.errors import ArmstrongError
    from armstrong.sim.eye_in_hand import make_eye_in_hand_rig

    rig = make_eye_in_hand_rig(0, model="280")
    # Views all but straight above the marker: they differ only by the roll about the optical axis.
    with pytest.raises(
        ArmstrongError, match="the myCobot 280 can reach all turn the camera about nearly one axis"
    ) as e:
        view_poses(6, rig.T_base_marker, max_tilt_deg=3.2, arm_name="the myCobot 280")
    assert "Magician" not in str(e.value) and "max_tilt_deg" in str(e.value)


def test_axxb_advice_follows_the_arm():
    from armstrong.errors import ArmstrongError
    from armstrong.methods import axxb
    from armstrong.transforms import make_transform, rot_z

    exact = synthetic_samples(6, noise_px=0.0, seed=3)
    E = [make_transform(rot_z(a, deg=True) @ exact.T_base_ee[0][:3, :3], [3 * a, 0, 300]) for a in (0, 30, 60, 90)]
    C = [invert(e @ exact.T_ee_camera_true) @ exact.T_base_marker_true for e in E]
    with pytest.raises(ArmstrongError, match="same axis") as e:
        axxb.eye_in_hand(E, C)
    assert "Magician" not in str(e.value) and "two different directions" in str(e.value)


# -- the noise a detector gives, and bounds that hold (issue #20, items 4 and 6) -------------


def test_the_cramer_rao_bound_does_not_divide_the_per_pose_bias_by_the_frames():
    # The old bound divided every corner's variance by the frames per pose; a bias the frames share
    # does not average out: 5 or 50 frames leave nearly the same bound.
    five = synthetic_samples(10, noise_px=0.1, bias_px=0.12, detections_per_pose=5, seed=4)
    fifty = synthetic_samples(10, noise_px=0.1, bias_px=0.12, detections_per_pose=50, seed=4)
    b5, b50 = eih.cramer_rao_bound(five)["translation_mm"], eih.cramer_rao_bound(fifty)["translation_mm"]
    assert b50 > 0.9 * b5
    one = synthetic_samples(10, noise_px=float(np.hypot(0.1 / np.sqrt(5), 0.12)), seed=4)
    assert eih.cramer_rao_bound(one)["translation_mm"] == pytest.approx(b5, rel=1e-6)


def test_the_noise_split_recovers_frame_noise_and_bias():
    s = synthetic_samples(15, noise_px=0.1, bias_px=0.2, detections_per_pose=6, seed=11)
    X, M = eih.refine(s)
    noise = eih.corner_noise(s, X, M)
    assert np.allclose(noise.frame_px, 0.1, atol=0.02) and np.allclose(noise.bias_px, 0.2, atol=0.05)
    assert noise.frames == pytest.approx(6)
    # corner_noise_px is one detection's noise as cramer_rao_bound divides it over the frames: the two
    # together give the least-squares covariance at the split noise (notebook 09 uses them so) of the
    # 12 unknowns; bounds() also frees the marker's apparent scale, which only adds (about 1.5x here)
    import dataclasses

    at_fit = dataclasses.replace(s, noise_px=eih.corner_noise_px(s, X, M), bias_px=0.0)
    rms = eih.bounds(s, X, M)["noise_rms"]["translation_mm"]
    assert rms / 2.0 < eih.cramer_rao_bound(at_fit)["translation_mm"] < rms


def test_the_95_percent_bounds_hold_on_most_seeds_with_a_per_pose_bias():
    inside, old_inside = 0, 0
    for seed in range(12):
        s = synthetic_samples(10, noise_px=0.1, bias_px=0.12, detections_per_pose=5, seed=600 + seed)
        X, M = eih.refine(s)
        bound = eih.bounds(s, X, M, tolerances=EXACT)["uncertainty"]  # synthetic: the intrinsics are exact
        r_deg, t_mm = pose_error(X, s.T_ee_camera_true)
        inside += r_deg <= bound["rotation_deg"] and t_mm <= bound["translation_mm"]
        # the old bound: every detection's residual spread, divided by the 5 frames; 95 % as 1.61 x RMS
        all_r = residuals(np.zeros(12), X, M, s, np.array(s.corners_px))
        sigma = np.sqrt(np.sum(all_r**2) / (all_r.size - 12))
        old_inside += t_mm <= 1.61 * eih.cramer_rao_bound(s, sigma, 0.0)["translation_mm"]
    assert 10 <= inside <= 12, inside
    assert old_inside < inside


# -- the realistic eye-in-hand profile (issue #20, item 8) -----------------------------------


def test_the_eye_in_hand_rig_takes_the_same_profile_setting(monkeypatch):
    from armstrong.sim.faults import FAULTS, MYCOBOT_JOINT_SIGMA_DEG

    monkeypatch.setenv("ARMSTRONG_SIM_PROFILE", "ideal")
    ideal = EyeInHandWorld(4)
    truth = ideal.truth()
    assert truth["profile"] == "ideal" and not any(truth["faults"]["joint_offsets"])
    assert truth["intrinsics_true"] == ideal.camera.intrinsics()
    monkeypatch.delenv("ARMSTRONG_SIM_PROFILE")
    real = EyeInHandWorld(4)  # the default, as the workshop rig's
    truth = real.truth()
    assert truth["profile"] == "realistic"
    assert truth["faults"]["joint_sigma"] == MYCOBOT_JOINT_SIGMA_DEG
    assert 0 < abs(truth["faults"]["focal"]) <= FAULTS["focal"].realistic
    assert truth["intrinsics_true"].fx != real.camera.intrinsics().fx
    # the mount and the marker are the seed's, whatever the profile
    np.testing.assert_array_equal(truth["T_ee_camera"], ideal.rig.T_ee_camera)


def test_the_flange_camera_draws_with_its_true_focal_length_and_reports_the_factory_one():
    # A lens 3 % longer than reported draws the marker 3 % larger: a pose from the reported
    # intrinsics puts it 3 % nearer than it is (z = f * size / pixels).
    from dataclasses import replace

    from armstrong.markers.pose import pose_from_corners

    found = {}
    for focal in (0.0, 0.03):
        world = EyeInHandWorld(5, profile="ideal")
        world.errors = replace(world.errors, focal=focal)
        intr, spec = world.camera.intrinsics(), world.rig.marker
        corners = np.mean([eih.detect_marker(world.camera.render()[0], intr, spec) for _ in range(3)], axis=0)
        found[focal] = pose_from_corners(corners, spec.size_mm, intr)[2, 3], world.camera.true_T_camera_marker()[2, 3]
    (z0, true0), (z3, true3) = found[0.0], found[0.03]
    assert z0 == pytest.approx(true0, rel=0.004)
    assert z3 == pytest.approx(true3 / 1.03, rel=0.004)


def test_the_bounds_hold_when_the_flange_stops_off_its_reported_pose():
    # A flange 0.2 mm / 0.05 deg (1 sigma per axis) off the pose it reports moves a view's four corners
    # together. The bounds that took every residual for corner noise held on 4 of 10 such sessions;
    # the arm's pose error is now fitted beside the corners' bias (10 of 10 when measured).
    import dataclasses

    from armstrong.transforms import make_transform, rotation_from_axis_angle

    inside, arm = 0, []
    for seed in range(5):
        s = synthetic_samples(10, noise_px=0.1, bias_px=0.05, detections_per_pose=3, seed=620 + seed)
        rng = np.random.default_rng(seed)
        off = [
            make_transform(rotation_from_axis_angle(rng.normal(0, np.deg2rad(0.05), 3)), rng.normal(0, 0.2, 3))
            for _ in s.T_base_ee
        ]
        s = dataclasses.replace(s, T_base_ee=[E @ o for E, o in zip(s.T_base_ee, off, strict=True)])
        X, M = eih.refine(s, s.T_ee_camera_true)
        b = eih.bounds(s, X, M, tolerances=EXACT)
        r_deg, t_mm = pose_error(X, s.T_ee_camera_true)
        inside += r_deg <= b["uncertainty"]["rotation_deg"] and t_mm <= b["uncertainty"]["translation_mm"]
        arm.append(b["arm"]["rotation_deg"] > 0.01 or b["arm"]["translation_mm"] > 0.05)
    assert inside >= 4, inside
    assert sum(arm) >= 4, arm  # the residuals show the arm's error


def test_the_bounds_hold_the_intrinsics_tolerance_a_principal_point_off_turns_the_camera():
    # 3 px of principal point at fx 386 turn the camera by 0.45 deg, which no set of views tells from a
    # turn of the mount: with the lab's tolerances the rotation bound holds it, with exact intrinsics not.
    import dataclasses

    s = synthetic_samples(12, noise_px=0.1, bias_px=0.05, detections_per_pose=3, seed=9)
    shifted = dataclasses.replace(s.intrinsics, ppx=s.intrinsics.ppx - 3.0)  # the true one is 3 px right
    s = dataclasses.replace(s, intrinsics=shifted)
    X, M = eih.refine(s)
    r_deg, _ = pose_error(X, s.T_ee_camera_true)
    assert r_deg > 0.3, r_deg
    lab, exact = eih.bounds(s, X, M), eih.bounds(s, X, M, tolerances=EXACT)
    assert exact["uncertainty"]["rotation_deg"] < r_deg <= lab["uncertainty"]["rotation_deg"]
    assert lab["noise_rms"] == pytest.approx(exact["noise_rms"])  # the noise is the same; the tolerances add


def test_the_refinement_holds_a_detector_offset_every_pose_shares():
    # A detector's corners may all sit out along their diagonals by a fixed number of pixels (the
    # marker looks larger, the views closer). The refinement's 13th unknown, the marker's apparent
    # scale, holds most of such an offset too (the views' sizes differ by under 2x), and its bounds
    # hold the rest.
    import dataclasses

    from armstrong.calibration.noise import corner_directions

    inside, errors, noise_only = 0, [], []
    for seed in range(4):
        s = synthetic_samples(12, noise_px=0.05, bias_px=0.05, detections_per_pose=3, seed=640 + seed)
        out = [c + 0.1 * corner_directions(c.mean(axis=0)) for c in s.corners_px]  # 0.1 px outwards
        X, M = eih.refine(dataclasses.replace(s, corners_px=out), s.T_ee_camera_true)
        b = eih.bounds(dataclasses.replace(s, corners_px=out), X, M, tolerances=EXACT)
        r_deg, t_mm = pose_error(X, s.T_ee_camera_true)
        inside += r_deg <= b["uncertainty"]["rotation_deg"] and t_mm <= b["uncertainty"]["translation_mm"]
        errors.append(t_mm)
        noise_only.append(pose_error(eih.refine(s, s.T_ee_camera_true)[0], s.T_ee_camera_true)[1])
    assert inside >= 3, inside
    # the offset does not move the estimate beyond what the same data without it give
    assert np.sqrt(np.mean(np.square(errors))) < 1.5 * np.sqrt(np.mean(np.square(noise_only))), (errors, noise_only)


def test_the_bounds_hold_for_a_marker_printed_larger_than_stated():
    # Rendered STag corners sit out along their diagonals by more pixels the nearer the view (0.025 px
    # at 48-60 px from the marker's centre, 0.085 px at 90-112 px, on rendered ideal seeds 700-739):
    # the marker looks larger by a share, as one printed 0.2 % large does (inside the lab's 0.3 %,
    # eih.SCALE_PRIOR). The 13th unknown was a constant offset in pixels: this marker's bounds then
    # held on 10 of 12 seeds, its translation RMS error 1.3x what they predicted. It is the marker's
    # apparent scale now.
    import dataclasses

    inside, errors, predicted = 0, [], []
    for seed in range(640, 652):
        s = synthetic_samples(12, noise_px=0.02, bias_px=0.09, detections_per_pose=5, seed=seed, marker_size_mm=50.1)
        s = dataclasses.replace(s, marker_size_mm=50.0)  # what its file says
        X, M = eih.refine(s)
        b = eih.bounds(s, X, M, tolerances=EXACT)
        r_deg, t_mm = pose_error(X, s.T_ee_camera_true)
        inside += r_deg <= b["uncertainty"]["rotation_deg"] and t_mm <= b["uncertainty"]["translation_mm"]
        errors.append(t_mm)
        predicted.append(b["rms"]["translation_mm"])
    ratio = np.sqrt(np.mean(np.square(errors)) / np.mean(np.square(predicted)))
    assert inside >= 11 and ratio < 1.2, (inside, ratio)
