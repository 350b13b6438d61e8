"""Your exercises for the ArmStrong hand-eye calibration workshop.

Fill in each function, in notebook order: replace its ``raise NotImplementedError(...)`` line.
Each docstring says what goes in and comes out (shapes, frames, units); the notebook named in
the TODO explains the idea and has a check cell; ``armstrong check`` runs the public tests.

Conventions: ``T_a_b`` is the pose of frame ``b`` in frame ``a`` (a 4x4 NumPy array of
float64); translations in millimetres; the Dobot reports angles in degrees. The workshop's
slides write ``T_base_to_ee`` for what the kit calls ``T_base_ee`` (and ``T_ee_to_tag`` for
``T_ee_tag``, ...): the same matrix, the pose of ``ee`` in ``base``.

Use NumPy only: the grader runs this file with nothing else of the kit available.
"""

import numpy as np  # noqa: F401  (you will need it)


def rotation_x(angle_deg):
    """Notebook 01: the rotation about the x axis by ``angle_deg`` degrees, ``R_x``.

    It turns y towards z (counter-clockwise seen from +x, the right-hand rule). Any angle
    works; 360 deg is the identity again. Notebook 01 builds it column by column in folded
    hints.

    Parameters
    ----------
    angle_deg : float
        The angle in **degrees** (convert it to radians for ``np.cos`` / ``np.sin``).

    Returns
    -------
    numpy.ndarray of float64, shape (3, 3)
        ``R_x``.

    Examples
    --------
    >>> rotation_x(90).round(6) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    raise NotImplementedError("TODO (notebook 01): R_x from angle_deg (degrees -> radians first)")


def rotation_y(angle_deg):
    """Notebook 01: the rotation about the y axis by ``angle_deg`` degrees, ``R_y``.

    It turns z towards x (counter-clockwise seen from +y). Mind where the minus sign sits:
    the example below shows it.

    Parameters
    ----------
    angle_deg : float
        The angle in **degrees**.

    Returns
    -------
    numpy.ndarray of float64, shape (3, 3)
        ``R_y``.

    Examples
    --------
    >>> rotation_y(90).round(6) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  1.,  0.],
           [-1.,  0.,  0.]])
    """
    raise NotImplementedError("TODO (notebook 01): R_y from angle_deg (mind where the minus sign goes)")


def rotation_z(angle_deg):
    """Notebook 01: the rotation about the z axis by ``angle_deg`` degrees, ``R_z``.

    It turns x towards y (counter-clockwise seen from above, +z). The Dobot's ``r`` is such
    an angle.

    Parameters
    ----------
    angle_deg : float
        The angle in **degrees**.

    Returns
    -------
    numpy.ndarray of float64, shape (3, 3)
        ``R_z``.

    Examples
    --------
    >>> rotation_z(90).round(6) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    raise NotImplementedError("TODO (notebook 01): R_z from angle_deg")


def build_transform(R, t_mm):
    """Notebook 02: the 4x4 homogeneous transform ``[[R, t], [0, 0, 0, 1]]``.

    Read as a pose, ``T_a_b`` says where frame b is in frame a: the columns of ``R`` are b's
    axes written in a's coordinates, ``t_mm`` is b's origin in a. Read as a mapping, it takes
    a point's coordinates in b to its coordinates in a.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        The rotation (used as given, not checked).
    t_mm : array_like, shape (3,) or (3, 1)
        The translation, in mm.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T`` with ``T[:3, :3] = R``, ``T[:3, 3] = t_mm`` and bottom row ``[0, 0, 0, 1]``.

    Examples
    --------
    >>> build_transform(np.eye(3), [10, 20, 30])
    array([[ 1.,  0.,  0., 10.],
           [ 0.,  1.,  0., 20.],
           [ 0.,  0.,  1., 30.],
           [ 0.,  0.,  0.,  1.]])
    """
    raise NotImplementedError("TODO (notebook 02): the 4x4 T from R and t_mm (the block form above)")


