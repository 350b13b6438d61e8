"""The importers, on files this test writes in the makers' layouts (ViSP's tutorials, OpenCV's test data).

Layouts: ViSP ``doc/tutorial/calibration/tutorial-calibration-extrinsic-eye-in-hand.dox`` and
``...-eye-to-hand.dox`` (``franka_pose_rPe_N.yaml`` as ``vpPoseVector``, ``franka_image-N.png``,
``franka_camera.xml``, ``chessboard-data.txt`` / ``apriltag-data.txt``); OpenCV
``modules/calib3d/test/test_calibration_hand_eye.cpp`` ``loadDataset`` (``robot_cali.txt``: a count then
4x4 ``base2gripper`` matrices; ``cali.txt``: a count then per image name, K, R, t, 5 + 3 distortion).
No public data is shipped: the images are rendered here from a known truth.
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from armstrong.calibration.importers.opencv import read_opencv
from armstrong.calibration.importers.visp import (
    chessboard_points_mm,
    read_camera_xml,
    read_pose_vector,
    read_target_file,
    read_visp,
    write_camera_xml,
    write_pose_vector,
)
from armstrong.camera import Intrinsics
from armstrong.errors import CalibrationFileError
from armstrong.jobs.calibrate import calibrate_recording
from armstrong.transforms import invert, make_transform, pose_error, rot_x, rot_y, rot_z, rotation_from_axis_angle

INTR = Intrinsics(640, 480, 607.6, 607.5, 323.5, 243.3, (0.0,) * 5, "none")
#: The truth the synthetic folders are made from (mm).
T_EE_CAMERA = make_transform(rot_z(np.pi / 2) @ rot_x(0.02), [57.0, -34.0, -42.0])
T_BASE_BOARD = make_transform(rot_x(np.pi) @ rot_z(0.3), [540.0, 120.0, 90.0])
VISP_XML = """<?xml version="1.0"?>
<root>
  <!--This file stores intrinsic camera parameters used
   in the vpCameraParameters Class of ViSP-->
  <camera>
    <!--Name of the camera-->
    <name>Camera</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>600.5</px>
      <py>601.5</py>
      <u0>320.25</u0>
      <v0>240.75</v0>
    </model>
    <model>
      <type>perspectiveProjWithDistortion</type>
      <px>607.5931396484375</px>
      <py>607.574951171875</py>
      <u0>323.46282958984375</u0>
      <v0>243.25529479980469</v0>
      <kud>-0.02</kud>
      <kdu>0.02</kdu>
    </model>
  </camera>
</root>
"""


def _views(count: int, seed: int) -> list[np.ndarray]:
    """``T_camera_board`` of ``count`` views around the board's middle, tilted different ways (mm)."""
    rng = np.random.default_rng(seed)
    centre = chessboard_points_mm(9, 6, 23.6).mean(axis=0)
    out = []
    for _ in range(count):
        R = rot_x(rng.uniform(-0.45, 0.45)) @ rot_y(rng.uniform(-0.45, 0.45)) @ rot_z(rng.uniform(-0.6, 0.6))
        out.append(make_transform(R, -R @ centre + [rng.uniform(-20, 20), rng.uniform(-15, 15), rng.uniform(380, 480)]))
    return out


def _write_visp_eye_in_hand(folder: Path, count: int = 8, seed: int = 1) -> None:
    from armstrong.calibration.recording import write_png
    from armstrong.markers.boards import BoardSpec
    from armstrong.sim.boards import render_board

    spec = BoardSpec("chessboard", 9, 6, 23.6)
    folder.mkdir()
    write_camera_xml(folder / "franka_camera.xml", INTR)
    (folder / "chessboard-data.txt").write_text("Chessboard\n9 x 6\nsquare size: 0.0236 m\n")
    rng = np.random.default_rng(seed)
    for n, T_camera_board in enumerate(_views(count, seed), start=1):
        image = render_board(np.full((480, 640, 3), 90, np.uint8), INTR, T_camera_board, spec, rng)
        write_png(folder / f"franka_image-{n}.png", image)
        T_base_ee = T_BASE_BOARD @ invert(T_camera_board) @ invert(T_EE_CAMERA)
        write_pose_vector(folder / f"franka_pose_rPe_{n}.yaml", T_base_ee)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    st.lists(st.floats(-2000.0, 2000.0), min_size=3, max_size=3),
)
def test_a_pose_vector_reads_back_as_written(tmp_path_factory, theta_u, t_mm):
    T = make_transform(rotation_from_axis_angle(np.array(theta_u)), t_mm)
    path = tmp_path_factory.mktemp("pose") / "pose.yaml"
    write_pose_vector(path, T)
    rotation_deg, translation_mm = pose_error(read_pose_vector(path), T)
    assert rotation_deg < 1e-6 and translation_mm < 1e-6


