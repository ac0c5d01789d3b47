"""One closed-loop evaluation in MuJoCo (docs/paper-notes.md section 5).

The controller is called at 20 Hz with the core IMU's readings and the hinge angles; between two ticks
MuJoCo integrates in C (``mj_step`` with ``nstep``), with no Python per physics step. The IMU readings
are MuJoCo's sensor values of the last physics step (one timestep old); the hinge angles and the
trajectory samples are the state at the tick.

A controller whose targets do not depend on the sensors (``plan``: a CPG at sensory gain 0, as in
evolution) runs open loop when nothing observes the run: its targets are computed first, then MuJoCo's
``rollout`` steps the physics through them in C, with no Python per tick or per step; the trajectory
and any failure are the closed loop's, bit for bit. A run in which MuJoCo warns (``rollout`` stops at a
warning) is stepped again tick by tick, which gives the closed loop's failure and message.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np
from mujoco import rollout

from morphevo.body.body import Body
from morphevo.body.mjcf import IMU_SENSORS, build_model
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.limits import MAX_DURATION, check_at_most
from morphevo.physics import (
    CONTROL_RATE,
    SAMPLE_RATE,
    TICKS_PER_SAMPLE,
    PhysicsSettings,
    physics_settings,
)
from morphevo.sim.controller import Brain, Controller, Sensors
from morphevo.sim.trajectory import Trajectory

#: MuJoCo warnings that make an evaluation fail. On a bad qpos, qvel or qacc MuJoCo also resets the
#: state (its time goes back), which the loop checks per tick; full buffers are checked at the end.
_FAILURES = {
    "contact buffer full": mujoco.mjtWarning.mjWARN_CONTACTFULL,
    "constraint buffer full": mujoco.mjtWarning.mjWARN_CNSTRFULL,
    "bad qpos": mujoco.mjtWarning.mjWARN_BADQPOS,
    "bad qvel": mujoco.mjtWarning.mjWARN_BADQVEL,
    "bad qacc": mujoco.mjtWarning.mjWARN_BADQACC,
    "bad ctrl": mujoco.mjtWarning.mjWARN_BADCTRL,
}
_FAILURE_INDEX = np.array([int(w) for w in _FAILURES.values()])

#: The most physics steps of one ``rollout`` call: its states, which it writes at every step, take
#: at most ``_CHUNK_STEPS`` x nstate x 8 bytes (about 10 MB for the largest bodies).
_CHUNK_STEPS = 2**14
_FULL_PHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)

#: Called at every control tick (before the controller) and once at the end, with the simulation's data.
Observer = Callable[[mujoco.MjData], None]


def _yaw(quaternion: np.ndarray) -> float:
    """Rotation about the world's z of a unit quaternion (w, x, y, z), rad."""
    w, x, y, z = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def control_ticks(duration: float) -> int:
    """Control ticks in ``duration`` seconds, which must be a positive multiple of the sample period
    and at most ``MAX_DURATION`` (docs/limits.md)."""
    check_at_most("duration", duration, MAX_DURATION, " s")
    periods = duration * SAMPLE_RATE
    if not (math.isfinite(periods) and periods >= 1 - 1e-9 and abs(periods - round(periods)) < 1e-6):
        raise MorphevoError(f"duration {duration!r} s is not a positive multiple of {1 / SAMPLE_RATE:g} s")
    return round(periods) * TICKS_PER_SAMPLE