def compose(T_a_b, T_b_c):
    """Notebook 02: chain two transforms into ``T_a_c``, the pose of c in a (the inner names cancel).

    Parameters
    ----------
    T_a_b : array_like, shape (4, 4)
        The pose of frame b in frame a (mm).
    T_b_c : array_like, shape (4, 4)
        The pose of frame c in frame b (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_a_c``, the pose of c in a (mm). The order of a matrix product matters.

    Examples
    --------
    >>> T_a_b = np.eye(4); T_a_b[:3, 3] = [100, 0, 0]
    >>> T_b_c = np.eye(4); T_b_c[:3, 3] = [0, 20, 0]
    >>> compose(T_a_b, T_b_c)[:3, 3]
    array([100.,  20.,   0.])
    """
    raise NotImplementedError("TODO (notebook 02): T_a_c from T_a_b and T_b_c")


def invert_transform(T_a_b):
    """Notebook 02: the inverse of a rigid transform, ``T_b_a``, in closed form.

    Write the closed form from the rotation and the translation (notebook 02's hints), not
    ``np.linalg.inv``: the checks tell them apart (rounded rotations) and count only yours.

    Parameters
    ----------
    T_a_b : array_like, shape (4, 4)
        A rigid transform (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_b_a`` (mm).

    Examples
    --------
    >>> T_a_b = np.eye(4); T_a_b[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]; T_a_b[:3, 3] = [100, 0, 0]
    >>> invert_transform(T_a_b)[:3, 3] + 0.0
    array([   0.,  100.,    0.])
    """
    raise NotImplementedError("TODO (notebook 02): T_b_a in closed form from R and t (the notebook's hints)")


def transform_point(T_a_b, p_b):
    """Notebook 02: a point's coordinates in frame b to its coordinates in frame a.

    Parameters
    ----------
    T_a_b : array_like, shape (4, 4)
        The pose of frame b in frame a (mm).
    p_b : array_like, shape (3,)
        One point in frame b (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (3,)
        ``p_a`` in mm.

    Examples
    --------
    >>> T_a_b = np.eye(4); T_a_b[:3, 3] = [100, 0, 0]
    >>> transform_point(T_a_b, [1, 2, 3])
    array([101.,   2.,   3.])
    """
    raise NotImplementedError("TODO (notebook 02): p_a from T_a_b and p_b")


def get_camera_to_tag(pose_R, pose_t):
    """The tag's pose in the camera frame, ``T_camera_tag``, from the AprilTag detector.

    Parameters
    ----------
    pose_R : array_like, shape (3, 3)
        ``detection.pose_R`` from pupil_apriltags: the tag's axes in camera coordinates
        (already ``R_camera_tag``: use it as it is).
    pose_t : array_like, shape (3, 1) or (3,)
        ``detection.pose_t`` from pupil_apriltags, in **metres**.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_camera_tag`` with its translation in **millimetres**.

    Examples
    --------
    >>> get_camera_to_tag(np.eye(3), [[0.01], [0.02], [0.4]])[:3, 3]
    array([ 10.,  20., 400.])
    """
    raise NotImplementedError("TODO (notebook 03): T_camera_tag from the detector's pose_R and pose_t (metres -> mm)")


def deproject_pixel(u, v, depth_mm, fx, fy, ppx, ppy):
    """A pixel and its depth to a point in the camera frame (pinhole model, no distortion).

    Notebook 03's hints derive it. Depth 0 (no reading) gives the camera's origin, no point
    of the scene: check the depth first. A NaN depth gives NaN coordinates.

    Parameters
    ----------
    u, v : float
        Pixel column and row (the image's x to the right, y down), in pixels.
    depth_mm : float
        Depth at the pixel: the point's z in the camera frame, already in **mm**.
    fx, fy, ppx, ppy : float
        The colour camera's intrinsics in pixels (``get_camera_intrinsics``).

    Returns
    -------
    numpy.ndarray of float64, shape (3,)
        ``p_camera`` in mm.

    Examples
    --------
    >>> deproject_pixel(420, 240, 500, 600, 600, 320, 240)
    array([ 83.33333333,   0.        , 500.        ])
    """
    raise NotImplementedError("TODO (notebook 03): p_camera from the pixel, its depth (mm) and the intrinsics")


