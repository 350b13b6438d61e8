"""``armstrong collect`` then ``armstrong calibrate``, end to end on the simulator, the hardware path
through ``armstrong sim-serial`` and the software camera, eye-in-hand, and the students' loop writing the
same recording."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import armstrong.sim as sim
from armstrong.calibration import RecordingWriter, TagCamera, plan_poses, read_recording, rig_facts, sim_visibility
from armstrong.errors import ArmstrongError, CalibrationFileError
from armstrong.exercises import load
from armstrong.jobs.calibrate import calibrate_recording, format_report
from armstrong.jobs.collect import collect
from armstrong.markers.tag import WORKSHOP_TAG
from armstrong.transforms import pose_error

ROOT = Path(__file__).resolve().parents[1]


def test_collect_then_calibrate_on_the_simulator_lands_on_the_truth_and_resumes(tmp_path):
    folder = tmp_path / "session"
    summary = collect(folder, samples=6, frames=2, seed=4, progress=False)
    assert summary["backend"] == "sim" and summary["saved"] >= 5
    rec = read_recording(folder)
    first = rec.samples[0].index
    assert rec.frame_corners(first).shape == (2, 4, 2) and rec.load_depth(first).dtype == np.uint16
    assert rec.load_color(first, 1).shape == (720, 1280, 3) and rec.header["depth_scale_m"] > 0
    report = calibrate_recording(folder, utils="solutions")
    truth = np.asarray(sim.truth()["T_base_camera"])
    rotation_deg, translation_mm = pose_error(np.array(report["T_base_camera"]), truth)
    assert rotation_deg < 0.5 and translation_mm < 4.0, (rotation_deg, translation_mm)
    for key in ("configuration", "T_ee_tag", "uncertainty", "verdict", "residuals", "reprojection_px"):
        assert key in report
    assert json.loads(Path(report["files"]["calibration"]).read_text())["T_base_camera"] == report["T_base_camera"]
    redetected = calibrate_recording(folder, utils="solutions", redetect=True)  # detection runs on the PNGs
    assert np.allclose(redetected["T_base_camera"], report["T_base_camera"], atol=1e-6)
    lines = (folder / "samples.jsonl").read_text().splitlines()
    damaged = json.loads(lines[1])
    for frame in damaged["frames"]:  # a saved detection gone wrong, in every frame the fit reads
        frame["corners_px"] = (np.array(frame["corners_px"]) + 3.0).tolist()
    (folder / "samples.jsonl").write_text("\n".join([lines[0], json.dumps(damaged), *lines[2:]]) + "\n")
    assert not np.allclose(calibrate_recording(folder, utils="solutions")["T_base_camera"], report["T_base_camera"])
    fixed = calibrate_recording(folder, utils="solutions", redetect=True)
    assert np.allclose(fixed["T_base_camera"], report["T_base_camera"], atol=1e-6)
    again = collect(folder, samples=6, frames=2, seed=4, resume=True, progress=False)  # nothing left to do
    assert again["saved"] == summary["saved"] and len(read_recording(folder).samples) == summary["saved"]
    with pytest.raises(Exception, match="resume"):
        collect(folder, samples=6, frames=2, seed=4, progress=False)


def test_redetect_names_the_saved_image_in_which_the_tag_is_no_longer_found(tmp_path):
    import cv2

    folder = tmp_path / "session"
    collect(folder, samples=4, frames=1, seed=5, progress=False)
    rec = read_recording(folder)
    path = folder / rec.images[rec.samples[1].index]["color"][0]
    cv2.imwrite(str(path), np.full((720, 1280, 3), 128, np.uint8))  # an image the tag has left
    with pytest.raises(ArmstrongError, match=path.name):
        calibrate_recording(folder, utils="solutions", redetect=True)


def _frames_from_lines(folder, kind):
    """Each saved pose's frames' corners (k, 4, 2), read from the JSON lines themselves (not the kit's reader)."""
    lines = [json.loads(line) for line in (folder / "samples.jsonl").read_text().splitlines()[1:]]
    return [np.array([f["corners_px"] for f in line["frames"]]) for line in lines if line["kind"] == kind]


def test_calibrate_fits_every_frame_of_each_pose_as_the_demo_does_and_reports_frame_noise_and_bias(tmp_path):
    from armstrong.calibration import calibrate
    from armstrong.exercises import load_on_rig

    folder = tmp_path / "session"
    collect(folder, samples=6, frames=3, seed=5, progress=False)
    report = calibrate_recording(folder, utils="solutions")
    rec, frames = read_recording(folder), _frames_from_lines(folder, "sample")
    assert [len(f) for f in frames] == [3] * len(rec.samples)
    # the demo's call, given the same frames: the same estimate, the same bounds
    options = dict(intrinsics=rec.intrinsics, tag_size_mm=WORKSHOP_TAG.size_mm, ex=load_on_rig("solutions", 5))
    demo = calibrate(rec.samples, facts=rec.facts, frames=frames, **options)
    assert np.array_equal(report["T_base_camera"], demo.T_base_camera)
    assert report["uncertainty"]["translation_mm"] == demo.uncertainty["translation_mm"]
    first_only = calibrate(rec.samples, facts=rec.facts, **options)  # what calibrate fitted before: frame 0 alone
    assert not np.allclose(report["T_base_camera"], first_only.T_base_camera, rtol=0, atol=1e-9)
    noise = report["uncertainty"]["corner_noise"]
    kept = [f for f, out in zip(frames, demo.outliers, strict=True) if not out]
    scatter = sum(float(np.sum((f - f.mean(axis=0)) ** 2)) for f in kept) / (8 * sum(len(f) - 1 for f in kept))
    assert noise["frames"] == pytest.approx(3.0) and noise["frame_px"] == pytest.approx(np.sqrt(scatter), rel=1e-9)
    assert 0 < noise["bias_px"] < 5 and noise["pose_px"] ** 2 == pytest.approx(
        noise["frame_px"] ** 2 / 3 + noise["bias_px"] ** 2, rel=0.2
    )


def test_calibrate_writes_into_a_folder_given_as_out_and_says_when_it_cannot_write(tmp_path):
    folder = tmp_path / "session"
    collect(folder, samples=4, frames=1, seed=3, progress=False)
    existing = tmp_path / "results"
    existing.mkdir()
    report = calibrate_recording(folder, utils="solutions", out=existing)
    assert report["files"]["calibration"] == str(existing / "calibration.json")
    assert json.loads((existing / "calibration.json").read_text())["T_base_camera"] == report["T_base_camera"]
    named = calibrate_recording(folder, utils="solutions", out=tmp_path / "new" / "cal.json")  # a file, made
    assert Path(named["files"]["calibration"]).is_file()
    slashed = calibrate_recording(folder, utils="solutions", out=f"{tmp_path / 'made'}/")  # a folder, made
    assert slashed["files"]["calibration"] == str(tmp_path / "made" / "calibration.json")
    lines = (folder / "samples.jsonl").read_text().splitlines()  # a sample file from before recordings: no frames
    bare = [json.dumps({k: v for k, v in json.loads(line).items() if k != "frames"}) for line in lines]
    (folder / "samples.jsonl").write_text("\n".join(bare) + "\n")
    assert calibrate_recording(folder, utils="solutions")["T_base_camera"] == report["T_base_camera"]
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(CalibrationFileError, match="could not write the calibration file .*--out"):
        calibrate_recording(folder, utils="solutions", out=blocker / "cal.json")


def test_the_hardware_path_records_what_the_devices_say_through_sim_serial(tmp_path):
    from armstrong.dobot import connect
    from armstrong.realsense import initialize_pipeline
    from armstrong.sim.serial_server import serve

    world = sim.reset(6)
    with serve(world) as server:
        dobot = connect(server.port, backend="hardware")  # pydobot over the pseudo-terminal, as on the lab's rig
        pipeline, profile, align = initialize_pipeline(backend="sim")  # the pyrealsense2 software device
        summary = collect(
            tmp_path / "lab", samples=4, frames=1, progress=False, devices=(dobot, pipeline, profile, align)
        )
        dobot.close()
    header = read_recording(tmp_path / "lab").header
    assert summary["backend"] == header["backend"] == "hardware" and header["seed"] is None
    assert header["camera"]["serial"] and header["arm"]["port"] == server.port
    assert summary["saved"] + len(summary["skipped"]) == 4


def test_eye_in_hand_collect_then_calibrate(tmp_path):
    summary = collect(tmp_path / "flange", samples=6, frames=2, eye_in_hand=True, seed=2, progress=False)
    assert summary["configuration"] == "eye_in_hand" and summary["saved"] >= 5
    rec = read_recording(tmp_path / "flange")
    assert rec.configuration == "eye_in_hand" and rec.views[0]["T_base_ee"].shape == (4, 4)
    report = calibrate_recording(tmp_path / "flange", eye_in_hand=True)
    from armstrong.sim.eye_in_hand import get_eye_in_hand_world

    truth = get_eye_in_hand_world().rig.T_ee_camera
    rotation_deg, translation_mm = pose_error(np.array(report["T_ee_camera"]), truth)
    assert rotation_deg < 1.0 and translation_mm < 3.0, (rotation_deg, translation_mm)
    assert "px frame to frame" in format_report(report)
    with pytest.raises(Exception, match="eye-in-hand session"):
        calibrate_recording(tmp_path / "flange", eye_in_hand=False)
    # the demo's code on the same frames: its measurement (the saved PNGs through measure_marker) and its fit
    from armstrong.calibration import eye_in_hand as eih
    from armstrong.calibration.tolerances import rig_tolerances

    marker = get_eye_in_hand_world().rig.marker
    E, C, seen = [], [], []
    for view in rec.views:
        grab = iter([rec.load_color(view["index"], k) for k in range(len(view["frames"]))]).__next__
        T_camera_marker, corners = eih.measure_marker(grab, rec.intrinsics, marker, len(view["frames"]))
        E.append(view["T_base_ee"])
        C.append(T_camera_marker)
        seen.append(corners)
    assert all(np.array_equal(a, b) for a, b in zip(seen, _frames_from_lines(tmp_path / "flange", "view"), strict=True))
    samples = eih.Samples(E, C, seen, rec.intrinsics, marker.size_mm)
    X, M = eih.refine(samples)
    fit = eih.bounds(samples, X, M, tolerances=rig_tolerances(rec.facts))
    assert (
        np.array_equal(report["T_ee_camera"], X)
        and report["uncertainty"]["rotation_deg"] == fit["uncertainty"]["rotation_deg"]
    )
    assert report["uncertainty"]["corner_noise"] == fit["noise"].as_dict()
    assert (
        report["uncertainty"]["corner_noise"]["frames"] == 2.0 and report["uncertainty"]["corner_noise"]["frame_px"] > 0
    )


def test_eye_in_hand_collect_builds_the_profile_it_is_given_and_records_it(tmp_path):
    from armstrong.sim.eye_in_hand import get_eye_in_hand_world

    collect(tmp_path / "real", samples=3, frames=1, eye_in_hand=True, seed=1, profile="realistic", progress=False)
    assert get_eye_in_hand_world().errors.profile == "realistic"  # the tests' environment says ideal
    assert read_recording(tmp_path / "real").header["arm"]["profile"] == "realistic"  # the bounds' tolerances


def test_the_students_loop_writes_the_same_recording_as_armstrong_collect(tmp_path):
    from armstrong.dobot import connect
    from armstrong.markers.tag import T_EE_TAG
    from armstrong.realsense import get_depth_scale, get_intrinsics, initialize_pipeline

    world = sim.reset(4)
    dobot = connect(backend="sim")
    pipeline, profile, align = initialize_pipeline(backend="sim")
    intrinsics = get_intrinsics(profile)
    poses = plan_poses(5, seed=4, visible=sim_visibility(world))
    camera = TagCamera(pipeline, align, intrinsics, WORKSHOP_TAG.size_mm, WORKSHOP_TAG.tag_id, WORKSHOP_TAG.family)
    tag = {"family": WORKSHOP_TAG.family, "tag_id": WORKSHOP_TAG.tag_id, "size_mm": WORKSHOP_TAG.size_mm}
    with RecordingWriter(
        tmp_path / "mine",
        intrinsics=intrinsics,
        poses=poses,
        facts=rig_facts(dobot, pipeline),
        tag=tag,
        mount=T_EE_TAG,
        depth_scale_m=get_depth_scale(profile),
    ) as recording:
        counts = load("solutions").collect_calibration_samples(dobot, camera, poses, recording)
    dobot.close()
    mine = read_recording(tmp_path / "mine")
    assert counts["saved"] == len(mine.samples) >= 4
    collect(tmp_path / "kit", samples=5, frames=1, seed=4, progress=False)
    kit = read_recording(tmp_path / "kit")
    line = lambda folder: json.loads((folder / "samples.jsonl").read_text().splitlines()[1])  # noqa: E731
    assert set(line(tmp_path / "mine")) == set(line(tmp_path / "kit"))  # the same writer, the same keys
    assert set(mine.header) == set(kit.header)
    report = calibrate_recording(tmp_path / "mine", utils="solutions")
    rotation_deg, translation_mm = pose_error(np.array(report["T_base_camera"]), sim.truth()["T_base_camera"])
    assert rotation_deg < 1.0 and translation_mm < 6.0, (rotation_deg, translation_mm)


def test_the_cli_verbs_are_thin_and_say_what_is_wrong(tmp_path):
    run = lambda *args: subprocess.run(  # noqa: E731
        [sys.executable, "-m", "armstrong", *args], capture_output=True, text=True, cwd=ROOT, timeout=600
    )
    missing = run("calibrate", str(tmp_path / "nothing"))
    assert missing.returncode == 2 and "armstrong collect --out" in missing.stderr
    too_few = run("collect", "--out", str(tmp_path / "x"), "--samples", "2", "--quiet")
    assert too_few.returncode == 2 and "at least 3 poses" in too_few.stderr
    done = run("collect", "--out", str(tmp_path / "cli"), "--samples", "4", "--frames", "1", "--seed", "3", "--quiet")
    assert done.returncode == 0 and "armstrong calibrate" in done.stdout, done.stderr
    report = run("calibrate", str(tmp_path / "cli"), "--json", "--utils", "solutions")
    assert report.returncode == 0, report.stderr
    out = json.loads(report.stdout)
    assert out["configuration"] == "eye_to_hand" and np.array(out["T_base_camera"]).shape == (4, 4)
    assert out["uncertainty"]["corner_noise"]["frame_px"] is None  # one frame per pose: NaN, as JSON's null
    (tmp_path / "into").mkdir()
    table = run("calibrate", str(tmp_path / "cli"), "--out", str(tmp_path / "into"), "--utils", "solutions")
    assert table.returncode == 0 and (tmp_path / "into" / "calibration.json").is_file(), table.stderr
    assert "one frame each: not split into frame and bias" in table.stdout
