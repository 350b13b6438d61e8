"""The realistic profiles' per-pose arm errors, as the camera sees them (issue #20, item 8).

    python benchmarks/bench_sim_errors.py [--rigs 6]

1. The Magician: per realistic rig (300 ..), the backlash and J4 dead band drawn, and how far they
   move the tag from where the arm's reported joints put it over a 15-pose calibration session
   (RMS and max over the poses, mm).
2. The myCobot: per realistic eye-in-hand rig (700 ..), the ISO 9283 repeatability of the flange
   (mean plus three standard deviations of the distance from the mean position, 100 returns to one
   pose from another) and the zero offsets' absolute error at 12 planned views (RMS, max, mm).
3. ``--sources SEED ...``: the refined eye-in-hand calibration's error on those realistic rigs with
   each group of errors alone (12 poses x 3 frames, the same views): all, the camera's only, the
   arm's only, the arm's zero offsets only.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

os.environ.setdefault("ARMSTRONG_UTILS", "solutions")


def _header(title: str, columns: list[str]) -> None:
    print(f"\n## {title}\n")
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))


def magician(rigs: list[int]) -> None:
    from armstrong import sim
    from armstrong.calibration import plan_poses, sim_visibility
    from armstrong.robots.magician import forward
    from armstrong.transforms import make_transform, rot_z

    def T(joints, tool) -> np.ndarray:
        x, y, z, r = forward(*joints, tool=tool)
        return make_transform(rot_z(r, deg=True), [x, y, z])

    _header(
        "Magician, realistic: backlash and J4 dead band at the tag, 15 poses",
        ["rig", "backlash deg", "J4 band deg", "at the tag, RMS / max mm"],
    )
    for seed in rigs:
        world = sim.reset(seed, profile="realistic")
        arm, moved = world.arm, []
        for pose in plan_poses(15, seed=seed, visible=sim_visibility(world)):
            arm.move_to(*pose)
            joints = arm.get_pose().joints
            true = T(np.add(joints, arm._joint_error_deg()), arm.tool) @ world.rig.T_ee_tag
            moved.append(np.linalg.norm(true[:3, 3] - (T(joints, arm.tool) @ world.rig.T_ee_tag)[:3, 3]))
        e = world.errors
        rms = np.sqrt(np.mean(np.square(moved)))
        print(f"| {seed} | {e.backlash:.3f} | {e.r_repeatability:.3f} | {rms:.2f} / {max(moved):.2f} |", flush=True)


def mycobot(rigs: list[int]) -> None:
    from armstrong.calibration.eye_in_hand import view_poses
    from armstrong.robots.mycobot import coords_from_transform, forward
    from armstrong.sim.eye_in_hand import EyeInHandWorld

    _header(
        "myCobot 320, realistic: repeatability (ISO 9283) and zero offsets' error at 12 views",
        ["rig", "repeatability mm", "zero offsets at the flange, RMS / max mm"],
    )
    for seed in rigs:
        world = EyeInHandWorld(seed, profile="realistic")
        arm = world.arm
        views = view_poses(12, world.rig.T_base_marker, seed=seed, plan=arm.plan_coords)
        offsets = []
        for view in views:
            q = arm.plan_coords(coords_from_transform(view))
            true = forward(q + np.asarray(world.errors.joint_offsets), arm.model)
            offsets.append(np.linalg.norm(true[:3, 3] - forward(q, arm.model)[:3, 3]))
        a, b = arm.plan_coords(coords_from_transform(views[0])), arm.plan_coords(coords_from_transform(views[1]))
        seen = []
        for _ in range(100):
            arm.send_angles(b, 50)
            arm.send_angles(a, 50)
            seen.append(arm.true_T_base_ee()[:3, 3])
        d = np.linalg.norm(np.array(seen) - np.mean(seen, axis=0), axis=1)
        rms = np.sqrt(np.mean(np.square(offsets)))
        print(f"| {seed} | {d.mean() + 3 * d.std():.2f} | {rms:.2f} / {max(offsets):.2f} |", flush=True)


def sources(seeds: list[int]) -> None:
    import warnings
    from dataclasses import replace

    from armstrong.calibration import eye_in_hand as eih
    from armstrong.sim.eye_in_hand import EyeInHandWorld
    from armstrong.transforms import pose_error

    _header(
        "eye-in-hand, realistic: the refined T_ee_camera's error by source, 12 poses x 3 frames",
        ["rig", "errors on", "error deg / mm", "95 % bound deg / mm"],
    )
    for seed in seeds:
        drawn = EyeInHandWorld(seed, profile="realistic").errors
        groups = {
            "all": drawn,
            "camera": replace(drawn, joint_offsets=(0.0,) * 6, joint_sigma=0.0),
            "arm": replace(drawn, focal=0.0, principal_point=(0.0, 0.0), blur=0.0),
            "zero offsets": replace(drawn, focal=0.0, principal_point=(0.0, 0.0), blur=0.0, joint_sigma=0.0),
        }
        for name, errors in groups.items():
            world = EyeInHandWorld(seed, profile="realistic")
            world.errors = world.arm.errors = errors
            samples = eih.collect_samples(world, 12, frames=3, seed=seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                X, M = eih.refine(samples)
            r, t = pose_error(X, world.rig.T_ee_camera)
            b = eih.bounds(samples, X, M)["uncertainty"]
            print(
                f"| {seed} | {name} | {r:.2f} / {t:.2f} | {b['rotation_deg']:.2f} / {b['translation_mm']:.2f} |",
                flush=True,
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, default=6)
    parser.add_argument("--sources", type=int, nargs="+", metavar="SEED", help="only table 3, on these rigs")
    args = parser.parse_args()
    if args.sources:
        sources(args.sources)
        return
    with open("/proc/loadavg") as f:
        print("load", " ".join(f.read().split()[:3]))
    magician(list(range(300, 300 + args.rigs)))
    mycobot(list(range(700, 700 + args.rigs)))


if __name__ == "__main__":
    main()
