"""Benchmark: calibration accuracy vs number of samples, click-and-go error vs its floor, demo time.

Run ``python benchmarks/bench_calibration.py [--seeds 100 101 ...]``. On the simulated rig,
per seed, it collects 30 samples (poses planned far apart, so the first N of them are a
well-spread set of N) and prints:

1. the per-sample detector error: ``T_camera_tag`` against the simulator's truth;
2. the calibration error (rotation deg, translation mm; mean and max over seeds) for the
   workshop's naive average, the rotation mean and the reprojection refinement, with the
   first 5, 10, 15 and 30 samples;
3. click-and-go errors on every object with the 15-sample refined calibration, by depth
   and by plane projection, beside their floor: the same pixels and the same depth frame
   with the *true* ``T_base_camera`` (so the floor is what the camera and the click allow);
4. the time ``armstrong demo`` takes per seed.

Targets (default noise, 15 samples): rotation <= 0.3 deg, translation <= 2 mm, click-and-go
mean error <= 1.25 x its floor, demo < 60 s.

``--table faults`` prints instead the table of issue #9 (item 8): for each systematic error
of the simulator alone (on the ideal rig) at 1x and 3x its default size, for all of them
together at 1x, and for the realistic profile: the mean error of the naive, rotation-mean and
refined estimates, and of the weighted fit (every parameter the diagnostic fit frees held at its
nominal value; the refined estimate frees them under their tolerances where there are depth images)
(mm; deg in brackets), how often the verdict named it by its code, and how
often the truth lay inside the reported 95 % bounds (coverage; target 90-98 %). It also
checks, on the ideal rig, the refined error against the noise floor (least-squares covariance; target <= 1.3x)
and times detection at 1280x720 and 640x480 (VGA no slower than HD).
``--table all`` prints both. ``--table coverage [--coverage-seeds 40] [--profiles realistic ideal]``
prints issue #20's coverage of the 95 % bounds per profile (target 90-98 %); ``--table noise``
the corner noise split into frame noise and per-pose bias on rendered frames (first 3 seeds).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

os.environ.setdefault("ARMSTRONG_UTILS", "solutions")
os.environ.setdefault("MPLBACKEND", "Agg")

from armstrong import sim  # noqa: E402
from armstrong.calibration import calibrate, collect_samples, plan_poses, sim_visibility  # noqa: E402
from armstrong.dobot import connect  # noqa: E402
from armstrong.errors import ArmstrongError  # noqa: E402
from armstrong.exercises import load_on_rig  # noqa: E402
from armstrong.jobs.clickgo import pixel_of_point, point_from_depth, point_from_plane  # noqa: E402
from armstrong.jobs.demo import PARK_MM, run_demo  # noqa: E402
from armstrong.realsense import (  # noqa: E402
    get_depth_scale,
    get_intrinsics,
    initialize_pipeline,
    process_frames,
)
from armstrong.transforms import pose_error  # noqa: E402

SAMPLE_COUNTS = (5, 10, 15, 30)
METHODS = ("naive", "rotation_mean", "refined")


def run_seed(seed: int, workdir: str) -> dict:
    """Collect 30 samples on one rig; calibrate with subsets; click on every object."""
    ex = load_on_rig(os.environ["ARMSTRONG_UTILS"], seed)  # the reference with this rig's own mount
    world = sim.reset(seed)
    dobot = connect(backend="sim", seed=seed)
    pipeline, profile, align = initialize_pipeline(backend="sim")
    intr = get_intrinsics(profile)
    truth = sim.truth()
    T_true = truth["T_base_camera"]
    detector_errors = []

    def record(sample):
        detector_errors.append(
            pose_error(ex.get_camera_to_tag(sample.pose_R, sample.pose_t_m), world.camera.true_T_camera_tag())
        )

    poses = plan_poses(max(SAMPLE_COUNTS), seed=seed, visible=sim_visibility(world))
    log = collect_samples(
        dobot,
        pipeline,
        align,
        os.path.join(workdir, f"samples-{seed}.jsonl"),
        poses,
        intrinsics=intr,
        tag_size_mm=truth["tag_size_mm"],
        progress=False,
        on_sample=record,
    )
    samples = sorted(log.samples, key=lambda s: s.index)
    errors = {}
    results = {}
    for n in SAMPLE_COUNTS:
        subset = [s for s in samples if s.index < n]
        result = calibrate(subset, intrinsics=intr, tag_size_mm=truth["tag_size_mm"], ex=ex)
        results[n] = result
        errors[n] = {m: pose_error(result.estimates[m], T_true) for m in METHODS}

    x, y, z, r = PARK_MM
    dobot.move_to(x, -y if T_true[1, 3] > 0 else y, z, r)
    _, depth, _, _ = process_frames(pipeline, align)
    scale = get_depth_scale(profile)
    T_estimate = results[15].T_base_camera
    clicks = {"depth": [], "depth floor": [], "plane": [], "plane floor": []}
    for obj in truth["objects"]:
        p_true = np.asarray(obj["top_center_base_mm"])
        u, v = np.round(pixel_of_point(intr, T_true, p_true))
        try:
            points = {
                "depth": point_from_depth(u, v, depth, scale, intr, T_estimate, ex=ex),
                "depth floor": point_from_depth(u, v, depth, scale, intr, T_true, ex=ex),
                "plane": point_from_plane(u, v, intr, T_estimate, p_true[2], ex=ex),
                "plane floor": point_from_plane(u, v, intr, T_true, p_true[2], ex=ex),
            }
        except ArmstrongError as exc:
            print(f"seed {seed}, {obj['name']}: {exc}", file=sys.stderr)
            continue
        for name, point in points.items():
            clicks[name].append(float(np.linalg.norm(point.p_base - p_true)))
    dobot.close()
    return {"errors": errors, "clicks": clicks, "detector": np.array(detector_errors), "n_samples": len(samples)}


#: The code the verdict should give each fault; None: the data cannot show it (mount_z moves
#: every view alike; tilt and blur are absorbed or only widen the bounds).
EXPECTED_CODE = {
    "focal": "intrinsics",
    "principal_point": "intrinsics",
    "distortion": "intrinsics",
    "tag_scale": "scale",
    "tag_tilt": None,
    "mount_x": "mount",
    "mount_y": "mount",
    "mount_z": None,
    "joint_offsets": "arm_accuracy",
    "r_offset": "arm_accuracy",
    "backlash": None,  # per-pose errors: they widen the residuals, no fit parameter shows them
    "r_repeatability": None,
    "link_lengths": "arm_accuracy",
    "stale_frames": "stale_frame",
    "corner_noise": None,
    "depth_bias": "scale",
}


def calibrate_once(seed: int, workdir: str, profile: str, faults: dict) -> dict:
    """Collect 15 samples on one rig with the given errors and calibrate: errors, verdict codes, coverage."""
    from armstrong.markers.tag import WORKSHOP_TAG

    ex = load_on_rig(os.environ["ARMSTRONG_UTILS"], seed)  # the reference with this rig's own mount
    world = sim.reset(seed, profile=profile, faults=faults)
    dobot = connect(backend="sim", seed=seed)
    pipeline, stream, align = initialize_pipeline(backend="sim")
    intr = get_intrinsics(stream)
    poses = plan_poses(15, seed=seed, visible=sim_visibility(world))
    path = os.path.join(workdir, f"s-{seed}-{profile}-{abs(hash(str(faults)))}.jsonl")
    log = collect_samples(
        dobot, pipeline, align, path, poses, intrinsics=intr, tag_size_mm=WORKSHOP_TAG.size_mm, progress=False
    )
    dobot.close()
    if len(log.samples) < 3:  # e.g. a blur so strong that the tag is found nowhere
        return None
    result = calibrate(log.samples, intrinsics=intr, tag_size_mm=WORKSHOP_TAG.size_mm, ex=ex, facts=log.facts)
    T_true = sim.truth()["T_base_camera"]
    errors = {m: pose_error(result.estimates[m], T_true) for m in METHODS}
    # the weighted fit (every parameter of the diagnostic fit at its nominal value), beside "refined"
    errors["weighted"] = pose_error(result.refinement.T_weighted, T_true)
    errors["refinement"] = pose_error(result.refinement.T_base_camera, T_true)  # what its covariance bounds
    bound = result.uncertainty
    inside = errors["refined"][0] <= bound["rotation_deg"] and errors["refined"][1] <= bound["translation_mm"]
    covariance = result.refinement.covariance
    return {
        "errors": errors,
        "codes": {v.code for v in result.verdict},
        "inside": inside,
        # the RMS the refinement's covariance predicts (its traces), beside its estimate's errors over seeds
        "predicted": (
            float(np.degrees(np.sqrt(np.trace(covariance[:3, :3])))),
            float(np.sqrt(np.trace(covariance[3:, 3:]))),
        ),
        "bound": bound,
        "floor": result.floor,
        "residual_median": (float(np.median(result.rotation_deg)), float(np.median(result.translation_mm))),
    }


def _fault_value(name: str, times: float) -> float:
    from armstrong.sim.faults import FAULTS

    return FAULTS[name].default * times


def fault_table(seeds: list[int], coverage_seeds: list[int], start_at: str | None = None) -> None:
    """Issue #9's table: each fault alone at 1x and 3x, all together, the realistic profile.

    ``start_at``: skip the rows before the one with this label (to finish an interrupted run).
    """
    from armstrong.sim.faults import FAULTS

    rows = []
    for name in FAULTS:
        for times in (1, 3):
            rows.append((f"{name} {times}x", "ideal", {name: _fault_value(name, times)}, EXPECTED_CODE[name], seeds))
    rows.append(("all faults 1x", "ideal", {n: _fault_value(n, 1) for n in FAULTS}, None, seeds))
    rows.append(("realistic profile", "realistic", {}, None, coverage_seeds))
    rows.append(("ideal profile", "ideal", {}, None, seeds))
    print(
        f"5. systematic errors, 15 samples, seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}; the realistic "
        f"profile over {len(coverage_seeds)})"
    )
    print(
        "   mean error in mm [deg] of each estimate; named: verdict carries the fault's code; "
        "coverage: truth inside the 95 % bounds"
    )
    print(
        f"   {'errors in force':<22}{'naive':>15}{'rotation mean':>15}{'weighted':>15}{'refined':>15}"
        f"{'named':>9}{'coverage':>10}"
    )
    if start_at is not None:
        rows = rows[[row[0] for row in rows].index(start_at) :]
    with tempfile.TemporaryDirectory() as workdir:
        for label, profile, faults, code, row_seeds in rows:
            runs = [calibrate_once(seed, workdir, profile, faults) for seed in row_seeds]
            failed = sum(run is None for run in runs)
            runs = [run for run in runs if run is not None]
            if not runs:
                print(f"   {label:<22}no calibration: the tag was found in fewer than 3 photos on every seed")
                continue
            cells = []
            for method in ("naive", "rotation_mean", "weighted", "refined"):
                e = np.array([run["errors"][method] for run in runs])
                cells.append(f"{e[:, 1].mean():.2f} [{e[:, 0].mean():.2f}]")
            named = "n/a" if code is None else f"{sum(code in r['codes'] for r in runs)}/{len(runs)}"
            coverage = f"{100 * np.mean([r['inside'] for r in runs]):.0f} %"
            note = f"  ({failed} seed(s): tag not found)" if failed else ""
            print(
                f"   {label:<22}{cells[0]:>15}{cells[1]:>15}{cells[2]:>15}{cells[3]:>15}{named:>9}{coverage:>10}{note}",
                flush=True,
            )
            if profile == "realistic":
                medians = np.array([r["residual_median"] for r in runs])
                print(
                    f"   {'':<22}per-sample residual medians: {np.median(medians[:, 0]):.2f} deg, "
                    f"{np.median(medians[:, 1]):.2f} mm (median over seeds)"
                )
            if label == "ideal profile":
                ratio_t = np.sqrt(np.mean([r["errors"]["refined"][1] ** 2 for r in runs])) / np.sqrt(
                    np.mean([r["floor"]["translation_mm"] ** 2 for r in runs])
                )
                ratio_r = np.sqrt(np.mean([r["errors"]["refined"][0] ** 2 for r in runs])) / np.sqrt(
                    np.mean([r["floor"]["rotation_deg"] ** 2 for r in runs])
                )
                print(
                    f"   {'':<22}refined RMS error / noise floor: translation {ratio_t:.2f}x, "
                    f"rotation {ratio_r:.2f}x (target <= 1.3x)"
                )


def coverage_table(profiles: list[str], seeds: list[int]) -> None:
    """Issue #20's table: how often the truth lies inside the 95 % bounds, per profile, over ``seeds``.

    Also the mean error of the refined estimate, its mean bounds and how often the verdict named
    anything (the realistic profile's intrinsics are off by up to 1.1 %: a verdict is expected).
    """
    print(f"coverage of the 95 % bounds, 15 samples, seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}); load {_load()}")
    print(
        f"   {'profile':<12}{'inside':>10}{'refined mm [deg]':>20}{'bound mm [deg]':>18}{'floor mm':>10}"
        f"{'refinement RMS error / predicted mm [deg]':>44}  verdict codes"
    )
    with tempfile.TemporaryDirectory() as workdir:
        for profile in profiles:
            runs = [run for seed in seeds if (run := calibrate_once(seed, workdir, profile, {})) is not None]
            e = np.array([run["errors"]["refined"] for run in runs])
            b = np.array([[run["bound"]["rotation_deg"], run["bound"]["translation_mm"]] for run in runs])
            codes: dict[str, int] = {}
            for run in runs:
                for code in run["codes"]:
                    codes[code] = codes.get(code, 0) + 1
            inside = sum(run["inside"] for run in runs)
            w = np.sqrt(np.mean(np.square([run["errors"]["refinement"] for run in runs]), axis=0))
            p = np.sqrt(np.mean(np.square([run["predicted"] for run in runs]), axis=0))
            print(
                f"   {profile:<12}{inside:>5}/{len(runs):<4}{e[:, 1].mean():>12.2f} [{e[:, 0].mean():.3f}]"
                f"{b[:, 1].mean():>10.2f} [{b[:, 0].mean():.3f}]"
                f"{np.mean([r['floor']['translation_mm'] for r in runs]):>10.2f}"
                f"{w[1]:>22.2f} / {p[1]:.2f} [{w[0]:.3f} / {p[0]:.3f}]  "
                + ", ".join(f"{k} {v}/{len(runs)}" for k, v in sorted(codes.items())),
                flush=True,
            )


def noise_table(profiles: list[str], seeds: list[int], poses: int = 5, frames: int = 16) -> None:
    """Issue #20's corner-noise split on rendered images: ``frames`` frames at each of ``poses`` poses per seed.

    Frame noise: each corner's scatter about its pose's mean; per-pose bias: that mean minus the
    true corner (projected with the true pinhole intrinsics); both along and across each corner's
    diagonal, and ``|rho|`` of a corner's two coordinates (:mod:`armstrong.calibration.noise`).
    """
    from armstrong.calibration.noise import split_corner_noise
    from armstrong.calibration.samples import tag_corners_mm
    from armstrong.camera import project_points
    from armstrong.markers.apriltag import find_tag
    from armstrong.markers.tag import WORKSHOP_TAG
    from armstrong.transforms import transform_points

    print(f"corner noise on rendered frames: {poses} poses x {frames} frames on seeds {seeds}; load {_load()}")
    print(f"   {'profile':<12}{'frame along/across px':>24}{'bias along/across px':>24}{'|rho|':>8}")
    for profile in profiles:
        every, residuals = [], []
        for seed in seeds:
            world = sim.reset(seed, profile=profile, faults={})
            dobot = connect(backend="sim", seed=seed)
            intr = world.camera.intrinsics()
            true = world.camera.true_intrinsics()
            for x, y, z, r in plan_poses(poses, seed=seed, visible=sim_visibility(world)):
                dobot.move_to(x, y, z, r)
                seen = np.array(
                    [find_tag(world.camera.render()[0], intr, WORKSHOP_TAG.size_mm).corners_px for _ in range(frames)]
                )
                corners = transform_points(world.camera.true_T_camera_tag(), tag_corners_mm(sim.truth()["tag_size_mm"]))
                every.append(seen)
                residuals.append(seen.mean(axis=0) - project_points(replace(true, coeffs=(0.0,) * 5), corners))
            dobot.close()
        noise = split_corner_noise(every, np.array(residuals), 0)
        print(
            f"   {profile:<12}{noise.frame_px[0]:>12.3f} / {noise.frame_px[1]:<10.3f}"
            f"{noise.bias_px[0]:>12.3f} / {noise.bias_px[1]:<10.3f}{noise.correlation:>8.2f}",
            flush=True,
        )


def _load() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def detection_timing(repeats: int = 30) -> None:
    """Time the tag detection at 1280x720 and 640x480 on the same pose."""
    from armstrong.markers.apriltag import find_tag
    from armstrong.markers.tag import WORKSHOP_TAG

    world = sim.reset(0, profile="realistic", faults={})
    print(f"\n6. tag detection time (ms, median of {repeats})")
    for width, height in ((1280, 720), (640, 480)):
        intr = world.camera.intrinsics(width, height)
        color, _ = world.camera.render(width, height)
        find_tag(color, intr, WORKSHOP_TAG.size_mm)
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            find_tag(color, intr, WORKSHOP_TAG.size_mm)
            times.append(1000 * (time.perf_counter() - t))
        print(f"   {width}x{height}: {np.median(times):6.2f} ms")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(100, 108)))
    parser.add_argument("--demo-seeds", type=int, nargs="*", default=[100, 101, 102])
    parser.add_argument("--table", choices=("samples", "faults", "coverage", "noise", "all"), default="samples")
    parser.add_argument("--profiles", nargs="+", default=["realistic", "ideal"], help="--table coverage: profiles")
    parser.add_argument("--coverage-seeds", type=int, default=20, help="seeds for the realistic row (--table faults)")
    parser.add_argument(
        "--start-at", default=None, metavar="ROW", help='resume the fault table at a row, e.g. "depth_bias 1x"'
    )
    args = parser.parse_args(argv)
    if args.table == "noise":
        noise_table(args.profiles, args.seeds[:3])
        return 0
    if args.table == "coverage":
        started = time.perf_counter()
        coverage_table(args.profiles, list(range(200, 200 + args.coverage_seeds)))
        print(f"\n({time.perf_counter() - started:.0f} s; load {_load()})")
        return 0
    if args.table in ("faults", "all"):
        started = time.perf_counter()
        fault_table(args.seeds, list(range(200, 200 + args.coverage_seeds)), args.start_at)
        detection_timing()
        print(f"\n({time.perf_counter() - started:.0f} s)")
        if args.table == "faults":
            return 0

    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as workdir:
        runs = {seed: run_seed(seed, workdir) for seed in args.seeds}
    seeds = ", ".join(str(s) for s in args.seeds)
    print(f"ArmStrong calibration benchmark: simulated rig, seeds {seeds} ({time.perf_counter() - started:.1f} s)\n")

    detector = np.concatenate([run["detector"] for run in runs.values()])
    print(f"1. detector: T_camera_tag against the truth, {len(detector)} samples")
    print(f"   {'':<14}{'median':>9}{'p90':>9}{'max':>9}")
    for column, label in ((0, "rotation deg"), (1, "translation mm")):
        values = detector[:, column]
        print(f"   {label:<14}{np.median(values):>9.3f}{np.percentile(values, 90):>9.3f}{values.max():>9.3f}")

    print("\n2. calibration error against the truth (mean / max over seeds)")
    print(f"   {'samples':<9}{'method':<15}{'rotation deg':>22}{'translation mm':>22}")
    for n in SAMPLE_COUNTS:
        for method in METHODS:
            e = np.array([run["errors"][n][method] for run in runs.values()])
            print(
                f"   {n:<9}{method:<15}{e[:, 0].mean():>12.3f} / {e[:, 0].max():<7.3f}"
                f"{e[:, 1].mean():>12.2f} / {e[:, 1].max():<7.2f}"
            )

    print("\n3. click and go, 15-sample refined calibration: error against the true top centre (mm)")
    print(f"   {'':<13}{'mean':>8}{'std':>8}{'max':>8}{'n':>5}{'mean / floor':>14}")
    for name in ("depth", "depth floor", "plane", "plane floor"):
        values = np.concatenate([run["clicks"][name] for run in runs.values()])
        floor = np.concatenate([run["clicks"][name.split()[0] + " floor"] for run in runs.values()])
        ratio = "" if "floor" in name else f"{values.mean() / floor.mean():>14.2f}"
        print(f"   {name:<13}{values.mean():>8.2f}{values.std():>8.2f}{values.max():>8.2f}{len(values):>5}{ratio}")

    if args.demo_seeds:
        print("\n4. armstrong demo, 15 samples: wall-clock time")
        with tempfile.TemporaryDirectory() as out:
            for seed in args.demo_seeds:
                t = time.perf_counter()
                report = run_demo(seed=seed, samples=15, out_dir=out, progress=False)
                print(f"   seed {seed}: {time.perf_counter() - t:6.1f} s ({report['timings_s']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
