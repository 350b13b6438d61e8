"""Benchmark: ``armstrong calibrate --format visp`` on ViSP's real Franka recordings, against ViSP's published answers.

Run ``python benchmarks/bench_visp.py [--eye-in-hand DIR] [--eye-to-hand DIR]``. ``--eye-in-hand``
defaults to the shared copy ``../shared/data/visp-eye-in-hand``; ``--eye-to-hand`` is ViSP's
``apps/calibration/hand-eye/data-eye-to-hand`` from a checkout of lagadic/visp (commit efb30f05a;
GPL data: read in place, never copied into the kit). The eye-to-hand folder is solved twice: with
the folder's factory intrinsics, and with the calibrated ones ViSP's tutorial used for its answer
(a temporary copy whose ``franka_camera.xml`` holds them).

It prints docs/methods.md's table: each method's distance from ViSP's answer (rotation deg,
translation mm), the chosen estimate's 95 % bound, the Cramér-Rao bound of the corner noise the fit
leaves, and the corner residuals and view disagreement that explain them.

ViSP's answers and the tutorial's intrinsics, from lagadic/visp at efb30f05a:

- eMc (eye-in-hand): ``doc/tutorial/calibration/tutorial-calibration-extrinsic-eye-in-hand.dox``
  (also in the shared folder's README), as a ``vpPoseVector`` (m, θu rad);
- rMc (eye-to-hand): ``doc/tutorial/calibration/tutorial-calibration-extrinsic-eye-to-hand.dox``,
  ``franka_rPc.yaml``;
- the calibrated intrinsics (px, py, u0, v0, kud, kdu): the same page, "Camera parameters used to
  compute the pose".
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from armstrong.transforms import make_transform, pose_error, rotation_from_axis_angle

ROOT = Path(__file__).resolve().parents[1]
EYE_IN_HAND = ROOT / ".." / "shared" / "data" / "visp-eye-in-hand"
#: ViSP's published answers, as vpPoseVector (tx ty tz in m, θu in rad).
VISP_eMc = [0.05771519632, -0.03392488515, -0.04227690244, 0.001783530191, 0.009173747947, 1.581782359]
VISP_rMc = [0.9540358034, -0.05123574465, 0.4762201018, -1.104108108, -1.112745553, 1.289540899]
#: The intrinsics ViSP's eye-to-hand tutorial computed rMc with (its calibration, with distortion).
TUTORIAL_INTRINSICS = {
    "px": "601.0670294",
    "py": "602.4186662",
    "u0": "321.3921431",
    "v0": "236.8025954",
    "kud": "0.05663697965",
    "kdu": "-0.05584121348",
}


def _pose_vector(values: list[float]) -> np.ndarray:
    return make_transform(rotation_from_axis_angle(np.array(values[3:])), 1000.0 * np.array(values[:3]))


def _calibrate(folder: Path) -> dict:
    """The CLI's own ``--json`` report (a subprocess: exactly what a user runs)."""
    out = Path(tempfile.mkdtemp()) / "calibration.json"
    command = [sys.executable, "-m", "armstrong", "calibrate", str(folder), "--format", "visp", "--json"]
    # the three-pose method is the student's exercise: the reference's here, where this checkout has it
    reference = "solutions" if (ROOT / "solutions" / "utils.py").is_file() else ""
    env = {**os.environ, "ARMSTRONG_UTILS": os.environ.get("ARMSTRONG_UTILS") or reference}
    done = subprocess.run([*command, "--out", str(out)], capture_output=True, text=True, check=False, env=env)
    if done.returncode != 0:
        raise SystemExit(f"armstrong calibrate {folder} failed: {done.stderr.strip()}")
    return json.loads(done.stdout)


