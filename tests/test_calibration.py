"""Calibration: accuracy, averages, outliers, verdicts, refinement, sample and calibration files, resume."""

import json

import numpy as np
import pytest

from armstrong import calibration
from armstrong.arm import Pose
from armstrong.calibration import (
    CalibrationResult,
    Sample,
    calibrate,
    calibrate_file,
    collect_samples,
    flag_outliers,
    load_calibration,
    naive_average_failure_case,
    read_calibration,
    read_samples,
    save_calibration,
    tag_corners_mm,
)
from armstrong.camera import D405_INTRINSICS, project_points
from armstrong.errors import CalibrationFileError, TagNotVisibleError
from armstrong.exercises import load
from armstrong.sim.rig import make_rig
from armstrong.transforms import (
    invert,
    make_transform,
    mean_transform,
    pose_error,
    rot_x,
    rot_z,
    transform_points,
)

INTR = D405_INTRINSICS[(1280, 720)]
EX = load("solutions")


@pytest.fixture(autouse=True)
def _the_lab_s_mount_on_every_rig(tmp_path_factory, monkeypatch):
    """These tests calibrate many seeds' rigs with one reference (the slides' mount): a rig file saying "lab"."""
    rig = tmp_path_factory.getbasetemp() / "lab-rig.json"
    rig.write_text('{"format": 1, "mount": "slides", "simulated_mounts": "lab"}')
    monkeypatch.setenv("ARMSTRONG_RIG_FILE", str(rig))


def synthetic_samples(
    seed,
    n,
    *,
    pixel_noise=0.3,
    arm_sigma_mm=0.0,
    shift_index=None,
    shift_mm=(0.0, 0.0, 0.0),
    errors=None,
    k1=0.0,
    focal=0.0,
    depth_bias=None,
):
    """Samples of a rig with perfectly known truth: projected corners + noise, pose by IPPE (as the detector).

    ``arm_sigma_mm``: the arm stops off its reported position by this much per axis;
    ``shift_index``: that sample's photo is taken ``shift_mm`` further off (a stale frame);
    ``errors``: the rig's true mount and tag size (``SimErrors``; default the drawing's);
    ``k1``: a radial distortion the corners keep (``x (1 + k1 r^2)`` on normalised coordinates);
    ``focal``: the true focal length is the reported one times ``1 + focal``;
    ``depth_bias``: if given, each sample gets the depth image's distance to the tag, this fraction
    too far, with 1 mm of noise (else none).
    """
    import cv2

    rig = make_rig(seed, errors)
    rng = np.random.default_rng([seed, 99])
    T_camera_base = invert(rig.T_base_camera)
    corners = tag_corners_mm(rig.tag_size_mm)
    samples = []
    while len(samples) < n:
        radius, azimuth = rng.uniform(170, 290), np.deg2rad(rng.uniform(-45, 45))
        x, y, z, r = radius * np.cos(azimuth), radius * np.sin(azimuth), rng.uniform(-10, 80), rng.uniform(-70, 70)
        actual = np.array([x, y, z]) + (rng.normal(0.0, arm_sigma_mm, 3) if arm_sigma_mm else 0.0)
        if len(samples) == shift_index:
            actual = actual + shift_mm
        T_camera_tag = T_camera_base @ make_transform(rot_z(r, deg=True), actual) @ rig.T_ee_tag
        p = transform_points(T_camera_tag, corners)
        xy = p[:, :2] / p[:, 2:3]
        xy = xy * (1.0 + k1 * np.sum(xy**2, axis=1, keepdims=True))
        px = np.column_stack([INTR.fx * (1 + focal) * xy[:, 0] + INTR.ppx, INTR.fy * (1 + focal) * xy[:, 1] + INTR.ppy])
        if np.any(np.isnan(px)) or px.min() < 40 or px[:, 0].max() > 1240 or px[:, 1].max() > 680:
            continue
        px = px + rng.normal(0.0, pixel_noise, px.shape)
        _, rvec, tvec = cv2.solvePnP(corners, px, INTR.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        samples.append(
            Sample(
                index=len(samples),
                commanded=(x, y, z, r),
                pose=Pose.from_xyzr(x, y, z, r),
                pose_R=cv2.Rodrigues(rvec)[0],
                pose_t_m=tvec.ravel() / 1000.0,
                corners_px=px,
                center_px=px.mean(axis=0),
                tag_depth_mm=np.nan if depth_bias is None else p[:, 2].mean() * (1 + depth_bias) + rng.normal(0, 1.0),
            )
        )
    return rig, samples


def test_refinement_is_accurate_and_beats_the_per_sample_average():
    refined, averaged = [], []
    for seed in (11, 12, 13, 14):
        rig, samples = synthetic_samples(seed, 15)
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        assert result.method == "refined"
        refined.append(pose_error(result.estimates["refined"], rig.T_base_camera))
        averaged.append(pose_error(result.estimates["rotation_mean"], rig.T_base_camera))
        assert result.reprojection_px["refined"] <= result.reprojection_px["rotation_mean"]
        assert result.reprojection_px["refined"] < 0.6  # 0.3 px of noise per corner coordinate
    refined, averaged = np.array(refined), np.array(averaged)
    assert np.all(refined[:, 0] < 0.15) and np.all(refined[:, 1] < 1.0), refined
    assert refined[:, 0].mean() < averaged[:, 0].mean() and refined[:, 1].mean() < averaged[:, 1].mean()


def test_per_sample_transforms_follow_the_chain_through_the_exercises():
    rig, samples = synthetic_samples(21, 3, pixel_noise=0.0)
    Ts = calibration.per_sample_transforms(samples, EX)
    for T, sample in zip(Ts, samples, strict=True):
        T_base_ee = EX.get_robot_base_to_ee(sample.pose)
        T_camera_tag = make_transform(sample.pose_R, sample.pose_t_m * 1000)
        assert np.allclose(T, T_base_ee @ rig.T_ee_tag @ invert(T_camera_tag))
        assert pose_error(T, rig.T_base_camera)[1] < 1.0  # noise-free corners: nearly the truth


def test_naive_average_fails_near_180_degrees_and_the_rotation_mean_does_not():
    Ts, T_true = naive_average_failure_case(n=12, spread_deg=2.0, seed=4)
    naive_error = pose_error(EX.average_transforms(list(Ts)), T_true)[0]
    mean_error = pose_error(mean_transform(Ts), T_true)[0]
    assert naive_error > 90
    assert mean_error < 2
    # Away from +-180 degrees the two agree: the failure is the wrap, not the noise.
    shift = make_transform(rot_x(-150, deg=True))
    Ts_safe = np.array([shift @ T for T in Ts])
    assert pose_error(EX.average_transforms(list(Ts_safe)), mean_transform(Ts_safe))[0] < 0.2


def test_an_outlier_is_flagged_and_dropping_it_improves_the_estimate():
    rig, samples = synthetic_samples(31, 12)
    bad = samples[5]
    samples[5] = Sample(**{**bad.__dict__, "pose_R": bad.pose_R @ rot_x(8, deg=True)})  # a wrong pose
    kept = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, refine_estimate=False, ex=EX)
    assert kept.outliers.tolist() == [i == 5 for i in range(12)]
    assert any("sample 5" in problem and "outlier" in problem for problem in kept.verdict)
    dropped = calibrate(
        samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, drop_outliers=True, refine_estimate=False, ex=EX
    )
    assert dropped.samples_used == 11 and not dropped.used[5]
    assert (
        pose_error(dropped.T_base_camera, rig.T_base_camera)[0] < pose_error(kept.T_base_camera, rig.T_base_camera)[0]
    )


