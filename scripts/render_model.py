"""Render a model folder's scene.xml at its `home` keyframe to a PNG (the model READMEs' picture).

Usage: python scripts/render_model.py models/car [--out models/car/car.png]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
from PIL import Image  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    model = mujoco.MjModel.from_xml_path(str(args.folder / "scene.xml"))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    data.mocap_pos[:] = (30.0, 30.0, 0.0)  # the scene's human, out of the picture
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (0.2, 0.0, 0.15)
    camera.distance, camera.azimuth, camera.elevation = 1.8, -140.0, -25.0
    with mujoco.Renderer(model, 480, 640) as renderer:
        renderer.update_scene(data, camera)
        image = renderer.render()
    out = args.out or args.folder / f"{args.folder.name}.png"
    Image.fromarray(image).save(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