def test_visp_s_own_pose_file_is_metres_and_theta_u(tmp_path):
    # vpPoseVector::saveYAML's layout, with ViSP's header comment line (its rPc files have one)
    path = tmp_path / "rPc.yaml"
    path.write_text(
        "Robot reference to camera frames transformation (rMc)\nrows: 6\ncols: 1\ndata: \n"
        "  - [0.1]\n  - [-0.02]\n  - [0.3]\n  - [0]\n  - [0]\n  - [1.5707963267948966]\n"
    )
    T = read_pose_vector(path)
    assert np.allclose(T[:3, 3], [100.0, -20.0, 300.0]) and np.allclose(T[:3, :3], rot_z(np.pi / 2), atol=1e-12)


@pytest.mark.parametrize("text", ["rows: 6\ncols: 1\ndata: \n  - [0.1]\n", "no data here", ""])
def test_a_broken_pose_file_says_what_a_pose_vector_holds(tmp_path, text):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationFileError, match="6 numbers"):
        read_pose_vector(path)


def test_the_camera_xml_takes_the_model_with_distortion_and_its_kud():
    import tempfile

    path = Path(tempfile.mkdtemp()) / "franka_camera.xml"
    path.write_text(VISP_XML)
    intr = read_camera_xml(path)
    assert (intr.fx, intr.ppy, intr.coeffs[0], intr.model) == (
        607.5931396484375,
        243.25529479980469,
        -0.02,
        "brown_conrady",
    )
    path.write_text("<root><camera><name>x</name></camera></root>")
    with pytest.raises(CalibrationFileError, match="perspectiveProj"):
        read_camera_xml(path)


def test_target_files_in_visp_s_words(tmp_path):
    (tmp_path / "a.txt").write_text("36h11 Ariltag\nsize: 0.048 m\n")  # ViSP's own spelling
    assert read_target_file(tmp_path / "a.txt") == {"kind": "apriltag", "size_mm": 48.0}
    (tmp_path / "c.txt").write_text("Chessboard\nsquare size: 0.0236 m\n")
    with pytest.raises(CalibrationFileError, match="inner corners"):
        read_target_file(tmp_path / "c.txt")


def test_a_visp_eye_in_hand_folder_calibrates_to_the_truth_it_was_made_from(tmp_path):
    folder = tmp_path / "data-eye-in-hand"
    _write_visp_eye_in_hand(folder)
    data = read_visp(folder)
    assert data.configuration == "eye_in_hand" and len(data.T_base_ee) == 8
    assert max(data.corner_rms_px) < 0.3  # the renderer's corners, found as ViSP finds them
    report = calibrate_recording(folder, format="visp", eye_in_hand=True)
    rotation_deg, translation_mm = pose_error(np.array(report["T_ee_camera"]), T_EE_CAMERA)
    assert rotation_deg < 0.1 and translation_mm < 0.5, (rotation_deg, translation_mm)
    assert report["method"] == "refined" and not [v for v in report["verdict"] if v["code"] == "arm_accuracy"]
    # ViSP's chessboard frame: corner (i, j) at (j * square, i * square, 0), so rMo is comparable
    r_board, t_board = pose_error(np.array(report["T_base_target"]), T_BASE_BOARD)
    assert r_board < 0.1 and t_board < 1.0, (r_board, t_board)
    assert Path(report["files"]["calibration"]).is_file()


def test_another_tool_s_folder_calibrates_before_notebook_09_s_exercise_is_written(tmp_path, monkeypatch):
    # A student's bundle: the exercises are their own stubs. The three-pose method is one estimate
    # among nine; its stub must not stop armstrong calibrate (it did: "implement
    # solve_three_pose_eye_in_hand ... first").
    folder = tmp_path / "data-eye-in-hand"
    _write_visp_eye_in_hand(folder)
    monkeypatch.setenv("ARMSTRONG_UTILS", "student")
    report = calibrate_recording(folder, format="visp", eye_in_hand=True, out=tmp_path / "out/")
    assert "three_pose" not in report["estimates"] and "least_squares" in report["estimates"]
    assert pose_error(np.array(report["T_ee_camera"]), T_EE_CAMERA)[1] < 0.5