def test_flag_outliers_ignores_ordinary_spread_and_catches_a_gross_error():
    false_alarms = caught = 0
    for seed in range(200):
        residual = np.linalg.norm(np.random.default_rng(seed).normal(0, 1, (15, 3)), axis=1)  # 3D error norms
        false_alarms += flag_outliers(residual).any()
        residual[7] = 10.0
        caught += flag_outliers(residual)[7]
    assert false_alarms <= 10 and caught == 200


def test_verdict_names_too_few_samples_too_little_variation_and_large_residuals():
    rig, samples = synthetic_samples(41, 4)
    same_r = [Sample(**{**s.__dict__, "pose": Pose.from_xyzr(*s.pose.position[:3], 10.0)}) for s in samples]
    verdict = calibrate(same_r, ex=EX).verdict
    assert any(v.startswith("too few samples: 4") for v in verdict)
    assert any(v.startswith("too little variation in r") for v in verdict)
    rig, samples = synthetic_samples(42, 10)
    good = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
    assert good.verdict == [], good.verdict
    noisy = [Sample(**{**s.__dict__, "pose_R": s.pose_R @ rot_x(5.0 * (-1) ** s.index, deg=True)}) for s in samples]
    assert any(v.startswith("residuals too large") for v in calibrate(noisy, ex=EX).verdict)


def test_save_and_load_round_trip(tmp_path):
    rig, samples = synthetic_samples(51, 8)
    result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
    path = save_calibration(tmp_path / "sub" / "calibration.json", result, facts={"backend": "sim", "seed": 51})
    assert np.allclose(load_calibration(path), result.T_base_camera)
    record = read_calibration(path)
    assert record["method"] == "refined" and record["samples_used"] == 8 and record["seed"] == 51
    assert len(record["residuals"]) == 8 and set(record["estimates"]) == {"naive", "rotation_mean", "refined"}
    assert [p.name for p in path.parent.iterdir()] == ["calibration.json"]  # no temp file left behind


