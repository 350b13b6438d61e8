"""Benchmark: every eye-in-hand method against pose count and corner noise, with the Cramér-Rao bound as floor.

Run ``python benchmarks/bench_eye_in_hand.py [--trials 12] [--noise 0.3 1.0]``. Per trial, a
simulated myCobot 320 session of 20 reachable views of the marker (a seed each) gives the
noise-free corners; each noise level perturbs them afresh, and the first 3, 5, 10 and 20 poses
are the sessions of those sizes. Every method solves the same samples. The table shows the
RMS error over trials, rotation (deg) / translation (mm) of ``T_ee_camera``, and the bound
(the RMS of each trial's Cramér-Rao bound).

Targets (issue #12): the kit's best (three-pose, least squares, refined) within 1.3x the
bound at 20 poses, and no worse than OpenCV's best (its five hand-eye methods and both
robot-world ones) at every pose count.

``--coverage-seeds N`` prints instead issue #20's coverage table of the 95 % bounds
(:func:`armstrong.calibration.eye_in_hand.bounds`) on N seeds from ``--first-seed`` (default
800): synthetic corners, and rendered sessions on the ideal and the realistic profile (``--rows``
picks some), each count with its Clopper-Pearson 95 % interval, the mean error and bound, and
RMS error against RMS predicted. Rendered sessions are kept in ``--cache`` between runs (keyed by
seed, profile and the simulator's sources), so a second run only scores them:
``python benchmarks/bench_eye_in_hand.py --coverage-seeds 40``.

Then, per seed of ``--demo-seeds``, ``armstrong demo --eye-in-hand`` (rendered images,
stag-python, tracking) with its time, the refined mount's error and the tracking error; the
issue's targets: under 60 s, within 0.5 deg / 2 mm, median tracking error <= 5 mm. ``--profile`` picks the
rendered rig's profile (realistic or ideal; default ``ARMSTRONG_SIM_PROFILE``).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

from armstrong import settings
from armstrong.calibration import eye_in_hand as eih
from armstrong.sim.eye_in_hand import synthetic_samples, with_noise
from armstrong.transforms import pose_error

# The kit's three_pose runs notebook 09's exercise (the bundle holds no copy): here, the reference's.
os.environ.setdefault("ARMSTRONG_UTILS", "solutions")
COUNTS = (3, 5, 10, 20)
KIT = ("three_pose", "least_squares", "refined")
OPENCV = tuple(m for m in eih.METHODS if m.startswith(("opencv", "robot_world")))


def _quiet_opencv() -> None:
    import cv2

    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # Tsai's "not enough motion" lines


def run(trials: int, noises: list[float]) -> bool:
    _quiet_opencv()
    started = time.monotonic()
    sessions = [synthetic_samples(max(COUNTS), noise_px=0.0, seed=1000 + k) for k in range(trials)]
    ok = True
    for noise in noises:
        errors = {(m, n): [] for m in eih.METHODS for n in COUNTS}
        bounds = {n: [] for n in COUNTS}
        for k, exact in enumerate(sessions):
            rng = np.random.default_rng([k, int(noise * 1000)])
            for n in COUNTS:
                samples = with_noise(exact, noise, rng, n_poses=n)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    for name, T in eih.solve_all(samples).items():
                        error = pose_error(T, exact.T_ee_camera_true) if np.all(np.isfinite(T)) else (180.0, 1e3)
                        errors[(name, n)].append(error)
                bounds[n].append(list(eih.cramer_rao_bound(samples).values()))
        rms = {key: np.sqrt(np.mean(np.square(v), axis=0)) for key, v in errors.items()}
        floor = {n: np.sqrt(np.mean(np.square(bounds[n]), axis=0)) for n in COUNTS}
        print(f"\n## corner noise {noise:g} px (1 sigma), {trials} trials: RMS error, rotation deg / translation mm\n")
        print("| method | " + " | ".join(f"{n} poses" for n in COUNTS) + " |")
        print("|---|" + "---|" * len(COUNTS))
        for name in eih.METHODS:
            cells = " | ".join(f"{rms[(name, n)][0]:.3f} / {rms[(name, n)][1]:.2f}" for n in COUNTS)
            print(f"| {name} | {cells} |")
        print("| **Cramér-Rao bound** | " + " | ".join(f"{floor[n][0]:.3f} / {floor[n][1]:.2f}" for n in COUNTS) + " |")
        print()
        for n in COUNTS:
            kit = np.min([rms[(m, n)] for m in KIT], axis=0)
            cv = np.min([rms[(m, n)] for m in OPENCV], axis=0)
            ratio = kit / floor[n]
            beats = bool(np.all(kit <= cv + 1e-12))
            line = f"{n:>2} poses: kit best {kit[0]:.3f} deg / {kit[1]:.2f} mm, OpenCV best {cv[0]:.3f} / {cv[1]:.2f}"
            line += f", kit/bound {ratio[0]:.2f} / {ratio[1]:.2f}; kit <= OpenCV: {'yes' if beats else 'NO'}"
            if n == max(COUNTS):
                within = bool(np.all(ratio <= 1.3))
                line += f"; within 1.3x bound: {'yes' if within else 'NO'}"
                ok &= within
            ok &= beats
            print(line)
    print(f"\ntargets {'met' if ok else 'NOT met'} ({time.monotonic() - started:.0f} s)")
    return ok


#: The coverage table's rows: synthetic corners, then rendered sessions on each profile.
ROWS = ("synthetic", "ideal", "realistic")
#: What a rendered session depends on: a change to any of these makes the cached sessions stale.
_SIM_SOURCES = (
    "sim/eye_in_hand.py",
    "sim/flange_camera.py",
    "sim/mycobot_arm.py",
    "sim/faults.py",
    "markers/stag.py",
    "camera.py",
    "calibration/eye_in_hand/planning.py",
    "calibration/eye_in_hand/collection.py",
)


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) ``level`` interval of a proportion seen ``k`` times in ``n``."""
    from scipy.stats import beta

    a = (1.0 - level) / 2.0
    low = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return low, high


