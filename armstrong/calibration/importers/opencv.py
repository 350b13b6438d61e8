"""OpenCV's ``robot_world_hand_eye_calibration`` test data: Tabb and Ahmad's real poses, as text (``--format opencv``).

The files (opencv_extra ``testdata/cv/robot_world_hand_eye_calibration``; read as OpenCV's
``modules/calib3d/test/test_calibration_hand_eye.cpp`` ``loadDataset`` reads them; the data are
Tabb, A. (2017), "Data from: Solving the Robot-World Hand-Eye(s) Calibration Problem with
Iterative Methods", Ag Data Commons):

- ``robot_cali.txt``: the count N, then N row-major 4x4 matrices, each "the pose of the robot
  base in the robot hand frame" (OpenCV's ``base2gripper``: ``T_ee_base``, mm);
- ``cali.txt``: the count N, then one line per image: its name, the camera matrix (9 numbers),
  the chessboard's rotation (9) and translation (3, mm) in the camera (``target2cam``:
  ``T_camera_target``), then 5 + 3 distortion coefficients;
- ``rwhe_AA_RPI/transformations.txt`` (optional): the authors' answer, ``X`` (``wTb``) then
  ``Z`` (a camera number, then ``cTg``: ``T_camera_ee``).

The camera rides on the robot's hand and looks at a fixed chessboard: eye-in-hand, with
``T_ee_camera = inv(cTg)``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from armstrong.calibration.importers import Imported
from armstrong.camera import Intrinsics
from armstrong.errors import CalibrationFileError, TransformError
from armstrong.transforms import as_transform, invert, make_transform

__all__ = ["read_opencv"]

#: The chessboard of Tabb's data set 1 (``calibration_object.txt``: 8 x 6 squares of 28.5 mm).
DATASET1_SPAN_MM = 7 * 28.5


def _numbers(path: Path) -> list[str]:
    if not path.is_file():
        raise CalibrationFileError(
            f"no {path.name} in {path.parent}: OpenCV's test data has robot_cali.txt and cali.txt"
        )
    return path.read_text(encoding="utf-8", errors="replace").split()


def _matrix(values: list[str], where: str) -> np.ndarray:
    try:
        return as_transform(np.array(values, dtype=float).reshape(4, 4), where)
    except (ValueError, TransformError) as exc:
        raise CalibrationFileError(f"{where}: not a rigid 4x4 ({exc})") from None


def read_opencv(folder: str | os.PathLike[str], *, span_mm: float = DATASET1_SPAN_MM) -> Imported:
    """Read ``robot_cali.txt`` and ``cali.txt`` (and the authors' answer where present).

    Parameters
    ----------
    folder : path-like
    span_mm : float
        The chessboard's span: the size of the virtual square the refinement weighs each pose by.

    Raises
    ------
    CalibrationFileError
        A missing file, counts that disagree, a matrix that is not rigid (saying which).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> rows = lambda T: "\\n".join(" ".join(f"{v:.6f}" for v in row) for row in T)
    >>> Ts = [make_transform(None, [0.0, 10.0 * i, 0.0]) for i in range(3)]
    >>> _ = (folder / "robot_cali.txt").write_text("3\\n" + "\\n\\n".join(rows(T) for T in Ts) + "\\n")
    >>> line = "img.png 1000 0 320 0 1000 240 0 0 1 1 0 0 0 1 0 0 0 1 0 0 2000 0 0 0 0 0 0 0 0"
    >>> _ = (folder / "cali.txt").write_text("3\\n" + "\\n".join([line] * 3) + "\\n")
    >>> data = read_opencv(folder)
    >>> data.configuration, data.T_base_ee[1][:3, 3], float(data.T_camera_target[0][2, 3])
    ('eye_in_hand', array([  0., -10.,   0.]), 2000.0)
    """
    folder = Path(folder)
    try:
        return _read(folder, span_mm)
    except (ValueError, IndexError, OverflowError) as exc:  # not a number, a file cut short, a count of "inf"
        raise CalibrationFileError(f"{folder}: the text files are not OpenCV's layout ({exc})") from None


def _read(folder: Path, span_mm: float) -> Imported:
    robot = _numbers(folder / "robot_cali.txt")
    count = int(float(robot[0]))
    if count < 3:
        raise CalibrationFileError(
            f"{folder / 'robot_cali.txt'} announces {count} poses: a calibration needs 3 or more"
        )
    if len(robot) - 1 < 16 * count:
        raise CalibrationFileError(f"{folder / 'robot_cali.txt'} announces {count} poses but holds fewer")
    T_ee_base = [_matrix(robot[1 + 16 * i : 17 + 16 * i], f"robot_cali.txt pose {i}") for i in range(count)]
    camera = _numbers(folder / "cali.txt")
    lines = int(float(camera[0]))
    fields = camera[1:]
    if lines != count or len(fields) < 30 * lines:
        raise CalibrationFileError(f"cali.txt has {lines} images, robot_cali.txt {count} poses: they must pair up")
    C, K = [], None
    for i in range(lines):
        row = fields[30 * i : 30 * (i + 1)]
        K = np.array(row[1:10], dtype=float).reshape(3, 3)
        R = np.array(row[10:19], dtype=float).reshape(3, 3)
        try:
            C.append(make_transform(R, np.array(row[19:22], dtype=float)))
        except TransformError as exc:
            raise CalibrationFileError(f"cali.txt image {row[0]}: its rotation is not one ({exc})") from None
    intrinsics = Intrinsics(640, 480, K[0, 0], K[1, 1], K[0, 2], K[1, 2])  # poses only: the size is not used
    published = {}
    answer = folder / "rwhe_AA_RPI" / "transformations.txt"
    if answer.is_file():
        words = answer.read_text(encoding="utf-8").split()
        # "X" 16 numbers, "Z" camera-number 16 numbers
        T_camera_ee = _matrix(words[19:35], "transformations.txt Z")
        published["T_ee_camera"] = invert(T_camera_ee)
    return Imported(
        "eye_in_hand",
        [invert(T) for T in T_ee_base],
        C,
        intrinsics,
        float(span_mm),
        published=published,
        source=f"OpenCV robot_world_hand_eye_calibration {folder}",
        target_centre_mm=np.array([3.5 * 28.5, 2.5 * 28.5, 0.0]),
    )