def test_arm_pose_errors_are_named_and_the_pose_space_fit_with_the_jackknife_bound_used(tmp_path):
    folder = tmp_path / "noisy"
    _write_visp_eye_in_hand(folder, count=10, seed=4)
    rng = np.random.default_rng(7)
    for path in sorted(folder.glob("franka_pose_rPe_*.yaml")):  # a real arm's stops: ~0.3 deg, ~3 mm
        T = read_pose_vector(path)
        write_pose_vector(
            path, T @ make_transform(rotation_from_axis_angle(rng.normal(0, 0.005, 3)), rng.normal(0, 2, 3))
        )
    report = calibrate_recording(folder, format="visp")
    assert report["method"] == "least_squares"
    assert [v["code"] for v in report["verdict"]] == ["arm_accuracy"]
    assert report["reprojection_px"]["model"] > 3 * report["reprojection_px"]["each_view_alone"]
    rotation_deg, translation_mm = pose_error(np.array(report["T_ee_camera"]), T_EE_CAMERA)
    bound = report["uncertainty"]
    assert rotation_deg < bound["rotation_deg"] and translation_mm < bound["translation_mm"], report["uncertainty"]
    # a chessboard's corners are saddle points: the refinement estimates no detector offset along their diagonals
    from armstrong.calibration import eye_in_hand as eih
    from armstrong.calibration.importers import virtual_samples

    data = read_visp(folder)
    assert not data.apparent_scale
    refined = eih.refine(virtual_samples(data), apparent_scale=False)[0]
    assert np.array_equal(report["estimates"]["refined"], refined)


def test_a_folder_without_its_files_says_which_is_missing(tmp_path):
    with pytest.raises(CalibrationFileError, match="camera XML"):
        read_visp(tmp_path)
    write_camera_xml(tmp_path / "franka_camera.xml", INTR)
    with pytest.raises(CalibrationFileError, match="chessboard-data.txt"):
        read_visp(tmp_path)
    (tmp_path / "chessboard-data.txt").write_text("Chessboard\n9 x 6\nsquare size: 0.0236 m\n")
    with pytest.raises(CalibrationFileError, match="at least 3"):
        read_visp(tmp_path)


def _tag_image(T_camera_tag: np.ndarray, tag_id: int, size_mm: float) -> np.ndarray:
    """A 36h11 tag (x right, y down, its outer black edge ``size_mm``) on a white plate, seen at ``T_camera_tag``."""
    import cv2

    from armstrong.sim.tag_image import tag_bits

    bits = np.pad(tag_bits(tag_id), 2, constant_values=1)  # a white quiet zone of two cells
    cell_px, cell_mm = 20, size_mm / 8.0
    texture = cv2.resize(
        (bits * 235 + 10).astype(np.uint8), None, fx=cell_px, fy=cell_px, interpolation=cv2.INTER_NEAREST
    )
    to_mm = np.array([[cell_mm / cell_px, 0, -6 * cell_mm], [0, cell_mm / cell_px, -6 * cell_mm], [0, 0, 1]])
    H = INTR.K @ np.column_stack([T_camera_tag[:3, 0], T_camera_tag[:3, 1], T_camera_tag[:3, 3]]) @ to_mm
    grey = cv2.warpPerspective(texture, H, (640, 480), flags=cv2.INTER_AREA, borderValue=90)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


def test_a_visp_eye_to_hand_folder_finds_the_tag_whatever_its_id_and_solves_rMc(tmp_path):
    from armstrong.calibration.recording import write_png

    folder = tmp_path / "data-eye-to-hand"
    folder.mkdir()
    write_camera_xml(folder / "franka_camera.xml", INTR)
    (folder / "apriltag-data.txt").write_text("36h11 Ariltag\nsize: 0.048 m\n")
    T_base_camera = make_transform(rot_x(-np.pi / 2) @ rot_y(-np.pi / 2), [950.0, -50.0, 480.0])
    T_ee_tag = make_transform(rot_y(np.pi / 2), [22.0, -5.0, -55.0])
    rng = np.random.default_rng(3)
    for n in range(1, 9):
        R = rot_x(rng.uniform(-0.5, 0.5)) @ rot_y(rng.uniform(-0.5, 0.5)) @ rot_z(rng.uniform(-0.8, 0.8))
        T_camera_tag = make_transform(R, [rng.uniform(-40, 40), rng.uniform(-30, 30), rng.uniform(280, 360)])
        write_png(folder / f"franka_image-{n}.png", _tag_image(T_camera_tag, 10, 48.0))
        write_pose_vector(folder / f"franka_pose_rPe_{n}.yaml", T_base_camera @ T_camera_tag @ invert(T_ee_tag))
    data = read_visp(folder)
    assert data.configuration == "eye_to_hand" and len(data.T_base_ee) == 8
    assert data.apparent_scale  # the tag's own corners, found from its edges
    report = calibrate_recording(folder, format="visp", eye_in_hand=False)
    rotation_deg, translation_mm = pose_error(np.array(report["T_base_camera"]), T_base_camera)
    assert rotation_deg < 0.5 and translation_mm < 3.0, (rotation_deg, translation_mm)
    r_tag, t_tag = pose_error(np.array(report["T_ee_tag"]), T_ee_tag)
    assert r_tag < 0.5 and t_tag < 3.0, (r_tag, t_tag)
    with pytest.raises(Exception, match="eye-to-hand session"):
        calibrate_recording(folder, format="visp", eye_in_hand=True)