def get_robot_base_to_ee(pose):
    """Practice 1: the end-effector's pose in the robot's base frame, ``T_base_ee``.

    The Dobot Magician's gripper always points down and its ee frame stays level: x ahead,
    z **up** (like the base's z), so the only rotation is ``r`` about z.

    Parameters
    ----------
    pose : Pose
        What ``dobot.get_pose()`` returns: ``pose.position.x``, ``.y``, ``.z`` in mm and
        ``pose.position.r`` in degrees.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_base_ee`` (mm).

    Examples
    --------
    >>> from armstrong.arm import Pose
    >>> get_robot_base_to_ee(Pose.from_xyzr(200, 0, 50, 90))[:3, 3]
    array([200.,   0.,  50.])
    """
    raise NotImplementedError("TODO (notebook 04): T_base_ee from the Dobot's pose (the notebook's hints)")


def get_gripper_to_tag():
    """Practice 2: the tag's pose in the end-effector frame, ``T_ee_tag``, from the mount drawing.

    The ee frame: x ahead along the gripper, z **up**. Measure your rig's mount, or read the
    drawing notebook 05 makes of it.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_ee_tag``, translation in mm.

    Examples
    --------
    >>> get_gripper_to_tag().shape
    (4, 4)
    """
    raise NotImplementedError("TODO (notebook 05): T_ee_tag from your rig's mount drawing (translation in mm)")


def get_robot_base_to_camera(T_base_to_ee, T_ee_to_tag, T_tag_to_camera):
    """The take-home exercise: the camera's pose in the base frame, ``T_base_camera``.

    Chain the three frames (notebook 06).

    Parameters
    ----------
    T_base_to_ee : array_like, shape (4, 4)
        ``T_base_ee`` from Practice 1 (mm).
    T_ee_to_tag : array_like, shape (4, 4)
        ``T_ee_tag`` from Practice 2 (mm).
    T_tag_to_camera : array_like, shape (4, 4)
        ``T_tag_camera``: the inverse of the detector's ``T_camera_tag`` (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_base_camera`` (mm).

    Examples
    --------
    >>> T_base_to_ee = np.eye(4); T_base_to_ee[:3, 3] = [200, 0, 50]
    >>> T_ee_to_tag = np.eye(4); T_ee_to_tag[:3, 3] = [0, 0, 100]
    >>> T_tag_to_camera = np.eye(4); T_tag_to_camera[:3, 3] = [0, 0, 300]
    >>> get_robot_base_to_camera(T_base_to_ee, T_ee_to_tag, T_tag_to_camera)[:3, 3]
    array([200.,   0., 450.])
    """
    raise NotImplementedError("TODO (notebook 06): T_base_camera from the three transforms")


def average_transforms(transforms):
    """The workshop's average: mean rotation angles and mean translation of many transforms.

    Read each rotation's roll-pitch-yaw angles (``R = R_z(rz) @ R_y(ry) @ R_x(rx)``), average
    them and the translations, build one transform from the means. Notebook 06's hints lead
    the way, and show where it fails (near +-180 deg; gimbal lock at ry = +-90 deg).

    Parameters
    ----------
    transforms : sequence of array_like, each shape (4, 4)
        Per-sample estimates of the same transform (mm); a list, or an array of shape (N, 4, 4).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        The averaged transform (mm). One transform averages to itself.

    Examples
    --------
    >>> A = np.eye(4); B = np.eye(4); B[:3, 3] = [10, 0, 0]
    >>> average_transforms([A, B])[:3, 3]
    array([5., 0., 0.])
    """
    raise NotImplementedError("TODO (notebook 06): the workshop's average (the notebook's hints go step by step)")


def average_transforms_properly(transforms):
    """Notebook 06, "fix the average": the mean of many transforms with a proper rotation mean.

    Averaging angles breaks where one wraps at +-180 deg (a camera looking straight down reads
    +179 and -179); a proper rotation mean never looks at angles (notebook 06's hints).

    Parameters
    ----------
    transforms : sequence of array_like, each shape (4, 4)
        Estimates of one transform, e.g. the camera's pose from each sample (mm), as a list or
        as one (N, 4, 4) array; N >= 1.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        Their average (mm): a proper rotation (det +1) with the mean translation.

    Examples
    --------
    >>> down = np.diag([1.0, -1.0, -1.0, 1.0])   # a camera looking straight down: roll 180 deg
    >>> T = average_transforms_properly([down, down])
    >>> bool(np.allclose(T, down))
    True
    """
    raise NotImplementedError("TODO (notebook 06): a rotation mean that never looks at angles; the mean translation")