class Simulator:
    """A body's MuJoCo model, built once; ``run`` evaluates a brain on it as often as asked.

    ``model`` and ``data`` are MuJoCo's; ``data`` is reset at the start of every run.
    """

    def __init__(self, body: Body, physics: str | PhysicsSettings = "paper") -> None:
        self.body = body
        self.physics = physics_settings(physics)
        self.model = build_model(body, self.physics)
        self.data = mujoco.MjData(self.model)
        self._hinge_qpos = np.array([self.model.joint(h.path).qposadr[0] for h in body.hinges], dtype=np.intp)
        # The IMU's sensors are consecutive in sensordata: one slice for all, then one per sensor in it.
        dims = [self.model.sensor(n).dim[0] for n in IMU_SENSORS]
        start, ends = self.model.sensor(IMU_SENSORS[0]).adr[0], np.cumsum(dims)
        parts = tuple(slice(end - dim, end) for end, dim in zip(ends, dims, strict=True))
        self._imu = (slice(start, start + ends[-1]), parts)

    def run(self, brain: Brain, duration: float = 30.0, observe: Observer | None = None) -> Trajectory:
        """Simulate ``duration`` seconds under a fresh controller of ``brain``; samples at 5 Hz.

        Raises ``EvaluationError`` when the physics diverges, MuJoCo warns, or the controller fails.
        NumPy's floating-point warnings are off during the run: a controller whose numbers overflow is
        caught by its own checks or by the check of its targets.
        """
        n_hinges = len(self.body.hinges)
        if brain.num_hinges != n_hinges:
            raise MorphevoError(f"the brain drives {brain.num_hinges} hinges, the body has {n_hinges}")
        n_ticks = control_ticks(duration)
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        controller = brain.controller()
        plan = getattr(controller, "plan", None)
        with np.errstate(all="ignore"):
            planned = plan(n_ticks, 1.0 / CONTROL_RATE) if plan is not None and observe is None else None
            if planned is None:
                poses, s = self._loop(controller, n_ticks, observe)
            else:
                poses, s = self._open_loop(*planned, n_ticks)
        if data.warning.number[_FAILURE_INDEX].any():  # a full contact or constraint buffer
            self._fail(0.0)
        x, y, z = poses[:, :3].T
        heading = np.array([_yaw(quaternion) for quaternion in poses[:, 3:]])
        return Trajectory(
            t=np.arange(len(poses)) / SAMPLE_RATE,
            x=x,
            y=y,
            z=z,
            heading=heading,
            theta=np.degrees(np.arctan2(y, x)),
            tick_t=np.arange(n_ticks) * (1.0 / CONTROL_RATE),
            s=s,
        )

    def _loop(
        self, controller: Controller, n_ticks: int, observe: Observer | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The control loop: the core's pose (position, quaternion) at every sample and s at every tick."""
        model, data, n_hinges = self.model, self.data, len(self.body.hinges)
        nstep, dt, half_step = self.physics.steps_per_tick, 1.0 / CONTROL_RATE, self.physics.timestep / 2
        imu, (accelerometer, gyro, orientation) = self._imu
        hinge_qpos, step = self._hinge_qpos, mujoco.mj_step
        qpos, ctrl, sensordata = data.qpos, data.ctrl, data.sensordata  # views of MuJoCo's own arrays
        control, zeros = controller.control, np.zeros(n_hinges)
        poses = np.empty((n_ticks // TICKS_PER_SAMPLE + 1, 7))
        s = np.empty(n_ticks)
        for tick in range(n_ticks + 1):
            if observe is not None:
                observe(data)
            if tick % TICKS_PER_SAMPLE == 0:
                poses[tick // TICKS_PER_SAMPLE] = qpos[:7]
            if tick == n_ticks:
                break
            reading = sensordata[imu].copy()
            sensors = Sensors(
                tick * dt,
                reading[accelerometer],
                reading[gyro],
                reading[orientation],
                qpos[hinge_qpos],
                qpos[:3].copy(),
            )
            try:
                targets = np.asarray(control(sensors, dt), dtype=float)
            except EvaluationError as exc:
                raise EvaluationError(f"controller failed at t = {tick * dt:.2f} s: {exc}") from exc
            if targets.shape != (n_hinges,) or not targets.dot(zeros) == 0:  # NaN for inf or NaN
                raise EvaluationError(f"controller returned bad targets at t = {tick * dt:.2f} s: {targets}")
            s[tick] = controller.sensory_value
            ctrl[:] = targets
            step(model, data, nstep)
            if data.time < (tick + 1) * dt - half_step:  # MuJoCo met a bad qpos, qvel or qacc and reset
                self._fail(tick * dt)
        return poses, s

    def _open_loop(
        self, targets: np.ndarray, failure: EvaluationError | None, n_ticks: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``_loop`` for planned ``targets`` (s = 0 at every tick): the physics steps through them and
        stops where the closed loop would, at a failing physics step, at bad targets, or at the tick
        of ``failure`` (the controller's error there; the plan holds the ticks before it)."""
        n_hinges = len(self.body.hinges)
        if targets.ndim != 2 or targets.shape[1] != n_hinges or (len(targets) != n_ticks and failure is None):
            raise MorphevoError(f"the controller planned targets of shape {targets.shape}, {n_ticks} ticks")
        poses = np.empty((n_ticks // TICKS_PER_SAMPLE + 1, 7))
        finite = np.isfinite(targets).all(axis=1)
        good = len(targets) if finite.all() else int(np.argmin(finite))
        if not self._roll_out(targets[:good], poses):
            self._step_through(targets[:good], poses)
        dt = 1.0 / CONTROL_RATE
        if good < len(targets):
            bad = targets[good]
            raise EvaluationError(f"controller returned bad targets at t = {good * dt:.2f} s: {bad}")
        if failure is not None:
            raise EvaluationError(f"controller failed at t = {good * dt:.2f} s: {failure}") from failure
        poses[-1] = self.data.qpos[:7]
        return poses, np.zeros(n_ticks)

    def _roll_out(self, targets: np.ndarray, poses: np.ndarray) -> bool:
        """Step the physics through ``targets`` (one row per tick, held for its steps) with MuJoCo's
        ``rollout``, in chunks of whole samples, and fill ``poses`` at the samples' ticks; False when
        MuJoCo warned (before or during the run), which leaves the physics to ``_step_through``.

        A chunk starts from the last one's state and warm start, so the steps are those of
        ``mj_step(model, data, nstep)`` tick by tick, bit for bit.
        """
        model, data, nstep = self.model, self.data, self.physics.steps_per_tick
        if data.warning.number.any():
            return False
        nstate = mujoco.mj_stateSize(model, _FULL_PHYSICS)
        start = np.empty((1, nstate))
        mujoco.mj_getState(model, data, start[0], _FULL_PHYSICS)
        warmstart = data.qacc_warmstart.reshape(1, -1).copy()
        qpos = slice(1, 8)  # the core's pose in the state: time, then qpos
        ticks = max(TICKS_PER_SAMPLE, _CHUNK_STEPS // nstep // TICKS_PER_SAMPLE * TICKS_PER_SAMPLE)
        roller = rollout.Rollout(nthread=0)
        poses[0] = data.qpos[:7]
        for first in range(0, len(targets), ticks):
            chunk = targets[first : first + ticks]
            steps = len(chunk) * nstep
            control = np.repeat(chunk, nstep, axis=0).reshape(1, steps, -1)
            states = np.empty((1, steps, nstate))
            roller.rollout(
                [model],
                [data],
                start,
                control,
                control_spec=_CTRL,
                skip_checks=True,
                nstep=steps,
                initial_warmstart=warmstart,
                state=states,
            )
            if data.warning.number.any():
                mujoco.mj_resetData(model, data)
                mujoco.mj_forward(model, data)
                return False
            sampled = np.arange(TICKS_PER_SAMPLE, len(chunk) + 1, TICKS_PER_SAMPLE)
            poses[(first + sampled) // TICKS_PER_SAMPLE] = states[0, sampled * nstep - 1, qpos]
            start[0] = states[0, -1]
            warmstart[0] = data.qacc_warmstart
        return True

    def _step_through(self, targets: np.ndarray, poses: np.ndarray) -> None:
        """The physics through ``targets`` tick by tick (``mj_step`` with nstep, the time check), from
        the reset state: where a run that MuJoCo warned in fails as the closed loop does."""
        model, data = self.model, self.data
        nstep, dt, half_step = self.physics.steps_per_tick, 1.0 / CONTROL_RATE, self.physics.timestep / 2
        qpos, ctrl, step = data.qpos, data.ctrl, mujoco.mj_step
        for tick in range(len(targets)):
            if tick % TICKS_PER_SAMPLE == 0:
                poses[tick // TICKS_PER_SAMPLE] = qpos[:7]
            ctrl[:] = targets[tick]
            step(model, data, nstep)
            if data.time < (tick + 1) * dt - half_step:  # MuJoCo met a bad qpos, qvel or qacc and reset
                self._fail(tick * dt)

    def _fail(self, t: float) -> None:
        """Raise ``EvaluationError`` naming the MuJoCo warnings raised since ``t``."""
        warnings = self.data.warning.number
        warned = ", ".join(name for name, index in _FAILURES.items() if warnings[int(index)])
        raise EvaluationError(f"physics diverged after t = {t:.2f} s (MuJoCo warning: {warned})")


def simulate(
    body: Body, brain: Brain, duration: float = 30.0, physics: str | PhysicsSettings = "paper"
) -> Trajectory:
    """Build the model of ``body`` and evaluate ``brain`` on it once (see ``Simulator``)."""
    return Simulator(body, physics).run(brain, duration)
