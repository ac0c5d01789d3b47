"""Bare ``mj_step`` of the same bodies under several MuJoCo versions: CPU seconds per version, side by side.

Each version runs in its own virtual environment (``--venvs DIR``; a missing one is made there with
``python -m venv`` and ``pip install mujoco==VERSION``) and its own process. Every version steps the same
MJCF files, written once by ``morphevo export-mjcf --physics paper`` (this tree's ``build_mjcf``, RK4 at
1 ms): from the reset state, ``--steps`` physics steps with sinusoidal controls set every 50 steps (20 Hz,
as an evaluation sets them; hinge i at phase i, 1 Hz, +-0.5 rad), ``mj_step(model, data, 50)`` per
control tick, timed in process CPU seconds around the stepping alone. Rounds alternate the versions
(round r runs every version once, in turn), so that the load of other work on a shared host falls on
all of them alike; the table gives each version's range over the rounds and the median ratio of each
version to the newest, round by round.

Bodies: ``genome:K``, the random genome of ``morphevo random-genome --seed K``, and the standard bodies
by name.

Run: ``python benchmarks/bench_mujoco_versions.py --venvs DIR [--versions 3.1.6 3.2.7 3.3.7 4.0.1 4.2.0]
[--bodies genome:106 spider genome:101] [--rounds 3] [--steps 20000]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from morphevo.body.io import standard_body
from morphevo.body.mjcf import build_mjcf
from morphevo.genome.genome import develop, random_genome

VERSIONS = ["3.1.6", "3.2.7", "3.3.7", "4.0.1", "4.2.0"]
BODIES = ["genome:106", "spider", "genome:101"]
#: Physics steps per control tick (paper physics: RK4 at 1 ms, 20 Hz control).
STEPS_PER_TICK = 50

#: What each version's process runs: argv = steps, steps per tick, then the MJCF files; prints one JSON line.
STEPPER = """
import json, math, sys, time
import mujoco
import numpy as np

steps, nstep, paths = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
out = {"version": mujoco.__version__, "seconds": [], "qpos": []}
for path in paths:
    model = mujoco.MjModel.from_xml_path(path)
    data = mujoco.MjData(model)
    ticks = steps // nstep
    t = np.arange(ticks)[:, None] * (nstep * model.opt.timestep)
    controls = 0.5 * np.sin(2 * math.pi * t + np.arange(model.nu)[None, :])
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    start = time.process_time()
    for control in controls:
        data.ctrl[:] = control
        mujoco.mj_step(model, data, nstep)
    out["seconds"].append(time.process_time() - start)
    out["qpos"].append(float(data.qpos[0]))
print(json.dumps(out))
"""


def body_of(name: str):
    """A standard body, or ``genome:K``: the body of ``morphevo random-genome --seed K``."""
    if name.startswith("genome:"):
        return develop(random_genome(np.random.default_rng(int(name.removeprefix("genome:")))))[0]
    return standard_body(name)


def venv_python(venvs: Path, version: str) -> Path:
    """The interpreter of DIR/mujoco-VERSION, made (``venv`` + ``pip install mujoco==VERSION``) if missing."""
    home = venvs / f"mujoco-{version}"
    python = home / "bin" / "python"
    if not python.exists():
        print(f"making {home} (pip install mujoco=={version})", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(home)], check=True)
        subprocess.run(
            [str(python), "-m", "pip", "install", "--quiet", f"mujoco=={version}"], check=True, env=os.environ
        )
    return python


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--venvs", type=Path, required=True, help="folder of the versions' environments")
    parser.add_argument("--versions", nargs="+", default=VERSIONS)
    parser.add_argument("--bodies", nargs="+", default=BODIES)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()

    pythons = {version: venv_python(args.venvs, version) for version in args.versions}
    bodies = {name: body_of(name) for name in args.bodies}
    with tempfile.TemporaryDirectory() as folder:
        script, paths = Path(folder) / "step.py", []
        script.write_text(STEPPER)
        for name, body in bodies.items():
            paths.append(Path(folder) / f"{name.replace(':', '-')}.xml")
            paths[-1].write_text(build_mjcf(body, "paper"))
        seconds = {version: [] for version in args.versions}
        finals = {}
        print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
        for _ in range(args.rounds):
            for version, python in pythons.items():
                command = [str(python), str(script), str(args.steps), str(STEPS_PER_TICK), *map(str, paths)]
                result = json.loads(
                    subprocess.run(command, check=True, capture_output=True, text=True).stdout
                )
                if result["version"] != version:
                    raise SystemExit(f"{python} runs MuJoCo {result['version']}, not {version}")
                seconds[version].append(result["seconds"])
                finals[version] = result["qpos"]
        print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")

    newest = args.versions[-1]
    print(
        f"bare mj_step, {args.steps} steps of RK4 at 1 ms (paper physics), sinusoidal controls at 20 Hz, "
        f"CPU seconds over {args.rounds} alternating rounds (min-max); ratio: median over the rounds of "
        f"the version's seconds / {newest}'s"
    )
    print("| body | " + " | ".join(f"MuJoCo {v}" for v in args.versions) + f" | oldest / {newest} |")
    print("|---|" + "---|" * (len(args.versions) + 1))
    for b, (name, body) in enumerate(bodies.items()):
        cells = []
        for version in args.versions:
            times = [round_[b] for round_ in seconds[version]]
            ratio = np.median([t / n[b] for t, n in zip(times, seconds[newest], strict=True)])
            cells.append(
                f"{min(times):.2f}-{max(times):.2f}" + ("" if version == newest else f" ({ratio:.2f}x)")
            )
        oldest = np.median(
            [o[b] / n[b] for o, n in zip(seconds[args.versions[0]], seconds[newest], strict=True)]
        )
        label = f"{name} ({body.num_modules} modules, {len(body.hinges)} hinges)"
        print(f"| {label} | " + " | ".join(cells) + f" | {oldest:.2f} |")
    print(
        "final core x per version (m; chaotic motion: versions differ): "
        + "; ".join(f"{v}: " + ", ".join(f"{x:.4f}" for x in finals[v]) for v in args.versions)
    )


if __name__ == "__main__":
    main()