def collect_calibration_samples(dobot, camera, poses, recording):
    """The workshop's data collection: visit each pose, photograph the tag, save the sample.

    What ``calibration_simplified`` needs is, for each pose, the arm's pose and the tag's pose
    *taken together*: the pose the arm reports once it has stopped there, and a photo taken
    after it stopped. A real camera keeps a few frames in its queue: right after a move, the
    first frame it hands out was taken while the arm was still moving.

    The devices (the same calls on the simulated and the real rig):

    - ``dobot.move_to(x, y, z, r)``: moves (mm, deg) and returns once the arm has stopped;
      it refuses unsafe targets;
    - ``dobot.get_pose()``: where the arm is (``pose.position.x`` ... mm, deg);
    - ``camera.process_frames()``: the next frame, ``(color_image, depth_image, color_frame,
      depth_frame)``, as in the slides;
    - ``camera.detect_tag(color_image)``: the AprilTag's detection in that image (``tag.pose_R``,
      ``tag.pose_t`` metres, ``tag.corners``), or ``None`` when it is not in view;
    - ``recording.save(i, pose, tag, color_image, depth_image)``: writes sample ``i`` (the
      pose's place in ``poses``) with its images; ``recording.skip(i, reason)`` notes a pose
      that gave none; ``recording.done`` is the set of places saved or skipped already (a
      collection that was interrupted and resumed skips those).

    Parameters
    ----------
    dobot : armstrong.dobot.Dobot
        The connected arm.
    camera : armstrong.calibration.collect.TagCamera
        The camera and the tag detector.
    poses : array_like, shape (N, 4)
        The poses to visit: ``x, y, z`` (mm), ``r`` (deg).
    recording : armstrong.calibration.recording.RecordingWriter
        Where the samples go (``armstrong calibrate`` reads it).

    Returns
    -------
    dict of str to float
        ``{"saved": ..., "skipped": ...}``: how many poses this call saved and skipped (poses
        done before the call count in neither).

    Examples
    --------
    >>> from armstrong.scripted_rig import rig_part
    >>> rig = {"id": "doctest", "poses": [[200, 0, 50, 0], [220, 30, 60, 20]], "hidden": [1]}
    >>> dobot, camera, recording = (rig_part({**rig, "part": p}) for p in ("dobot", "camera", "recording"))
    >>> collect_calibration_samples(dobot, camera, rig["poses"], recording)
    {'saved': 1, 'skipped': 1}
    """
    raise NotImplementedError("TODO (notebook 06): per pose, save a sample: its pose and photo from after the stop")


def calibration_simplified(poses, pose_Rs, pose_ts):
    """The slides' calibration: ``T_base_camera`` from many samples, with your own functions.

    With your own functions: one ``T_base_camera`` per sample (the arm's pose and the tag's,
    taken together), then their average. Notebook 06 runs it on the samples you collected.

    Parameters
    ----------
    poses : list of Pose, length N
        The Dobot's poses (``pose.position.x, .y, .z`` mm, ``.r`` deg), one per sample.
    pose_Rs : list of array_like, each shape (3, 3)
        The detector's ``pose_R`` for each sample.
    pose_ts : list of array_like, each shape (3, 1) or (3,)
        The detector's ``pose_t`` for each sample, in **metres**.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_base_camera`` (mm), the average over the N samples (N >= 1).

    Examples
    --------
    >>> from armstrong.arm import Pose
    >>> pose = Pose.from_xyzr(200, 0, 50, 0)
    >>> pose_R = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]   # a camera 350 mm above the tag, looking down
    >>> calibration_simplified([pose], [pose_R], [[[0.0], [0.0], [0.35]]])[:3, 3].round(3) + 0.0
    array([230.,   0., 553.])
    """
    raise NotImplementedError("TODO (notebook 06): one T_base_camera per sample, then their average")


