"""Renders docs/rover.jpg, the README's picture: the simulated SOLERO on rocky ground.

Run: MUJOCO_GL=egl python docs/render_rover.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco

from solero.sim import Rover, Terrain


def main() -> None:
    rover = Rover(Terrain.rocks(seed=3, size=6.0), seed=0)
    rover.drive([(0.6, 0.0)], speed=0.1, timeout=10)
    renderer = mujoco.Renderer(rover.model, 480, 720)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    x, y, _ = rover.true_pose()
    cam.lookat[:] = [x, y, rover.data.qpos[2]]
    cam.distance, cam.azimuth, cam.elevation = 1.1, 140.0, -22.0
    renderer.update_scene(rover.data, cam)
    out = Path(__file__).resolve().parent / "rover.jpg"
    plt.imsave(out, renderer.render(), pil_kwargs={"quality": 85})
    print(out)


if __name__ == "__main__":
    main()