def test_a_failed_save_leaves_the_old_file_intact(tmp_path, monkeypatch):
    path = save_calibration(tmp_path / "calibration.json", make_transform(t=[1, 2, 3]))

    def broken_dump(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(calibration.files.json, "dump", broken_dump)
    with pytest.raises(OSError):
        save_calibration(path, make_transform(t=[9, 9, 9]))
    assert np.allclose(load_calibration(path)[:3, 3], [1, 2, 3])
    assert [p.name for p in tmp_path.iterdir()] == ["calibration.json"]


GOOD = {"format": "armstrong-calibration", "version": 1, "units": "mm", "T_base_camera": np.eye(4).tolist()}


@pytest.mark.parametrize(
    "content, message",
    [
        (None, "no calibration file"),
        ('{"format": "armstrong-calibration", "T_base_camera": [[1, 0', "not valid JSON (line 1"),
        ("[1, 2, 3]", "expected a JSON object"),
        (json.dumps({**GOOD, "format": "something-else"}), "is not an ArmStrong calibration"),
        (json.dumps({k: v for k, v in GOOD.items() if k != "T_base_camera"}), "has no T_base_camera"),
        (json.dumps({**GOOD, "T_base_camera": np.eye(3).tolist()}), "expected a 4x4 homogeneous matrix"),
        (json.dumps({**GOOD, "T_base_camera": np.diag([1.0, 1, -1, 1]).tolist()}), "reflection"),
        (json.dumps({**GOOD, "T_base_camera": [[float("nan")] * 4] * 4}), "NaN"),
        (json.dumps({**GOOD, "units": "m"}), "units 'm'"),
        (b"\x89PNG\r\n\x1a\n\x00\xff", "not a text file"),
    ],
)
def test_a_bad_calibration_file_says_what_is_wrong(tmp_path, content, message):
    path = tmp_path / "calibration.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(CalibrationFileError, match=message.replace("(", r"\(")):
        load_calibration(path)


def test_sample_file_round_trip_and_damage(tmp_path):
    rig, samples = synthetic_samples(61, 3)
    path = tmp_path / "samples.jsonl"
    header = {"kind": "header", "format": "armstrong-samples", "version": 1, "tag_size_mm": rig.tag_size_mm}
    header["intrinsics"] = calibration.intrinsics_to_dict(INTR)
    lines = [json.dumps(header)] + [json.dumps(s.to_json()) for s in samples]
    path.write_text("\n".join(lines) + "\n" + lines[1][:40])  # a last line cut short by a crash
    log = read_samples(path)
    assert [s.index for s in log.samples] == [0, 1, 2]
    assert np.allclose(log.samples[2].corners_px, samples[2].corners_px)
    assert log.samples[1].pose.position == samples[1].pose.position
    assert np.allclose(
        calibrate_file(path, ex=EX).T_base_camera,
        calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX).T_base_camera,
    )
    path.write_text("\n".join([lines[0], lines[1][:40], lines[2]]) + "\n")  # damage in the middle
    with pytest.raises(CalibrationFileError, match="line 2 is not valid JSON"):
        read_samples(path)
    path.write_text("\n".join(lines[1:]) + "\n")
    with pytest.raises(CalibrationFileError, match="not an ArmStrong sample file"):
        read_samples(path)


def test_calibrate_with_no_samples_says_so():
    with pytest.raises(calibration.ArmstrongError, match="no samples"):
        calibrate([], ex=EX)


def test_calibration_result_type():
    rig, samples = synthetic_samples(71, 8)
    assert isinstance(calibrate(samples, ex=EX), CalibrationResult)
    assert calibrate(samples, ex=EX).method == "rotation_mean"  # no intrinsics: no refinement


# --------------------------------------------------------------------------- on the simulator


def start_rig(seed):
    """A fresh simulated rig: world, arm, pipeline, align, colour intrinsics."""
    from armstrong import sim
    from armstrong.dobot import connect
    from armstrong.realsense import get_intrinsics, initialize_pipeline

    world = sim.reset(seed)
    dobot = connect(backend="sim", seed=seed)
    pipeline, profile, align = initialize_pipeline(backend="sim")
    return world, dobot, pipeline, align, get_intrinsics(profile)


@pytest.fixture
def sim_rig():
    rig = start_rig(5)
    yield rig
    rig[1].close()


class CountingArm:
    """Wraps an arm: counts moves and raises KeyboardInterrupt (a Ctrl-C) at a chosen move."""

    def __init__(self, arm, interrupt_at=None):
        self.arm, self.interrupt_at, self.moves = arm, interrupt_at, []

    def move_to(self, x, y, z, r, wait=True):
        if self.interrupt_at is not None and len(self.moves) == self.interrupt_at:
            raise KeyboardInterrupt
        self.moves.append((x, y, z, r))
        return self.arm.move_to(x, y, z, r, wait=wait)

    def get_pose(self):
        return self.arm.get_pose()

    def __getattr__(self, name):  # backend, info(): the facts the sample file records
        return getattr(self.arm, name)


@pytest.mark.parametrize("seed", [5, 23, 1234])
def test_collection_on_the_simulator_calibrates_accurately(seed, tmp_path):
    world, dobot, pipeline, align, intr = start_rig(seed)
    poses = calibration.plan_poses(10, seed=seed, visible=calibration.sim_visibility(world))
    tag_size = world.rig.tag_size_mm
    log = collect_samples(
        dobot, pipeline, align, tmp_path / "s.jsonl", poses, intrinsics=intr, tag_size_mm=tag_size, seed=seed
    )
    dobot.close()
    assert len(log.samples) >= 9
    result = calibrate(log.samples, intrinsics=intr, tag_size_mm=tag_size, facts=log.facts)
    rotation_deg, translation_mm = pose_error(result.T_base_camera, world.rig.T_base_camera)
    assert rotation_deg < 0.5 and translation_mm < 3.0, (rotation_deg, translation_mm)
    # The file alone re-solves to the same answer (offline).
    assert np.allclose(calibrate_file(tmp_path / "s.jsonl").T_base_camera, result.T_base_camera)


def test_an_interrupted_collection_keeps_its_samples_and_resumes(sim_rig, tmp_path):
    world, dobot, pipeline, align, intr = sim_rig
    poses = calibration.plan_poses(6, seed=5, visible=calibration.sim_visibility(world))
    path = tmp_path / "samples.jsonl"
    kwargs = dict(intrinsics=intr, tag_size_mm=world.rig.tag_size_mm, seed=5, progress=False)
    first = CountingArm(dobot, interrupt_at=3)
    with pytest.raises(KeyboardInterrupt):
        collect_samples(first, pipeline, align, path, poses, **kwargs)
    saved = read_samples(path)
    assert len(saved.done) == 3 and saved.done == {0, 1, 2}
    with pytest.raises(CalibrationFileError, match="resume"):
        collect_samples(dobot, pipeline, align, path, poses, **kwargs)  # never overwrites
    with open(path, "a") as handle:
        handle.write('{"kind": "sample", "index": 3, "po')  # a line the crash cut short
    second = CountingArm(dobot)
    log = collect_samples(second, pipeline, align, path, poses, resume=True, **kwargs)
    assert [tuple(np.round(m, 1)) for m in second.moves] == [tuple(p) for p in poses[3:]]  # only the rest
    assert log.done == set(range(6)) and len(read_samples(path).done) == 6  # the cut line is gone
    with pytest.raises(CalibrationFileError, match="seed=5"):
        collect_samples(dobot, pipeline, align, path, poses, resume=True, **{**kwargs, "seed": 6})


def test_a_pose_without_the_tag_is_skipped_and_recorded(sim_rig, tmp_path, monkeypatch):
    world, dobot, pipeline, align, intr = sim_rig
    poses = calibration.plan_poses(3, seed=5, visible=calibration.sim_visibility(world))
    import armstrong.markers.apriltag

    real_find_tag = armstrong.markers.apriltag.find_tag
    calls = []

    def find_tag_missing_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise TagNotVisibleError("tag 0 not visible")
        return real_find_tag(*args, **kwargs)

    monkeypatch.setattr(armstrong.markers.apriltag, "find_tag", find_tag_missing_second)
    log = collect_samples(
        dobot,
        pipeline,
        align,
        tmp_path / "s.jsonl",
        poses,
        intrinsics=intr,
        tag_size_mm=world.rig.tag_size_mm,
        seed=5,
        progress=False,
    )
    assert [s.index for s in log.samples] == [0, 2]
    assert "no tag 0 in the image" in read_samples(tmp_path / "s.jsonl").skipped[1]


# --------------------------------------------------------------------------- realism: weights, floor, verdict codes


def shifted_arm_samples(seed, n, *, shift_index=None, shift_mm=(5.0, 0.0, 0.0)):
    """Synthetic samples whose arm has the Magician's stop error; one sample's photo taken ``shift_mm`` away."""
    arm_sigma = calibration.refinement.ARM_SIGMA_MM
    return synthetic_samples(
        seed, n, pixel_noise=0.2, arm_sigma_mm=arm_sigma, shift_index=shift_index, shift_mm=shift_mm
    )


def test_the_weighted_refinement_reaches_the_cramer_rao_floor():
    errors, floors, sigmas = [], [], []
    for seed in range(20, 32):
        rig, samples = shifted_arm_samples(seed, 15)
        fit = calibration.refine_with_uncertainty(
            samples, mean_transform(calibration.per_sample_transforms(samples, EX)), INTR, rig.tag_size_mm, EX
        )
        errors.append(pose_error(fit.T_weighted, rig.T_base_camera))  # the fit the floor is of
        floors.append((fit.floor["rotation_deg"], fit.floor["translation_mm"]))
        sigmas.append(fit.corner_sigma_px)
    rms_error = np.sqrt(np.mean(np.square(errors), axis=0))
    rms_floor = np.sqrt(np.mean(np.square(floors), axis=0))
    assert np.all(rms_error <= 1.3 * rms_floor), (rms_error, rms_floor)
    assert 0.15 < np.median(sigmas) < 0.25  # the corner noise put in: 0.2 px


def test_one_sample_5_mm_off_among_15_is_flagged_as_an_outlier():
    for seed in (40, 41, 42):
        rig, samples = shifted_arm_samples(seed, 15, shift_index=6)
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        assert result.outliers.tolist() == [i == 6 for i in range(15)], result.outliers
        codes = [(v.code, v) for v in result.verdict]
        assert any(code == "outlier" and "sample 6" in text for code, text in codes), codes
        # the refinement leaves it out: its error stays at the noise level
        assert pose_error(result.estimates["refined"], rig.T_base_camera)[1] < 1.0


def test_clean_synthetic_data_give_no_verdict_and_bounds_that_hold():
    inside = 0
    for seed in range(50, 60):
        rig, samples = shifted_arm_samples(seed, 15)
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        assert result.verdict == [], [v.as_dict() for v in result.verdict]
        rotation, translation = pose_error(result.T_base_camera, rig.T_base_camera)
        inside += rotation <= result.uncertainty["rotation_deg"] and translation <= result.uncertainty["translation_mm"]
    assert inside >= 9


def test_a_mount_error_the_data_show_widens_the_bound_and_is_freed_in_the_reported_estimate():
    from armstrong.sim.faults import SimErrors

    # 3 mm is 13x the mount's tolerance: bounded by the tolerance, this bias would fall outside
    for seed in (50, 51, 52):
        _, clean = shifted_arm_samples(seed, 15)
        rig, samples = synthetic_samples(seed, 15, pixel_noise=0.2, arm_sigma_mm=0.055, errors=SimErrors(mount_x=3.0))
        clean_bound = calibrate(clean, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX).uncertainty
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        assert "mount" in {v.code for v in result.verdict}
        rotation, translation = pose_error(result.estimates["weighted"], rig.T_base_camera)
        assert translation > clean_bound["translation_mm"]  # the fault matters ...
        assert rotation <= result.refinement.uncertainty["rotation_deg"]  # ... and the bound follows it
        assert translation <= result.refinement.uncertainty["translation_mm"]
        # the refined estimate frees the mount: nearer the truth, and inside its own bounds
        assert result.method == "refined" and result.T_base_camera is result.estimates["refined"]
        rotation_d, translation_d = pose_error(result.T_base_camera, rig.T_base_camera)
        assert translation_d < translation / 2
        assert rotation_d <= result.uncertainty["rotation_deg"]
        assert translation_d <= result.uncertainty["translation_mm"]


def test_a_finding_carries_a_known_code_and_reads_as_its_message():
    finding = calibration.Finding("mount", "the tag mount differs from its drawing")
    assert finding.code == "mount" and finding == "the tag mount differs from its drawing"
    assert finding.as_dict() == {"code": "mount", "message": "the tag mount differs from its drawing"}
    with pytest.raises(ValueError, match="unknown verdict code 'mounting'"):
        calibration.Finding("mounting", "x")


@pytest.mark.parametrize(
    ("fault", "code"),
    [
        ("focal=+3%", "intrinsics"),
        ("tag_scale=-3%", "scale"),
        ("mount_x=+5mm", "mount"),
        ("stale_frames=1", "stale_frame"),
    ],
)
def test_the_verdict_names_each_injected_fault_by_its_code(fault, code, tmp_path):
    from armstrong import sim
    from armstrong.dobot import connect
    from armstrong.markers.tag import WORKSHOP_TAG
    from armstrong.realsense import get_intrinsics, initialize_pipeline

    world = sim.reset(3, profile="realistic", faults=fault)
    dobot = connect(backend="sim", seed=3)
    pipeline, profile, align = initialize_pipeline(backend="sim")
    intr = get_intrinsics(profile)
    poses = calibration.plan_poses(15, seed=3, visible=calibration.sim_visibility(world))
    log = collect_samples(
        dobot,
        pipeline,
        align,
        tmp_path / "s.jsonl",
        poses,
        intrinsics=intr,
        tag_size_mm=WORKSHOP_TAG.size_mm,
        progress=False,
    )
    dobot.close()
    result = calibrate(log.samples, intrinsics=intr, tag_size_mm=WORKSHOP_TAG.size_mm, ex=EX, facts=log.facts)
    assert code in {v.code for v in result.verdict}, [v.as_dict() for v in result.verdict]
    assert sim.truth()["faults"]["injected"] == [fault.split("=")[0]]


class HardwareLikeArm(CountingArm):
    """A simulated arm that says, as a real one would, that it is the hardware."""

    def info(self):
        return {"backend": "hardware", "port": "/dev/ttyUSB0", "serial": "DM-123"}


def test_files_record_the_backend_the_devices_report_not_a_default(sim_rig, tmp_path):
    world, dobot, pipeline, align, intr = sim_rig
    poses = calibration.plan_poses(3, seed=5, visible=calibration.sim_visibility(world))
    path = tmp_path / "samples.jsonl"
    log = collect_samples(
        HardwareLikeArm(dobot),
        pipeline,
        align,
        path,
        poses,
        intrinsics=intr,
        tag_size_mm=world.rig.tag_size_mm,
        progress=False,
    )
    header = read_samples(path).header
    assert header["backend"] == "hardware" and header["seed"] is None and header["arm"]["serial"] == "DM-123"
    assert header["camera"]["serial"]  # what the (software) device registered
    result = calibrate_file(path, ex=EX)
    record = read_calibration(save_calibration(tmp_path / "calibration.json", result))
    assert record["backend"] == "hardware" and record["seed"] is None
    assert log.facts["backend"] == "hardware"
    with pytest.raises(CalibrationFileError, match="backend='hardware'"):
        collect_samples(
            HardwareLikeArm(dobot),
            pipeline,
            align,
            tmp_path / "other.jsonl",
            poses,
            intrinsics=intr,
            tag_size_mm=40.0,
            backend="sim",
            progress=False,
        )


def test_a_bare_matrix_saved_without_facts_records_none_not_sim(tmp_path):
    record = read_calibration(
        save_calibration(tmp_path / "c.json", make_transform(t=[1, 2, 3]), method="student_average")
    )
    assert record["backend"] is None and record["seed"] is None and record["method"] == "student_average"


def test_plan_poses_auto_uses_the_simulator_or_keeps_every_reachable_pose(monkeypatch):
    from armstrong import sim

    world = sim.reset(8, profile="ideal")
    auto = calibration.plan_poses(10, seed=8, visible="auto")
    assert np.allclose(auto, calibration.plan_poses(10, seed=8, visible=calibration.sim_visibility(world)))
    monkeypatch.setenv("ARMSTRONG_BACKEND", "hardware")
    assert np.allclose(calibration.plan_poses(10, seed=8, visible="auto"), calibration.plan_poses(10, seed=8))
    with pytest.raises(calibration.ArmstrongError, match='"auto" or None'):
        calibration.plan_poses(3, visible="sim")


def test_visibility_planning_follows_the_resolution_in_use():
    from armstrong import sim

    world = sim.reset(2, profile="ideal")
    vga = world.camera.intrinsics(640, 480)
    poses = calibration.plan_poses(60, seed=2, visible=calibration.sim_visibility(world, resolution=(640, 480)))
    T_camera_base = invert(world.rig.T_base_camera)
    for x, y, z, r in poses:
        T_camera_tag = T_camera_base @ make_transform(rot_z(r, deg=True), [x, y, z]) @ world.rig.T_ee_tag
        px = project_points(vga, transform_points(T_camera_tag, tag_corners_mm(world.rig.tag_size_mm)))
        assert np.all((px >= 0) & (px < [640, 480])), (x, y, z, r)


def test_a_radial_distortion_left_in_the_corners_is_named_as_intrinsics_and_freed():
    # k1 off by 0.03 (half the D405-like lens's own): about 3 px at the image's edge. The old
    # diagnostic fit had no distortion parameter and could never name it.
    for seed in (60, 61):
        rig, samples = synthetic_samples(seed, 15, pixel_noise=0.2, arm_sigma_mm=0.055, k1=0.03)
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        k1, sigma = result.refinement.nuisance["k1"]
        assert abs(k1 - 0.03) < max(3 * sigma, 0.006), (k1, sigma)
        assert "intrinsics" in {v.code for v in result.verdict}, [v.as_dict() for v in result.verdict]
        assert "k1 off by +0.0" in next(v for v in result.verdict if v.code == "intrinsics")
        rotation, translation = pose_error(result.T_base_camera, rig.T_base_camera)
        assert translation <= result.uncertainty["translation_mm"] and rotation <= result.uncertainty["rotation_deg"]


def test_repeated_frames_split_the_corner_noise_into_frame_noise_and_bias():
    import dataclasses

    rng = np.random.default_rng(3)
    # pixel_noise is here each pose's bias (every frame of a pose shares it); 8 frames add 0.05 px each
    rig, biased = shifted_arm_samples(70, 15)
    frames = [s.corners_px + rng.normal(0.0, 0.05, (8, 4, 2)) for s in biased]
    samples = [dataclasses.replace(s, corners_px=f.mean(axis=0)) for s, f in zip(biased, frames, strict=True)]
    first = mean_transform(calibration.per_sample_transforms(samples, EX))
    fit = calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX, frames=frames)
    assert np.allclose(fit.noise.frame_px, 0.05, atol=0.01), fit.noise
    assert np.allclose(fit.noise.bias_px, 0.2, atol=0.07), fit.noise
    assert fit.noise.frames == pytest.approx(8)
    # the random errors alone (frame noise / 8, the arm) bound far lower than what the data hold
    assert fit.frame_floor["translation_mm"] < 0.6 * fit.floor["translation_mm"]
    without = calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX)
    assert np.all(np.isnan(without.noise.frame_px)) and without.frame_floor is None
    # without the frames, the bias fitted holds the frame noise over 8 too: nearly the same bounds
    assert without.uncertainty["translation_mm"] == pytest.approx(fit.uncertainty["translation_mm"], rel=0.1)