def camera_to_base(T_base_to_camera, p_camera):
    """A point in the camera frame to the same point in the robot's base frame.

    Parameters
    ----------
    T_base_to_camera : array_like, shape (4, 4)
        ``T_base_camera`` from the calibration (mm).
    p_camera : array_like, shape (3,)
        **One** point in the camera frame (mm); for many points call it once per point.

    Returns
    -------
    numpy.ndarray of float64, shape (3,)
        ``p_base`` in mm.

    Examples
    --------
    >>> T = np.eye(4); T[:3, 3] = [100, 0, 400]
    >>> camera_to_base(T, [1, 2, 3])
    array([101.,   2., 403.])
    """
    raise NotImplementedError("TODO (notebook 07): map p_camera into the base frame with T_base_camera")


def click_and_go(u, v, depth_image, depth_scale, fx, fy, ppx, ppy, T_base_to_camera):
    """Notebook 07: the workshop's click-and-go program: a clicked pixel to the arm's two stops.

    The depth at the pixel, then your ``deproject_pixel`` and ``camera_to_base``; the arm stops
    first 40 mm straight above the target (so it never sweeps into the object), then on it.

    Parameters
    ----------
    u, v : float
        The clicked pixel's column and row (the nearest pixel's depth is read).
    depth_image : array_like, shape (H, W)
        The aligned depth image (``process_frames``), ``[row, column]``; 0 where there is none.
    depth_scale : float
        Metres per depth unit (``get_depth_scale(profile)``; 0.0001 on the D405).
    fx, fy, ppx, ppy : float
        The colour camera's intrinsics in pixels.
    T_base_to_camera : array_like, shape (4, 4)
        ``T_base_camera`` from your calibration (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (2, 3)
        The approach point and the target, in the base frame (mm).

    Raises ``ValueError`` where the depth is 0 (no reading: click elsewhere).

    Examples
    --------
    >>> depth = np.full((480, 640), 5000)   # 0.5 m everywhere
    >>> T = np.eye(4); T[:3, 3] = [100, 0, 400]
    >>> click_and_go(320, 240, depth, 0.0001, 600, 600, 320, 240, T)
    array([[100.,   0., 940.],
           [100.,   0., 900.]])
    """
    raise NotImplementedError("TODO (notebook 07): the depth at the pixel, then your two functions, then the two stops")


def solve_three_pose_eye_in_hand(T_base_ee_list, T_camera_marker_list):
    """Eye-in-hand calibration from three poses: the camera's mount on the flange, ``T_ee_camera``.

    A camera on the flange sees a marker fixed on the table; the marker's pose in the base
    is the same at every pose. From that, AX = XB with ``X = T_ee_camera``, solved in closed
    form: first the rotation, then the translation. Notebook 09 derives it, and its folded
    hints go step by step.

    Parameters
    ----------
    T_base_ee_list : sequence of 3 array_like, each shape (4, 4)
        The flange poses ``T_base_ee`` (mm), from ``get_coords()``; the flange must turn about
        two different axes between them (rotations below 150 degrees).
    T_camera_marker_list : sequence of 3 array_like, each shape (4, 4)
        The marker's pose in the camera frame at those moments (mm).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_ee_camera`` (mm): the camera's pose in the flange frame.

    Examples
    --------
    >>> def turn(axis, a):   # a rotation about x (axis 0) or y (axis 1), radians
    ...     c, s = np.cos(a), np.sin(a)
    ...     about_x = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    ...     R = about_x if axis == 0 else np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    ...     T = np.eye(4); T[:3, :3] = R
    ...     return T
    >>> X = turn(1, 0.2); X[:3, 3] = [-20, 0, 60]
    >>> marker = turn(0, np.pi); marker[:3, 3] = [250, -80, 0]
    >>> E = [turn(0, np.pi) @ turn(0, a) @ turn(1, b) for a, b in [(0, 0), (0.3, 0), (0, 0.3)]]
    >>> for e in E:
    ...     e[:3, 3] = [230, -80, 250]
    >>> C = [np.linalg.inv(e @ X) @ marker for e in E]
    >>> np.allclose(solve_three_pose_eye_in_hand(E, C), X)
    True
    """
    raise NotImplementedError("TODO (notebook 09): the rotation, then the translation (the notebook's hints)")