def _rows(T: np.ndarray) -> str:
    return "\n".join(" ".join(f"{v:.9f}" for v in row) for row in T)


def test_opencv_s_text_files_read_as_its_test_reads_them(tmp_path):
    views = _views(12, 9)
    T_base_ee = [T_BASE_BOARD @ invert(C) @ invert(T_EE_CAMERA) for C in views]
    # robot_cali.txt holds base2gripper (T_ee_base), a blank line between matrices
    (tmp_path / "robot_cali.txt").write_text(
        f"{len(views)}\n" + "\n\n".join(_rows(invert(T)) for T in T_base_ee) + "\n\n"
    )
    K = " ".join(f"{v:g}" for v in INTR.K.ravel())
    lines = [
        f"image{i}.png  {K} "
        + " ".join(f"{v:.9f}" for v in C[:3, :3].ravel())
        + " "
        + " ".join(f"{v:.9f}" for v in C[:3, 3])
        + " -0.22 0.16 0.0001 0.0009 -0.01 0 0 0 "
        for i, C in enumerate(views)
    ]
    (tmp_path / "cali.txt").write_text(f"{len(views)}\n" + "\n".join(lines) + "\n")
    (tmp_path / "rwhe_AA_RPI").mkdir()
    (tmp_path / "rwhe_AA_RPI" / "transformations.txt").write_text(
        "X\n" + _rows(np.eye(4)) + "\nZ\n0\n" + _rows(invert(T_EE_CAMERA)) + "\n"
    )
    data = read_opencv(tmp_path)
    assert np.allclose(data.published["T_ee_camera"], T_EE_CAMERA, atol=1e-6)
    assert np.allclose(data.T_base_ee[3], T_base_ee[3], atol=1e-5)
    report = calibrate_recording(tmp_path, format="opencv", out=tmp_path / "cal.json")
    assert max(pose_error(np.array(report["T_ee_camera"]), T_EE_CAMERA)) < 1e-3
    (tmp_path / "cali.txt").write_text("3\nimage0.png 1 2 3\n")
    with pytest.raises(CalibrationFileError, match="pair up"):
        read_opencv(tmp_path)


@settings(max_examples=80, deadline=None)
@given(st.text(max_size=200), st.text(max_size=200))
@example("INF", "")  # a count of infinity (OverflowError before)
@example("0", "0")  # no poses and no images (a TypeError on the intrinsics before)
def test_any_text_in_opencv_s_files_is_read_or_refused_with_a_reason(tmp_path_factory, robot, camera):
    folder = tmp_path_factory.mktemp("opencv")
    (folder / "robot_cali.txt").write_text(robot, encoding="utf-8")
    (folder / "cali.txt").write_text(camera, encoding="utf-8")
    with pytest.raises(CalibrationFileError):
        read_opencv(folder)  # no text this short holds 3 rigid poses and their images


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(["px", "py", "u0", "v0", "kud", "image_width"]),
    st.one_of(st.sampled_from(["-", "x", "1e400", "nan", ".5"]), st.text(max_size=12)),
)
def test_a_camera_xml_with_a_bad_figure_names_it(tmp_path_factory, field, value):
    # the value is put before the figure there: "-" makes px negative, "x" makes it no number
    from xml.sax.saxutils import escape

    path = tmp_path_factory.mktemp("xml") / "camera.xml"
    path.write_text(VISP_XML.replace(f"<{field}>", f"<{field}>{escape(value)}", 1), encoding="utf-8")
    try:
        intr = read_camera_xml(path)
    except CalibrationFileError as exc:
        assert str(exc)
    else:
        assert intr.fx > 0