def test_the_bounds_hold_for_an_arm_that_stops_farther_off_than_its_datasheet():
    # The datasheet's stop error (0.055 mm per axis) was a constant in the weights: on an arm 0.3 mm off
    # per axis (backlash, wear) the old bounds held on 2 of 12 seeds, the error 2.4x the floor. The
    # arm's sigma is now fitted from the residuals (a shift moves a sample's four corners together).
    errors, floors, arms, inside = [], [], [], 0
    for seed in range(80, 92):
        rig, samples = synthetic_samples(seed, 15, pixel_noise=0.1, arm_sigma_mm=0.3)
        first = mean_transform(calibration.per_sample_transforms(samples, EX))
        fit = calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX, diagnose_fit=False)
        errors.append(pose_error(fit.T_base_camera, rig.T_base_camera))
        floors.append((fit.floor["rotation_deg"], fit.floor["translation_mm"]))
        arms.append(fit.arm_sigma_mm)
        inside += (
            errors[-1][0] <= fit.uncertainty["rotation_deg"] and errors[-1][1] <= fit.uncertainty["translation_mm"]
        )
    ratio = np.sqrt(np.mean(np.square(errors), axis=0)) / np.sqrt(np.mean(np.square(floors), axis=0))
    assert np.all((0.5 < ratio) & (ratio < 1.5)), ratio
    assert 0.15 < np.median(arms) < 0.45, arms
    assert inside >= 10, inside