def fit_pseudo_inverse(p_from, p_to):
    """The affine 4x4 ``M`` that best maps points ``p_from`` onto ``p_to``, by the pseudo-inverse.

    The methods article's equation [2]: the least-squares fit over all affine maps, with no
    rigidity constraint, so ``M[:3, :3]`` may scale and shear (it is not a rotation).
    Notebook 10's folded hints go step by step.

    Parameters
    ----------
    p_from : array_like, shape (N, 3)
        The points in the first frame (e.g. the camera's, ``p_camera``), mm. N >= 4, not all
        on one plane (else the fit is not unique).
    p_to : array_like, shape (N, 3)
        The same points in the second frame (e.g. the arm's, ``p_base``), mm, same order.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``M`` with bottom row ``[0, 0, 0, 1]``: ``p_to ~ M[:3, :3] @ p_from + M[:3, 3]``.

    Examples
    --------
    >>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [1, 1, 1]])
    >>> fit_pseudo_inverse(p, 2 * p + [10, 0, 0]).round(6) + 0.0
    array([[ 2.,  0.,  0., 10.],
           [ 0.,  2.,  0.,  0.],
           [ 0.,  0.,  2.,  0.],
           [ 0.,  0.,  0.,  1.]])
    """
    raise NotImplementedError("TODO (notebook 10): the least-squares affine map (the notebook's hints)")


def fit_rigid_svd(p_from, p_to):
    """The rigid ``T`` (rotation and translation) that best maps points ``p_from`` onto ``p_to``.

    Arun, Huang and Blostein (1987), the SVD method: the least-squares fit over rotations
    (never a reflection) and translations. Notebook 10's folded hints go step by step.

    Parameters
    ----------
    p_from : array_like, shape (N, 3)
        The points in the first frame (e.g. ``p_camera``), mm. N >= 3, not all on one line.
    p_to : array_like, shape (N, 3)
        The same points in the second frame (e.g. ``p_base``), mm, same order.

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        ``T_to_from``: ``p_to ~ R @ p_from + t``, with ``R`` a rotation (determinant +1).

    Examples
    --------
    >>> p = np.array([[0, 0, 0], [100, 0, 0], [0, 50, 0], [0, 0, 20.0]])
    >>> R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])   # 90 degrees about z
    >>> fit_rigid_svd(p, p @ R.T + [10, 0, 5]).round(6) + 0.0
    array([[ 0., -1.,  0., 10.],
           [ 1.,  0.,  0.,  0.],
           [ 0.,  0.,  1.,  5.],
           [ 0.,  0.,  0.,  1.]])
    """
    raise NotImplementedError("TODO (notebook 10): the least-squares rotation and translation (the notebook's hints)")


def error_statistics(p_measured, p_predicted):
    """How far a calibration's predictions land from the measured points (validation points, mm).

    With the error vectors ``d_i = p_predicted_i - p_measured_i``:

    - ``systematic_mm``: the length of the mean error vector (what a better calibration removes);
    - ``random_mm``: the root-mean-square distance of the error vectors from their mean, over the
      N points, not N - 1 (the noise no calibration removes);
    - ``rms_mm``: the root-mean-square length of the error vectors;
    - ``max_mm``: the longest error vector's length.

    The three are tied together: ``rms_mm ** 2 == systematic_mm ** 2 + random_mm ** 2``.

    Parameters
    ----------
    p_measured : array_like, shape (N, 3)
        Where the points really are (the arm touched them), mm. N >= 1.
    p_predicted : array_like, shape (N, 3)
        Where the camera and the calibration put them, mm, same order.

    Returns
    -------
    dict of str to float
        ``{"systematic_mm": ..., "random_mm": ..., "rms_mm": ..., "max_mm": ...}``.

    Examples
    --------
    >>> stats = error_statistics([[0, 0, 0], [10, 0, 0]], [[1, 0, 0], [13, 0, 0]])
    >>> {k: round(v, 3) for k, v in stats.items()}
    {'systematic_mm': 2.0, 'random_mm': 1.0, 'rms_mm': 2.236, 'max_mm': 3.0}
    >>> four_ways = [[3, 0, 0], [-3, 0, 0], [0, 3, 0], [0, -3, 0]]  # 3 mm off in four directions
    >>> {k: round(v, 3) for k, v in error_statistics(np.zeros((4, 3)), four_ways).items()}
    {'systematic_mm': 0.0, 'random_mm': 3.0, 'rms_mm': 3.0, 'max_mm': 3.0}
    """
    raise NotImplementedError("TODO (notebook 12): the error vectors, then the four figures the docstring defines")
