"""Physics settings: the presets, specs (text) and their errors, and what reaches the MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.body.mjcf import build_mjcf, build_model
from morphevo.errors import MorphevoError
from morphevo.evolve.settings import EvolutionSettings
from morphevo.limits import MAX_SOLVER_ITERATIONS
from morphevo.physics import (
    INTEGRATORS,
    PHYSICS_PRESETS,
    SOLVER_ITERATIONS,
    SOLVER_TOLERANCE,
    PhysicsSettings,
    physics_settings,
    recorded_physics,
)
from morphevo.sim.simulate import Simulator
from morphevo.sim.sine import SineBrain
from morphevo.steering.steer import SteeringSetup

#: Whole numbers of physics steps in the 0.05 s control period.
_STEPS = (1, 2, 4, 5, 10, 20, 25, 40, 50, 100, 500)


def test_the_paper_preset_is_rk4_at_1_ms_with_mujocos_solver():
    paper = physics_settings("paper")
    assert paper == PhysicsSettings("RK4", 0.001) and paper.steps_per_tick == 50
    assert paper.spec == "RK4@1ms" and paper.solver_options == {}
    assert physics_settings("default") == PHYSICS_PRESETS["default"]


def test_the_paper_model_keeps_its_options_and_mujocos_solver_defaults():
    xml = build_mjcf(standard_body("gecko"), "paper")
    assert '<option timestep="0.001" integrator="RK4" gravity="0 0 -9.81" />' in xml
    model = build_model(standard_body("gecko"), "paper")
    bare = mujoco.MjModel.from_xml_string("<mujoco/>")
    assert model.opt.iterations == bare.opt.iterations == SOLVER_ITERATIONS
    assert model.opt.tolerance == bare.opt.tolerance == SOLVER_TOLERANCE


def test_a_spec_sets_integrator_timestep_and_solver_of_the_model():
    model = build_model(standard_body("spider"), "implicitfast@2.5ms,iterations=3,tolerance=1e-06")
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == 0.0025 and model.opt.iterations == 3 and model.opt.tolerance == 1e-6


@given(
    integrator=st.sampled_from(INTEGRATORS),
    steps=st.sampled_from(_STEPS),
    iterations=st.integers(1, MAX_SOLVER_ITERATIONS),
    tolerance=st.floats(0, 1, allow_subnormal=False),
)
def test_a_spec_reads_back_as_the_same_settings(integrator, steps, iterations, tolerance):
    settings = PhysicsSettings(integrator, 0.05 / steps, iterations, tolerance)
    assert physics_settings(settings.spec) == settings
    assert physics_settings(settings.spec).steps_per_tick == steps


@given(st.text(max_size=40))
def test_any_text_is_settings_or_a_clear_error(text):
    try:
        settings = physics_settings(text)
    except MorphevoError as exc:
        assert str(exc)
    else:
        assert physics_settings(settings.spec) == settings


@pytest.mark.parametrize(
    ("physics", "message"),
    [
        ("fast", r"unknown physics preset 'fast' \(presets: paper, default; or INTEGRATOR@MSms\)"),
        ("RK4@1", "neither a preset nor INTEGRATOR@MSms"),
        ("leapfrog@1ms", "unknown integrator 'leapfrog'"),
        ("RK4@3ms", "does not divide the control period"),
        ("RK4@0ms", r"timestep 0 s is below the limit of 0.0001 s \(docs/limits.md\)"),
        ("RK4@nanms", "timestep must be finite"),
        ("RK4@1e-300ms", "timestep 1e-303 s is below the limit of 0.0001 s"),
        ("RK4@5e-324ms", "timestep 0 s is below the limit"),
        ("RK4@1e308ms", "timestep 1e[+]305 s is above the limit of 0.05 s"),
        ("RK4@xms", "timestep 'xms' is not a number of ms"),
        ("RK4@1ms,cone=elliptic", "unknown option 'cone'"),
        ("RK4@1ms,iterations=0", "solver iterations must be >= 1"),
        ("RK4@1ms,iterations=99999999999", "solver iterations 99,999,999,999 is above the limit of 1,000"),
        ("RK4@1ms,iterations=2.5", "iterations '2.5' is not a number"),
        ("RK4@1ms,tolerance=-1", "solver tolerance -1 is below the limit of 0"),
        ("RK4@1ms,tolerance=nan", "solver tolerance must be finite"),
    ],
)
def test_bad_physics_is_refused_with_the_reason(physics, message):
    with pytest.raises(MorphevoError, match=message):
        physics_settings(physics)


def test_experiments_and_steering_runs_record_paper_or_the_spec_never_default():
    assert recorded_physics("paper") == "paper"
    assert recorded_physics("default") == PHYSICS_PRESETS["default"].spec
    assert recorded_physics("Euler@2.50ms,iterations=100") == "Euler@2.5ms"
    for name, recorded in [("paper", "paper"), ("default", PHYSICS_PRESETS["default"].spec)]:
        assert EvolutionSettings("x", 4, 2, 1, 1, physics=name).physics == recorded
        assert SteeringSetup(physics=name).physics == recorded
    settings = EvolutionSettings("x", 4, 2, 1, 1, physics="Euler@2.5ms")
    assert EvolutionSettings.from_dict(settings.to_dict()) == settings
    with pytest.raises(MorphevoError, match="unknown integrator"):
        EvolutionSettings("x", 4, 2, 1, 1, physics="Verlet@1ms")
    with pytest.raises(MorphevoError, match="unknown physics preset 'moon'"):
        SteeringSetup(physics="moon")


def test_a_spec_simulates_exactly_as_its_settings():
    body = standard_body("gecko")
    brain = SineBrain(np.linspace(0, 3, len(body.hinges)))
    by_spec = Simulator(body, "implicit@2ms,iterations=5").run(brain, 1.0)
    by_settings = Simulator(body, PhysicsSettings("implicit", 0.002, iterations=5)).run(brain, 1.0)
    np.testing.assert_array_equal(by_spec.x, by_settings.x)
    np.testing.assert_array_equal(by_spec.heading, by_settings.heading)