def test_the_ideal_rigs_bounds_hold_the_noise_alone():
    # The lab's tolerances (1.1 % focal, 6.5 px principal point ...) widened the bounds of a rig that has
    # none of those errors: 100 % coverage on the ideal profile. A rig that declares them zero gets the
    # noise alone; the verdict's diagnostic fit keeps the lab's.
    assert calibration.rig_tolerances({"arm": {"backend": "sim", "profile": "ideal"}}) == dict.fromkeys(
        calibration.tolerances.NUISANCE, 0.0
    )
    assert calibration.rig_tolerances({"arm": {"backend": "sim", "profile": "realistic"}}) is None
    assert calibration.rig_tolerances({"arm": {"backend": "hardware", "profile": "ideal"}}) is None
    rig, samples = shifted_arm_samples(90, 15)
    first = mean_transform(calibration.per_sample_transforms(samples, EX))
    lab = calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX)
    none = calibration.rig_tolerances({"arm": {"backend": "sim", "profile": "ideal"}})
    known = calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX, tolerances=none)
    assert known.uncertainty["translation_mm"] < 0.6 * lab.uncertainty["translation_mm"]
    assert known.nuisance == lab.nuisance  # the verdict sees the same
    # the noise alone: about 2.8-3.3 x the least-squares RMS (a 3D normal's 97.5 % quantile over its RMS)
    assert 1.5 < known.uncertainty["translation_mm"] / known.floor["translation_mm"] < 2.5
    with pytest.raises(calibration.ArmstrongError, match="unknown parameter"):
        calibration.refine_with_uncertainty(samples, first, INTR, rig.tag_size_mm, EX, tolerances={"focus": 0.0})


