"""The diagnostic fit: the camera pose with what a careful lab only knows to a tolerance set free.

It frees each of :data:`~armstrong.calibration.tolerances.NUISANCE` (the focal length, the
principal point, the tag's printed scale and tilt, the mount, the arm's zero offsets and link
lengths, the lens's ``k1``, the depth image's scale) under its tolerance as a Gaussian prior, and
adds the depth image's distance to each tag. Its estimates tell the verdict which of them the data
show (:func:`armstrong.calibration.quality.systematic_findings`); under the rig's tolerances, with
the fitted noise, its pose is the refined estimate (:func:`armstrong.calibration.refinement.refine_with_uncertainty`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armstrong.calibration.corner_model import (
    NUISANCE_STEPS,
    POSE_STEPS,
    CornerModel,
    SampleNoise,
    numerical_jacobian,
    weights,
)
from armstrong.calibration.tolerances import _PRIOR, NUISANCE

#: The depth image's median over a tag's inner square: noise 1.7 mm at 50 cm per pixel, fewer
#: independent pixels than read (the noise is correlated over about 2 px), mm.
DEPTH_SIGMA_MM = 1.0


@dataclass
class Diagnosis:
    """The diagnostic fit's solution (the fields' comments say what each holds)."""

    x: np.ndarray  # pose (6) then NUISANCE
    spread: np.ndarray  # standard deviation of each nuisance parameter
    used: float  # the corners' degrees of freedom the fit took (the trace of its hat matrix on them)


def diagnose(model: CornerModel, pose: np.ndarray, sigma: float | SampleNoise, prior: np.ndarray = _PRIOR) -> Diagnosis:
    """The diagnostic fit: camera pose and :data:`NUISANCE`, each under its tolerance (``prior``) as a prior.

    Besides the corners it uses the depth image's distance to each tag (``tag_depth_mm``, 1
    sigma :data:`DEPTH_SIGMA_MM`), which depends on neither the focal length nor the tag's
    size: that is what tells a focal error from a camera farther away.
    """
    return diagnose_with_covariance(model, pose, sigma, prior)[0]


def diagnose_with_covariance(
    model: CornerModel, pose: np.ndarray, sigma: float | SampleNoise, prior: np.ndarray
) -> tuple[Diagnosis, np.ndarray]:
    from scipy.optimize import least_squares

    W = weights(model, pose, sigma)
    has_depth = np.isfinite(model.depth)

    def residuals(x: np.ndarray) -> np.ndarray:
        corners = np.einsum("nij,nj->ni", W, model.corner_residuals(x[:6], x[6:])).ravel()
        depth = (model.tag_z(x[:6], x[6:])[has_depth] * (1.0 + x[-1]) - model.depth[has_depth]) / DEPTH_SIGMA_MM
        return np.concatenate([corners, depth, x[6:] / prior])

    x0 = np.concatenate([pose, np.zeros(len(NUISANCE))])
    scale = np.concatenate([[0.01] * 3 + [5.0] * 3, prior])
    solution = least_squares(residuals, x0, x_scale=scale, loss="huber", f_scale=3.0, method="trf")
    J = numerical_jacobian(residuals, solution.x, np.concatenate([POSE_STEPS, NUISANCE_STEPS]))
    covariance = np.linalg.pinv(J.T @ J)
    J_corners = J[: 8 * model.n]
    used = float(np.einsum("ij,jk,ik->", J_corners, covariance, J_corners))
    return Diagnosis(solution.x, np.sqrt(np.diag(covariance)[6:]), used), covariance
