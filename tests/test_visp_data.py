"""ViSP's real eye-in-hand recording (Franka, 9x6 chessboard, 8 views), read where the shared copy is.

The data are GPL test data (``../shared/data/visp-eye-in-hand/README.md``): read from there, never
copied into the repository; without the folder these tests skip and say why. ViSP's published answer
is the README's (its tutorial ``tutorial-calibration-extrinsic-eye-in-hand``): eMc and rMo as
``vpPoseVector`` (metres, θu radians) and its mean residual 0.456 deg, 5.41 mm.
"""

from pathlib import Path

import numpy as np
import pytest

from armstrong.calibration.importers.visp import read_visp
from armstrong.jobs.calibrate import calibrate_recording
from armstrong.transforms import make_transform, pose_error, rotation_from_axis_angle

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "visp-eye-in-hand"
pytestmark = pytest.mark.skipif(
    not (DATA / "franka_camera.xml").is_file(),
    reason=f"ViSP's eye-in-hand recording is not at {DATA} (GPL test data, never shipped with the kit)",
)


def _pose_vector(values):
    return make_transform(rotation_from_axis_angle(np.array(values[3:])), np.array(values[:3]) * 1000.0)


#: ViSP's published answer (the shared README, from ViSP's tutorial).
VISP_eMc = _pose_vector([0.05771519632, -0.03392488515, -0.04227690244, 0.001783530191, 0.009173747947, 1.581782359])
VISP_rMo = _pose_vector([0.5364858483, 0.123945742, 0.09155742609, 2.22636085, -2.213916548, 0.02071766945])


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("visp") / "calibration.json"
    return calibrate_recording(DATA, format="visp", eye_in_hand=True, out=out)


def test_every_view_s_chessboard_is_found_and_fits_to_half_a_pixel():
    data = read_visp(DATA)
    assert len(data.T_base_ee) == 8 and len(data.corners_px[0]) == 54
    assert max(data.corner_rms_px) < 0.7, data.corner_rms_px  # the detector and the factory intrinsics


def test_T_ee_camera_lands_within_a_few_mm_and_a_degree_of_visp_s_with_an_honest_bound(report):
    rotation_deg, translation_mm = pose_error(np.array(report["T_ee_camera"]), VISP_eMc)
    assert rotation_deg < 1.0 and translation_mm < 3.0, (rotation_deg, translation_mm)
    bound = report["uncertainty"]
    # ViSP's answer lies inside the 95 % bound, and the bound is not vacuous (a few mm, about a degree)
    assert rotation_deg < bound["rotation_deg"] < 3.0 and translation_mm < bound["translation_mm"] < 15.0, bound
    # the refinement on the corners, by its own weights, lands inside the bound around ViSP's answer too; with a
    # detector offset along the diagonals (which a chessboard's saddle points do not have) it was 11.4 mm off
    r_refined, t_refined = pose_error(np.array(report["estimates"]["refined"]), VISP_eMc)
    assert r_refined < bound["rotation_deg"] and t_refined < bound["translation_mm"], (r_refined, t_refined)


def test_the_chessboard_frame_is_visp_s_so_rMo_compares(report):
    rotation_deg, translation_mm = pose_error(np.array(report["T_base_target"]), VISP_rMo)
    assert rotation_deg < 1.0 and translation_mm < 5.0, (rotation_deg, translation_mm)


def test_the_corner_residual_is_explained_by_the_arm_s_poses(report):
    px = report["reprojection_px"]
    assert px["each_view_alone"] < 0.7 < 3.0 < px["model"], px  # each view fits; the hand-eye chain does not
    assert [v["code"] for v in report["verdict"]] == ["arm_accuracy"]
    # the views disagree about as much as ViSP's own residual says (0.456 deg, 5.41 mm mean)
    rotation_rms = np.sqrt(np.mean(np.square(report["residuals"]["rotation_deg"])))
    translation_rms = np.sqrt(np.mean(np.square(report["residuals"]["translation_mm"])))
    assert 0.2 < rotation_rms < 1.0 and 2.5 < translation_rms < 10.0, (rotation_rms, translation_rms)