def test_poses_planned_for_200_seeds_on_the_magician_are_never_degenerate():
    # Eye-to-hand on the 4-axis arm needs spread in r and in position (the verdict's "spread" checks);
    # AX = XB is degenerate there by design (every motion turns about z), so the workshop measures the mount.
    from armstrong.calibration.quality import MIN_POSITION_SPAN_MM, MIN_R_SPAN_DEG

    for seed in range(200):
        poses = calibration.plan_poses(15, seed=seed, candidates=300)
        assert np.ptp(poses[:, 3]) >= MIN_R_SPAN_DEG, seed
        assert np.max(np.ptp(poses[:, :3], axis=0)) >= MIN_POSITION_SPAN_MM, seed
        # and the positions span a volume, not a plane: the camera's pose is fixed by them
        centred = poses[:, :3] - poses[:, :3].mean(axis=0)
        assert np.linalg.svd(centred, compute_uv=False)[2] > 10.0, seed


def test_a_focal_error_that_would_cost_over_2_mm_is_named():
    # Issue #20: the weighted fit keeps the intrinsics, so a focal length off by f moves the camera
    # by about f times the tag's distance (480-600 mm on the kit's rigs). The old threshold (0.5 %)
    # let a clearly measured 0.4 % pass silently: 2.4 mm at 600 mm, over the 2 mm budget.
    from armstrong.calibration.quality import PRACTICAL, systematic_findings

    assert PRACTICAL["focal"] * 600.0 < 2.0
    codes = [f.code for f in systematic_findings({"focal": (0.004, 0.0005)})]
    assert codes == ["intrinsics"]
    # ... but not one the data do not show clearly (3 sigma), nor one within the budget
    assert systematic_findings({"focal": (0.004, 0.002)}) == []
    assert systematic_findings({"focal": (0.0032, 0.0002)}) == []


