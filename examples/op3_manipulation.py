"""Closed loop: a trained model drives the OP3 shoulders from head-camera images (simulation).

    python examples/op3_manipulation.py                       # trains the `quick` preset first
    python examples/op3_manipulation.py --quick               # the same, smaller: seconds
    python examples/op3_manipulation.py --run RUN_DIR --model 4 --out out/op3_manipulation

``RUN_DIR`` is the ``--out`` folder of ``humanlike op3 train`` (its ``models/`` holds one file
per model and joint; roll and, if trained, pitch models are both used). The script renders the
held-out orange-ball manipulation, lets the model's shoulder predictions drive both arms (elbow
from the teleoperated reference), and writes

- ``op3_manipulation.html``: the meshcat scene (robot, table, ball) animated, self-contained;
- ``op3_closed_loop.png``: shoulder joints, reference vs predicted vs simulated;
- ``op3_camera.png``: a strip of the head-camera frames the model saw.

Without ``--run`` it first trains the `quick` preset (seconds, a poor model: it checks the
pipeline, it does not show skill). ``--quick`` trains that preset on 20 frames for one epoch
and runs the first 30 frames of the manipulation (it ends before the lift: nothing is
grasped); for checking that the script works. ``--no-viewer`` skips meshcat (HTML) and writes
the plots.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def load_models(run: Path, model: int) -> dict:
    from humanlike.op3.models import load_model

    models = {}
    for joint in ("roll", "pitch"):
        p = run / "models" / f"model{model}_{joint}.safetensors"
        if p.is_file():
            models[joint] = load_model(p)[0]
    if not models:
        raise SystemExit(
            f"no model{model}_roll/pitch.safetensors under {run / 'models'}; run "
            f"`humanlike op3 train --models {model} --out {run}` first"
        )
    return models


def plot(result, robot, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for ax, (label, joint) in zip(
        axes, [("roll", "r_sho_roll"), ("pitch", "r_sho_pitch"), (None, "r_el")], strict=True
    ):
        i = robot.joint_index(joint)
        ax.plot(result.reference[:, i], "k-", label="reference (teleoperated)")
        ax.plot(result.q[:, i], "b-", label="simulated (closed loop)")
        if label in result.predicted:
            ax.plot(result.predicted[label], "r.", ms=3, label="model prediction")
        ax.set_ylabel(f"{joint} [rad]")
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("frame")
    fig.suptitle(f"closed loop on the orange-ball manipulation, grasped: {result.grasped}")
    fig.tight_layout()
    fig.savefig(out / "op3_closed_loop.png", dpi=90)
    plt.close(fig)
    if result.images is not None:
        idx = np.linspace(0, len(result.images) - 1, 6).astype(int)
        plt.imsave(out / "op3_camera.png", np.concatenate([result.images[i] for i in idx], 1))


def export_meshcat(result, robot, out: Path) -> Path | None:
    import meshcat.geometry as g

    from humanlike.op3.render import _TABLE_COLOR
    from humanlike.op3.scene import TABLE_CENTER, TABLE_SIZE
    from humanlike.viz import Viewer

    with Viewer(robot) as viewer:
        T = np.eye(4)
        T[:3, 3] = TABLE_CENTER
        color = int("".join(f"{int(c * 255):02x}" for c in _TABLE_COLOR), 16)
        viewer.vis["scene"]["table"].set_object(
            g.Box(TABLE_SIZE), g.MeshLambertMaterial(color=color)
        )
        viewer.vis["scene"]["table"].set_transform(T)
        poses = np.tile(np.eye(4), (len(result.q), 1, 1))
        poses[:, :3, 3] = result.object_center
        viewer.animate(result.q, dt=0.1, swivel=False, frames={"object": poses})
        spec = result.object.spec
        rgb = int("".join(f"{int(c * 255):02x}" for c in spec.color), 16)
        viewer.vis["frames"]["object"].set_object(
            g.Sphere(spec.size[0]), g.MeshLambertMaterial(color=rgb)
        )
        return viewer.export_html(out / "op3_manipulation.html")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=None, help="output folder of `op3 train`")
    ap.add_argument(
        "--model", type=int, default=4, choices=range(1, 7), metavar="{1..6}", help="model number"
    )
    ap.add_argument("--out", type=Path, default=Path("out/op3_manipulation"))
    ap.add_argument("--no-viewer", action="store_true", help="no meshcat / HTML export")
    ap.add_argument(
        "--quick", action="store_true", help="train 1 epoch on 20 frames, run 30 frames"
    )
    args = ap.parse_args(argv)
    # checked before the training and the run (a FileExistsError at their end before)
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out: expected a folder (or a new path), got the file {args.out}")
    if args.run is not None and not (args.run / "models").is_dir():
        ap.error(f"--run: expected the --out folder of `humanlike op3 train`, got {args.run}")

    import torch

    torch.set_num_threads(1)
    from humanlike.op3 import load_op3
    from humanlike.op3.closed_loop import run_closed_loop

    run = args.run
    if run is None:
        from humanlike.op3.train import preset, run_training

        run = Path(tempfile.mkdtemp(prefix="op3_quick_"))
        print(f"no --run given: training the quick preset into {run} (a poor model)")
        small = {"epochs": 1, "n_images": 20, "n_test_images": 8} if args.quick else {}
        run_training(preset("quick", models=(args.model,), progress=False, **small), run)
    models = load_models(run, args.model)
    robot = load_op3()
    max_frames = 30 if args.quick else None
    result = run_closed_loop(models, robot, keep_images=True, max_frames=max_frames)
    args.out.mkdir(parents=True, exist_ok=True)
    plot(result, robot, args.out)
    print(
        f"model {args.model} drives {sorted(models)}; {len(result.q)} frames; grasped: "
        f"{result.grasped}"
    )
    for joint, v in result.rms.items():
        print(f"  RMS deviation from the teleoperated reference, r_{joint}: {v:.4f} rad")
    if not args.no_viewer:
        html = export_meshcat(result, robot, args.out)
        print(f"meshcat scene: {html}")
    print(f"plots: {args.out / 'op3_closed_loop.png'}, {args.out / 'op3_camera.png'}")


if __name__ == "__main__":
    main()
