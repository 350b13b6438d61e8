"""The corner-noise split (armstrong.calibration.noise): properties that hold for any detections."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from armstrong.calibration.noise import (
    CornerNoise,
    corner_covariances,
    corner_whiteners,
    fit_pose_noise,
    split_corner_noise,
)

SQUARE = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [0.0, 40.0]])


@st.composite
def sessions(draw):
    n = draw(st.integers(2, 8))
    counts = draw(st.lists(st.integers(1, 5), min_size=n, max_size=n))
    seed = draw(st.integers(0, 2**32 - 1))
    frame, bias = draw(st.floats(0.0, 2.0)), draw(st.floats(0.0, 2.0))
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0.0, bias, (n, 4, 2))
    frames = [
        SQUARE + 100.0 * i + o + rng.normal(0.0, frame, (k, 4, 2))
        for i, (o, k) in enumerate(zip(offsets, counts, strict=True))
    ]
    residuals = np.array([f.mean(axis=0) - (SQUARE + 100.0 * i) for i, f in enumerate(frames)])
    return frames, residuals


@given(sessions(), st.floats(0.1, 10.0))
@settings(max_examples=60, deadline=None)
def test_the_split_is_finite_non_negative_and_scales_with_the_pixels(session, scale):
    frames, residuals = session
    noise = split_corner_noise(frames, residuals, 0)
    assert all(b >= 0 and np.isfinite(b) for b in noise.bias_px)
    if any(len(f) > 1 for f in frames):
        assert all(v >= 0 and np.isfinite(v) for v in noise.frame_px)
    else:  # one frame per pose: the frame noise cannot be told from the bias
        assert np.all(np.isnan(noise.frame_px))
    # the pose-level variance is never less than the residuals show (nothing is lost in the split)
    total = np.mean(residuals**2)
    assert noise.pose_px**2 >= min(total, np.mean(noise.pose_variance())) - 1e-9
    scaled = split_corner_noise([scale * f for f in frames], scale * residuals, 0)
    assert np.allclose(scaled.bias_px, scale * np.asarray(noise.bias_px), rtol=1e-6, atol=1e-9)


def test_a_pose_average_divides_only_the_frame_noise():
    noise = CornerNoise(frame_px=(0.3, 0.3), bias_px=(0.1, 0.1), frames=9)
    assert noise.pose_px == pytest.approx(np.hypot(0.1, 0.1))
    assert CornerNoise(frame_px=(0.3, 0.3), bias_px=(0.1, 0.1), frames=1).pose_px == pytest.approx(np.hypot(0.3, 0.1))


def test_the_whitener_inverts_the_corner_covariance_along_and_across_its_diagonal():
    W = corner_whiteners(SQUARE[None], [0.04, 0.01])
    d = np.array([1.0, 1.0]) / np.sqrt(2)  # the third corner's diagonal, from the centre
    covariance = 0.04 * np.outer(d, d) + 0.01 * (np.eye(2) - np.outer(d, d))
    assert np.allclose(W[0, 2].T @ W[0, 2], np.linalg.inv(covariance))


def _pose_session(rng, n, frame, bias, shift_mm, frames=4):
    """n poses of a 40 px square: the mean of ``frames`` frames, a per-pose bias, a shift of all four corners."""
    corners = SQUARE[None] + 60.0 * np.arange(n)[:, None, None]
    P = np.broadcast_to(np.tile(np.eye(2), (4, 1)), (n, 8, 2))  # 1 px per mm of shift
    bias_part = rng.normal(0.0, bias, (n, 8))
    frame_part = rng.normal(0.0, frame, (n, frames, 8)).mean(axis=1)
    shift = np.einsum("nij,nj->ni", P, rng.normal(0.0, shift_mm, (n, 2)))
    return corners, P, bias_part + frame_part + shift, np.full((n, 2), frame**2 / frames)


def test_the_likelihood_fit_tells_a_shift_of_the_whole_pose_from_the_corners_bias():
    rng = np.random.default_rng(5)
    corners, P, r, frame_share = _pose_session(rng, 400, frame=0.1, bias=0.2, shift_mm=0.3)
    variance, (arm,) = fit_pose_noise(r, corners, frame_share, [P])
    assert arm == pytest.approx(0.3, rel=0.15)
    # the bias fitted on top of the frame share: frame^2 / 4 is known and never fitted again
    assert np.sqrt(variance - frame_share).mean() == pytest.approx(0.2, rel=0.1)
    # a pose's bias is not divided by its frames: 40 frames leave the same bias
    corners, P, r, frame_share = _pose_session(rng, 400, frame=0.1, bias=0.2, shift_mm=0.3, frames=40)
    variance40, _ = fit_pose_noise(r, corners, frame_share, [P])
    assert np.sqrt(variance40).mean() == pytest.approx(0.2, rel=0.1)


@given(st.integers(0, 2**32 - 1), st.floats(0.2, 5.0))
@example(31367, 3.3828125)  # Nelder-Mead stalled at 2.2x the bias variance before the fit restarted it
@settings(max_examples=12, deadline=None)
def test_the_likelihood_fit_scales_with_the_pixels(seed, scale):
    rng = np.random.default_rng(seed)
    corners, P, r, frame_share = _pose_session(rng, 30, frame=0.1, bias=0.2, shift_mm=0.2)
    variance, sigmas = fit_pose_noise(r, corners, frame_share, [P], n_parameters=6)
    scaled, scaled_sigmas = fit_pose_noise(scale * r, corners, scale**2 * frame_share, [P], n_parameters=6)
    assert np.all(np.isfinite(variance)) and np.all(variance > 0) and np.all(sigmas >= 0)
    assert np.allclose(scaled, scale**2 * variance, rtol=0.05, atol=1e-6)
    assert np.allclose(scaled_sigmas, scale * sigmas, rtol=0.05, atol=1e-3)


def test_a_corners_covariance_blocks_are_along_and_across_its_diagonal():
    C = corner_covariances([SQUARE], [0.09, 0.01])[0]
    d = np.array([-1.0, -1.0]) / np.sqrt(2)  # the first corner's diagonal, from the centre
    assert d @ C[:2, :2] @ d == pytest.approx(0.09)
    assert np.array([-d[1], d[0]]) @ C[:2, :2] @ np.array([-d[1], d[0]]) == pytest.approx(0.01)
    assert np.all(C[:2, 2:] == 0)  # corners independent of one another


def test_the_likelihood_fit_survives_a_search_step_into_variances_no_cholesky_holds():
    """ed0b4ec: on the residuals of a rendered realistic eye-in-hand session (seed 713, 12 poses x 5
    frames, saved at the refined fit by ``bench_eye_in_hand.py``), Nelder-Mead stepped to an arm
    rotation of e^14 rad, where the pose term swamps the corners' in rounding and ``cholesky``
    raised "Matrix is not positive definite" out of ``bounds``. The fit must score such steps and
    end where the data are: a flange turn of well under a degree, the corners' tenths of a pixel."""
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "noise_fit_seed713.npz")
    groups = [data["arm_rotation"], data["arm_translation"]]
    variance, (arm_rad, arm_mm) = fit_pose_noise(
        data["residuals_px"], data["corners_px"], data["frame_variance"], groups, n_parameters=12
    )
    assert np.all(np.isfinite(variance)) and np.all(variance > 0)
    assert np.all(np.sqrt(variance) < 1.0)  # px: the residuals' RMS is 0.84 px, shared with the arm's share
    assert 0.0 <= np.degrees(arm_rad) < 0.5 and 0.0 < arm_mm < 2.0