def test_every_planned_pose_passes_the_arm_s_safety_check_as_it_is_sent():
    # the poses go out rounded to 0.1; a candidate checked before rounding could round past J4's limit
    # (seeds 147, 210 and 298 did; the seed sweep's 12 stopped on one)
    from armstrong.arm import check_target
    from armstrong.calibration.poses import plan_poses

    for seed in (147, 210, 298, *range(20)):
        for pose in plan_poses(12, seed=seed, visible=None):
            check_target(*pose)  # raises UnsafeTargetError on a pose the arm would refuse


def focal_rig_samples(seed, focal, depth_bias=0.0):
    """A rig whose true focal length is ``focal`` off the reported one, with depth images ``depth_bias`` off."""
    return synthetic_samples(seed, 15, pixel_noise=0.2, arm_sigma_mm=0.055, focal=focal, depth_bias=depth_bias)


def test_a_focal_error_moves_the_weighted_fit_along_the_view_and_the_refined_estimate_takes_it_out():
    # A focal length 0.5 % too short in the intrinsics makes every view look 0.5 % nearer: the weighted
    # fit (the intrinsics as given) moves the camera along its own axis by about 0.5 % of the tags'
    # distance. The depth images (off within the lab's 0.8 %) and the arm's motion along the view tell
    # that from a nearer camera, and the refined estimate frees the focal length under its tolerance. It
    # is not named (0.5 % is not 3 sigma here) and the depth scale is confounded with it (a depth image
    # 0.8 % too near, on seed 60, leaves the refined estimate worse), but over rigs it takes most of it out.
    depth_biases = np.random.default_rng(2020).uniform(-0.008, 0.008, 8)
    weighted, refined, inside = [], [], 0
    for seed, depth_bias in zip(range(60, 68), depth_biases, strict=True):
        rig, samples = focal_rig_samples(seed, 0.005, depth_bias)
        result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX)
        T_true = rig.T_base_camera
        distance = np.mean([s.tag_depth_mm for s in samples])
        offset = T_true[:3, :3].T @ (result.refinement.T_weighted[:3, 3] - T_true[:3, 3])  # camera frame
        assert 0.6 * 0.005 * distance < offset[2] < 1.4 * 0.005 * distance, (offset, distance)  # toward the tag
        assert abs(offset[2]) > 0.8 * np.linalg.norm(offset)
        weighted.append(pose_error(result.refinement.T_weighted, T_true)[1])
        rotation, translation = pose_error(result.T_base_camera, T_true)
        refined.append(translation)
        inside += rotation <= result.uncertainty["rotation_deg"] and translation <= result.uncertainty["translation_mm"]
    rms_weighted, rms_refined = np.sqrt(np.mean(np.square(weighted))), np.sqrt(np.mean(np.square(refined)))
    assert rms_refined < 0.75 * rms_weighted, (refined, weighted)
    assert inside >= 7


def test_a_rig_with_depth_that_declares_no_errors_gets_the_weighted_fit_and_the_noise_alone():
    # under zero tolerances the refined estimate frees nothing: the weighted fit plus the depth images
    # (a tenth of a millimetre), and the bounds hold the noise alone
    rig, samples = focal_rig_samples(64, 0.0)
    none = dict.fromkeys(calibration.tolerances.NUISANCE, 0.0)
    result = calibrate(samples, intrinsics=INTR, tag_size_mm=rig.tag_size_mm, ex=EX, tolerances=none)
    assert pose_error(result.T_base_camera, result.refinement.T_weighted)[1] < 0.2
    assert 1.5 < result.uncertainty["translation_mm"] / result.floor["translation_mm"] < 2.5
