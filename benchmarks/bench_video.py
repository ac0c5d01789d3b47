"""What a video costs: ``morphevo video spider --controller cpg --duration 10`` at 320 x 240 (and other
sizes), against raw MuJoCo stepping of the same simulation, with the time split into its stages.

Run: ``python benchmarks/bench_video.py [--repeat 3] [--sizes 320x240 640x480]``.

Per size, in one run: the command as a user runs it (a process, start-up included), the
same video through ``record_video`` with MuJoCo's default render quality (4096-pixel shadow map, 4-fold
multisampling: what videos used before) and with today's (a shadow map fitted to the picture, no
multisampling), the simulation alone (``Simulator.run``) and the raw stepping of it (``mj_step`` with
``nstep`` replaying the same controls, checked bit for bit). Each is the fastest wall time and the least
CPU time (this process and FFmpeg; steadier on a shared machine) of ``--repeat`` runs. The stages
(rendering per frame: scene update, drawing, pixel readback; encoding by the wheel's FFmpeg of
pre-rendered frames) are timed once each, for both qualities.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import mujoco
import numpy as np

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.physics import CONTROL_RATE
from morphevo.render import OffscreenRenderer, aim_tracking, ffmpeg_encoder, record_video
from morphevo.sim.simulate import Simulator

BODY, DURATION = "spider", 10.0
#: (samples, shadow size) of each render quality; None: fitted to the picture.
QUALITIES = {"MuJoCo default (before)": (4, 4096), "today": (0, None)}


def brain_of(body):
    """The brain ``morphevo video spider --controller cpg`` uses (seed 0, no sensory input)."""
    return random_cpg_brain(body, np.random.default_rng(0), sensory_gain=0.0, input_hinge=0)


def fastest(function, repeat: int) -> tuple[float, float]:
    """The fastest wall time of ``repeat`` calls and the least CPU time (this process and the processes it
    waited for, such as FFmpeg), in seconds; CPU time is the steadier number on a shared machine."""
    wall, cpu = float("inf"), float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), _cpu()
        function()
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, _cpu() - start_cpu)
    return wall, cpu


def _cpu() -> float:
    """CPU seconds of this process and of its children that have ended."""
    times = os.times()
    return times.user + times.system + times.children_user + times.children_system


class Controls:
    """A brain that records the targets of its controller, for the raw replay."""

    def __init__(self, brain) -> None:
        self.brain, self.targets = brain, []
        self.num_hinges = brain.num_hinges

    def controller(self):
        inner, targets = self.brain.controller(), self.targets

        class Recording:
            def control(self, sensors, dt):
                targets.append(np.array(inner.control(sensors, dt), dtype=float))
                return targets[-1]

            sensory_value = property(lambda self: inner.sensory_value)

        return Recording()


def raw_stepping(simulator: Simulator, controls: np.ndarray) -> mujoco.MjData:
    """Reset, then per control tick set ctrl and ``mj_step`` with ``nstep``: the bare physics."""
    model, data = simulator.model, mujoco.MjData(simulator.model)
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    for ctrl in controls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, simulator.physics.steps_per_tick)
    return data


def stages(simulator, brain, width: int, height: int, samples: int, shadow: int | None) -> dict[str, float]:
    """Milliseconds per frame to render (scene, drawing, readback), and seconds to encode the frames."""
    frames: list[np.ndarray] = []
    spent = [0.0]
    with OffscreenRenderer(simulator.model, width, height, samples=samples, shadow_size=shadow) as renderer:
        aim_tracking(renderer.camera, simulator.model)

        def observe(data: mujoco.MjData) -> None:
            start = time.perf_counter()
            frames.append(renderer.render(data))
            spent[0] += time.perf_counter() - start

        simulator.run(brain, DURATION, observe)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        encoder = ffmpeg_encoder(Path(tmp) / "v.mp4", width, height, CONTROL_RATE)
        for frame in frames:
            encoder.stdin.write(frame)
        encoder.communicate()
        encode_s = time.perf_counter() - start
    return {"render_ms": 1000 * spent[0] / len(frames), "encode_s": encode_s}


def command_seconds(width: int, height: int, repeat: int) -> float:
    """The fastest wall time of ``morphevo video`` as a process, start-up included."""
    morphevo = Path(sys.executable).with_name("morphevo")
    exe = str(morphevo) if morphevo.exists() else shutil.which("morphevo")
    with tempfile.TemporaryDirectory() as tmp:
        argv = [exe, "video", BODY, "--controller", "cpg", "--duration", f"{DURATION:g}"]
        argv += ["--width", str(width), "--height", str(height), "--out", f"{tmp}/walk.mp4"]
        return fastest(lambda: subprocess.run(argv, check=True, capture_output=True), repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sizes", nargs="+", default=["320x240", "640x480"])
    args = parser.parse_args()
    body = standard_body(BODY)
    simulator, brain = Simulator(body, "paper"), brain_of(body)
    recorder = Controls(brain)
    reference = simulator.run(recorder, DURATION)
    controls = np.array(recorder.targets)
    if not np.array_equal(raw_stepping(simulator, controls).qpos[:2], [reference.x[-1], reference.y[-1]]):
        raise SystemExit("the raw replay does not reproduce the simulation's physics")
    ticks = len(controls)
    raw = fastest(lambda: raw_stepping(simulator, controls), args.repeat)
    simulate = fastest(lambda: simulator.run(brain, DURATION), args.repeat)
    print(f"{BODY}, CPG brain, {DURATION:g} s = {ticks} ticks ({ticks + 1} frames at 20 fps), paper physics")
    print("wall s / CPU s (this process and FFmpeg), the fastest of each; ratios to raw stepping's")
    print(f"raw stepping {_show(raw, raw)}; simulation alone {_show(simulate, raw)}")
    for size in args.sizes:
        width, height = (int(v) for v in size.split("x"))
        print(f"\n{width} x {height}")
        print(f"  morphevo video (a process): {_show(command_seconds(width, height, args.repeat), raw)}")
        video = {}
        with tempfile.TemporaryDirectory() as tmp:
            for name, (samples, shadow) in QUALITIES.items():
                call = partial(record_video, body, brain, f"{tmp}/v.mp4", DURATION, width, height)
                video[name] = fastest(partial(call, samples=samples, shadow_size=shadow), args.repeat)
        for name, (samples, shadow) in QUALITIES.items():
            print(f"  record_video, {name}: {_show(video[name], raw)}")
            split = stages(simulator, brain, width, height, samples, shadow)
            print(
                f"    rendering {split['render_ms']:.1f} ms per frame; "
                f"encoding the frames alone {split['encode_s']:.2f} s"
            )
        (before_wall, before_cpu), (today_wall, today_cpu) = video.values()
        print(
            f"  record_video before / today: wall {before_wall / today_wall:.2f}, "
            f"CPU {before_cpu / today_cpu:.2f}"
        )


def _show(seconds: tuple[float, float], raw: tuple[float, float]) -> str:
    """Wall and CPU seconds with their ratios to raw stepping's."""
    (wall, cpu), (raw_wall, raw_cpu) = seconds, raw
    return f"{wall:.2f} s wall ({wall / raw_wall:.1f} x raw), {cpu:.2f} s CPU ({cpu / raw_cpu:.1f} x raw)"


if __name__ == "__main__":
    main()