def _with_tutorial_intrinsics(folder: Path) -> Path:
    """A temporary copy of ``folder`` whose camera file holds the tutorial's calibrated intrinsics."""
    copy = Path(tempfile.mkdtemp()) / folder.name
    shutil.copytree(folder, copy)
    xml = copy / "franka_camera.xml"
    text = xml.read_text(encoding="utf-8")
    for name, value in TUTORIAL_INTRINSICS.items():
        text, count = re.subn(rf"<{name}>[^<]*</{name}>", f"<{name}>{value}</{name}>", text, count=1)
        if count != 1:
            raise SystemExit(f"{xml} has no <{name}>: is it ViSP's franka_camera.xml?")
    xml.write_text(text.replace("perspectiveProjWithoutDistortion", "perspectiveProjWithDistortion"), encoding="utf-8")
    return copy


def _column(report: dict, published: np.ndarray) -> dict[str, tuple[float, float]]:
    transform = "T_ee_camera" if report["configuration"] == "eye_in_hand" else "T_base_camera"
    rows = {name: pose_error(np.array(T), published) for name, T in report["estimates"].items()}
    rows["chosen: " + report["method"]] = pose_error(np.array(report[transform]), published)
    rows["95 % bound of the chosen"] = tuple(report["uncertainty"][k] for k in ("rotation_deg", "translation_mm"))
    rows["Cramér-Rao bound, fitted corner noise (RMS)"] = (
        report["floor"]["rotation_deg"],
        report["floor"]["translation_mm"],
    )
    return rows


def _explain(label: str, report: dict) -> str:
    r, t = (np.array(report["residuals"][k]) for k in ("rotation_deg", "translation_mm"))
    px = report["reprojection_px"]
    return (
        f"- {label}: each view alone fits its corners to {px['each_view_alone']:.2f} px RMS, the hand-eye model "
        f"(refined) to {px['model']:.2f} px; the views disagree by {np.sqrt(np.mean(r**2)):.3f} deg, "
        f"{np.sqrt(np.mean(t**2)):.2f} mm RMS (mean {r.mean():.3f} deg, {t.mean():.2f} mm); "
        f"corner noise left {report['floor']['corner_noise_px']:.3f} px; verdict "
        f"{[v['code'] for v in report['verdict']]}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eye-in-hand", type=Path, default=EYE_IN_HAND, help="ViSP's data-eye-in-hand folder")
    parser.add_argument("--eye-to-hand", type=Path, help="ViSP's data-eye-to-hand folder (a lagadic/visp checkout)")
    args = parser.parse_args(argv)
    columns, notes = {}, []
    if (args.eye_in_hand / "franka_camera.xml").is_file():
        report = _calibrate(args.eye_in_hand)
        columns["eye-in-hand eMc"] = _column(report, _pose_vector(VISP_eMc))
        notes.append(_explain("eye-in-hand", report))
    else:
        print(f"no eye-in-hand folder at {args.eye_in_hand}: that column is left out", file=sys.stderr)
    if args.eye_to_hand is not None:
        for label, folder in (
            ("eye-to-hand rMc, folder's intrinsics", args.eye_to_hand),
            ("eye-to-hand rMc, ViSP's tutorial intrinsics", _with_tutorial_intrinsics(args.eye_to_hand)),
        ):
            report = _calibrate(folder)
            columns[label] = _column(report, _pose_vector(VISP_rMc))
            notes.append(_explain(label, report))
    if not columns:
        print("nothing to measure: give --eye-in-hand and/or --eye-to-hand", file=sys.stderr)
        return 2
    names = list(dict.fromkeys(name for rows in columns.values() for name in rows))
    print("| method | " + " | ".join(f"{c} (deg) | (mm)" for c in columns) + " |")
    print("|---|" + "---|---|" * len(columns))
    for name in names:
        cells = [f"{rows[name][0]:.3f} | {rows[name][1]:.2f}" if name in rows else "- | -" for rows in columns.values()]
        print(f"| `{name}` | " + " | ".join(cells) + " |")
    print()
    print("\n".join(notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