def chance_outside(n: int, p: float = 0.95, low: float = 0.90, high: float = 0.98) -> tuple[float, float]:
    """How often ``n`` seeds of a bound whose true coverage is ``p`` count below ``low``, and above ``high``."""
    from scipy.stats import binom

    below = float(binom.cdf(np.ceil(low * n - 1e-9) - 1, n, p))
    above = float(binom.sf(np.floor(high * n + 1e-9), n, p))
    return below, above


def _cache_key() -> str:
    import hashlib

    import armstrong

    root = os.path.dirname(os.path.abspath(armstrong.__file__))
    digest = hashlib.sha256()
    for name in _SIM_SOURCES:
        with open(os.path.join(root, name), "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()[:12]


def rendered_session(seed: int, profile: str, cache: str | None, poses: int = 12, frames: int = 5):
    """The rendered session of a seed (``collect_samples``), from ``cache`` when it holds one for this simulator."""
    import pickle

    from armstrong.sim.eye_in_hand import EyeInHandWorld

    path = None
    if cache:
        path = os.path.join(cache, f"{profile}-{seed}-{poses}x{frames}-{_cache_key()}.pkl")
        if os.path.exists(path):
            with open(path, "rb") as f:
                return pickle.load(f)
    samples = eih.collect_samples(EyeInHandWorld(seed, profile=profile), poses, frames=frames, seed=seed)
    if path:
        os.makedirs(cache, exist_ok=True)
        with open(path + ".part", "wb") as f:
            pickle.dump(samples, f)
        os.replace(path + ".part", path)  # a run stopped mid-write leaves no half session
    return samples


def coverage_row(row: str, seeds: list[int], *, cache: str | None = None) -> dict:
    """Issue #20's coverage of the 95 % bounds (:func:`eih.bounds`) on one row of :data:`ROWS`.

    ``synthetic``: corners with frame noise 0.10 px and per-pose bias 0.12 px (the STag figures
    the issue measured), 12 poses x 5 frames, exact intrinsics; ``ideal`` / ``realistic``: the
    rendered rig on that profile (images, stag-python), 12 poses x 5 frames, with the tolerances
    its recording declares (none on ``ideal``). Per seed, the refined mount's error, its bounds
    and its covariance; returned: the count inside both, the means and RMS over seeds, the noise
    found (median), and each error component over its predicted standard deviation (RMS over seeds,
    1 where the covariance is right), in the mount's frame.
    """
    from armstrong.calibration.tolerances import rig_tolerances
    from armstrong.sim.eye_in_hand import synthetic_samples
    from armstrong.transforms import axis_angle_from_rotation

    rows, z = [], []
    for seed in seeds:
        if row == "synthetic":
            samples = synthetic_samples(12, noise_px=0.10, bias_px=0.12, detections_per_pose=5, seed=seed)
            tolerances = dict.fromkeys(eih.INTRINSICS, 0.0)
        else:
            samples = rendered_session(seed, row, cache)
            tolerances = rig_tolerances({"arm": {"backend": "sim", "profile": row}})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            X, M = eih.refine(samples)
            b = eih.bounds(samples, X, M, tolerances=tolerances)
        r_deg, t_mm = pose_error(X, samples.T_ee_camera_true)
        bound = b["uncertainty"]
        n = b["noise"].as_dict()
        rows.append(
            [r_deg, t_mm, bound["rotation_deg"], bound["translation_mm"], b["rms"]["rotation_deg"]]
            + [b["rms"]["translation_mm"], r_deg <= bound["rotation_deg"] and t_mm <= bound["translation_mm"]]
            + [n["frame_px"], n["bias_px"], b["arm"]["rotation_deg"], b["arm"]["translation_mm"]]
        )
        D = np.linalg.inv(X) @ samples.T_ee_camera_true  # the error in the mount's frame, as the covariance's
        error = np.r_[axis_angle_from_rotation(D[:3, :3]), D[:3, 3]]
        z.append(error / np.sqrt(np.diag(b["covariance"])[:6]))
    v = np.array(rows, dtype=float)
    rms = np.sqrt(np.mean(v**2, axis=0))
    inside = int(v[:, 6].sum())
    return {
        "row": row,
        "seeds": seeds,
        "inside": inside,
        "interval": clopper_pearson(inside, len(seeds)),
        "mean_error": v[:, :2].mean(axis=0),
        "mean_bound": v[:, 2:4].mean(axis=0),
        "rms_error": rms[:2],
        "rms_predicted": rms[4:6],
        "noise": np.median(v[:, 7:11], axis=0),
        "z": np.sqrt(np.mean(np.square(z), axis=0)),
    }


def print_coverage(results: list[dict]) -> None:
    """The coverage table (target: 90-98 % inside both bounds), a Clopper-Pearson 95 % interval beside each count."""
    print("\n## eye-in-hand 95 % bounds: how often the true T_ee_camera lies inside both (target 90-98 %)\n")
    for n in sorted({len(r["seeds"]) for r in results}):
        below, above = chance_outside(n)
        print(
            f"With a true coverage of exactly 95 %, {n} seeds give a count outside 90-98 % "
            f"{100 * (below + above):.0f} % of the time (binomial): under 90 % {100 * below:.1f} %, "
            f"over 98 % {100 * above:.1f} %."
        )
    print("The interval beside each count is its exact (Clopper-Pearson) 95 % one.\n")
    print(
        "| row | seeds | inside both | 95 % interval | mean error deg / mm | mean bound deg / mm "
        "| RMS error / RMS predicted, rotation deg | translation mm | error / predicted sd, rx ry rz tx ty tz "
        "| frame noise, bias px | arm deg / mm |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        k, seeds = r["inside"], r["seeds"]
        low, high = r["interval"]
        print(
            f"| {r['row']} | {len(seeds)} ({seeds[0]}-{seeds[-1]}) | {k}/{len(seeds)} ({100 * k / len(seeds):.0f} %) "
            f"| {100 * low:.0f}-{100 * high:.0f} % | {r['mean_error'][0]:.3f} / {r['mean_error'][1]:.2f} "
            f"| {r['mean_bound'][0]:.3f} / {r['mean_bound'][1]:.2f} "
            f"| {r['rms_error'][0]:.3f} / {r['rms_predicted'][0]:.3f} "
            f"| {r['rms_error'][1]:.3f} / {r['rms_predicted'][1]:.3f} "
            f"| {' '.join(f'{v:.2f}' for v in r['z'])} | {r['noise'][0]:.3f}, {r['noise'][1]:.3f} "
            f"| {r['noise'][2]:.3f} / {r['noise'][3]:.2f} |",
            flush=True,
        )


def run_demos(seeds: list[int], profile: str | None = None) -> bool:
    from armstrong.jobs.demo_eye_in_hand import run_eye_in_hand_demo

    print(f"\n## armstrong demo --eye-in-hand, profile {settings.SIM_PROFILE.get(profile)}\n")
    print("| seed | time (s) | refined error (deg / mm) | tracking median / max (mm) | lost | refused |")
    print("|---|---|---|---|---|---|")
    ok = True
    for seed in seeds:
        report = run_eye_in_hand_demo(seed, progress=False, profile=profile)
        error, tracking = report["error"], report["tracking_error_mm"]
        print(
            f"| {seed} | {report['elapsed_s']:.1f} | {error['rotation_deg']:.3f} / {error['translation_mm']:.2f} | "
            f"{tracking['median']:.2f} / {tracking['max']:.2f} | {report['tracking']['lost']} | "
            f"{report['tracking']['refused']} |"
        )
        ok &= report["elapsed_s"] < 60 and error["rotation_deg"] < 0.5 and error["translation_mm"] < 2.0
        ok &= tracking["median"] <= 5.0
    print(f"\ndemo targets {'met' if ok else 'NOT met'}")
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--noise", type=float, nargs="+", default=[0.3, 1.0], metavar="PX")
    parser.add_argument("--demo-seeds", type=int, nargs="*", default=[0, 1, 2], metavar="SEED")
    parser.add_argument("--coverage-seeds", type=int, default=0, help="seeds of the coverage table (e.g. 40)")
    parser.add_argument("--first-seed", type=int, default=800, help="the coverage table's first seed")
    parser.add_argument("--rows", nargs="+", choices=ROWS, default=list(ROWS), help="the coverage table's rows")
    parser.add_argument(
        "--cache",
        default=os.path.join(os.path.expanduser("~"), ".cache", "armstrong", "bench_eye_in_hand"),
        help="where rendered sessions are kept between runs ('' for none)",
    )
    parser.add_argument(
        "--profile", choices=("realistic", "ideal"), help="the demos' profile (default $ARMSTRONG_SIM_PROFILE)"
    )
    args = parser.parse_args()
    if args.coverage_seeds:
        started = time.monotonic()
        print("load", *(f"{v:.2f}" for v in os.getloadavg()))
        seeds = list(range(args.first_seed, args.first_seed + args.coverage_seeds))
        print_coverage([coverage_row(row, seeds, cache=args.cache or None) for row in args.rows])
        print(f"\n{time.monotonic() - started:.0f} s, load", *(f"{v:.2f}" for v in os.getloadavg()))
        return
    ok = run(args.trials, args.noise)
    ok &= run_demos(args.demo_seeds, args.profile)
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
