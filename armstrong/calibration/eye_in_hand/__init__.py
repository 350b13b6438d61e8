"""Eye-in-hand calibration of ``T_ee_camera``: a camera on the flange, a marker fixed on the table.

Every pose ``i`` gives ``T_base_ee_i @ T_ee_camera @ T_camera_marker_i = T_base_marker`` (the
marker does not move). The solvers, on the same :class:`Samples`:

- ``three_pose``: the closed form from three poses: notebook 09's exercise ``solve_three_pose_eye_in_hand``
  as the exercises' file has it (:func:`armstrong.exercises.load`: the student's own, or the reference
  with ``ARMSTRONG_UTILS=solutions``), on poses :func:`armstrong.methods.axxb.three_poses` checked;
  :func:`solve_all` leaves it out until it is written;
- ``least_squares``: its generalisation to every pair of poses (Park and Martin,
  :func:`armstrong.methods.axxb.eye_in_hand`);
- ``opencv_tsai``, ``opencv_park``, ``opencv_horaud``, ``opencv_andreff``, ``opencv_daniilidis``:
  ``cv2.calibrateHandEye`` with eye-in-hand's arguments (gripper->base = ``T_base_ee``,
  target->camera = ``T_camera_marker``; it returns camera->gripper = ``T_ee_camera``);
- ``robot_world_shah``, ``robot_world_li``: ``cv2.calibrateRobotWorldHandEye`` (world = the
  marker: world->camera = ``T_camera_marker``, base->gripper = ``inv(T_base_ee)``; it returns
  gripper->camera = ``T_camera_ee``, inverted here);
- ``refined``: Levenberg-Marquardt on the corners' reprojection error over ``T_ee_camera`` and
  ``T_base_marker`` together, started from every closed form, then weighted by the corner
  noise the fit shows (:mod:`armstrong.calibration.noise`): the maximum-likelihood estimate
  when the corners carry the noise, so it approaches :func:`cramer_rao_bound`.

Detections are averaged per pose as the article does (it averages 30 STag detections): the
corners of every frame at a pose are averaged, then one solvePnP gives that pose's marker.

Two bounds, named for what they are. :func:`cramer_rao_bound` is the Cramér-Rao bound where the
noise is *known* (synthetic samples: Gaussian frame noise ``noise_px`` and per-pose bias
``bias_px``). :func:`bounds` is what a real session can have: the least-squares covariance at the
noise the data show (the frame noise from the scatter of each pose's frames; the per-pose bias and
the flange's pose error fitted to what the fit leaves on their means; averaging ``k`` frames
divides only the first by ``k``: the bias is the same in every frame of a pose), with the marker's
apparent scale as a 13th unknown (every pose's corners sit out along their diagonals by a share of
their distance from the marker's centre), plus the bias the camera's intrinsics cause at the lab's
tolerances.

The package, one module per concept: :mod:`.samples` (a session's data), :mod:`.planning` (views
whose motions' axes are spread), :mod:`.collection` (detect, average, visit), :mod:`.solvers` (the
methods above), :mod:`.model` (the corners' prediction and noise the refinement and the bounds
share), :mod:`.bounds`, :mod:`.views` (the demo's and ``armstrong calibrate``'s call on a kit
session) and :mod:`.imported` (another tool's recording). The names below are the ones notebooks,
jobs and tests use as ``eih.<name>``.
"""

from armstrong.calibration.eye_in_hand.bounds import INTRINSICS, bounds, cramer_rao_bound
from armstrong.calibration.eye_in_hand.collection import collect, collect_samples, detect_marker, measure_marker
from armstrong.calibration.eye_in_hand.model import SCALE_PRIOR, corner_noise, corner_noise_px
from armstrong.calibration.eye_in_hand.planning import (
    MIN_SECOND_AXIS_DEG,
    MIN_TURN_DEG,
    motion_spread,
    plan_views,
    view_poses,
)
from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.calibration.eye_in_hand.solvers import (
    MAX_MOUNT_OFFSET_MM,
    METHODS,
    OPENCV_METHODS,
    method_errors,
    refine,
    solve,
    solve_all,
)

__all__ = [
    "Samples",
    "OPENCV_METHODS",
    "METHODS",
    "MAX_MOUNT_OFFSET_MM",
    "INTRINSICS",
    "SCALE_PRIOR",
    "MIN_TURN_DEG",
    "MIN_SECOND_AXIS_DEG",
    "motion_spread",
    "view_poses",
    "plan_views",
    "detect_marker",
    "measure_marker",
    "collect",
    "collect_samples",
    "solve",
    "solve_all",
    "refine",
    "method_errors",
    "corner_noise",
    "corner_noise_px",
    "cramer_rao_bound",
    "bounds",
]
