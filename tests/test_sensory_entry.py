"""Where the sensory input enters (docs/cpg.md, "Sensory channel"): the amplitude entry scales the
hinges' targets by 1 - clip(v_i s, 0, 1) and gives the oscillators nothing; at s = 0 it is the state
entry bit for bit; in real MuJoCo a command that damps every hinge holds the body still; the entry
travels with an experiment's settings into its fitness, its agents and its phenotype files; bad
values are refused."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import CpgBrain, hinge_neighbourhood, random_cpg_brain
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.settings import preset
from morphevo.genome.genome import random_genome
from morphevo.genome.phenotype import phenotype_from_dict, phenotype_to_dict
from morphevo.genome.serialize import genome_to_dict
from morphevo.sim.controller import Sensors
from morphevo.sim.simulate import Simulator

SPIDER = standard_body("spider")
WEIGHTS = np.where(hinge_neighbourhood(SPIDER), np.random.default_rng(8).uniform(-1, 1, (8, 8)), 0.0)


def _sensors(t: float) -> Sensors:
    return Sensors(
        t, np.array([0.3, -0.2, 9.81]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(8), np.zeros(3)
    )


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=8, max_size=8),
    st.floats(-3, 3),
    st.sampled_from(["continuous", "paper-code"]),
)
def test_the_amplitude_entry_scales_each_target_by_its_weight_and_leaves_the_state_alone(v, gain, dynamics):
    free = CpgBrain(WEIGHTS, dynamics=dynamics, carrier="command")
    scaled = dataclasses.replace(
        free, input_weights=np.array(v), sensory_gain=gain, sensory_entry="amplitude"
    )
    a, b = free.controller(), scaled.controller()
    factor = 1.0 - np.clip(np.array(v) * gain, 0.0, 1.0)
    for tick in range(20):
        plain, damped = a.control(_sensors(tick * 0.05), 0.05), b.control(_sensors(tick * 0.05), 0.05)
        np.testing.assert_array_equal(a.state[0], b.state[0])  # the oscillators get no input
        np.testing.assert_array_equal(damped, plain * factor if gain else plain)
        assert (np.abs(damped) <= np.abs(plain)).all()
        # one side of the channel per sign: s > 0 leaves v <= 0 alone, s < 0 leaves v >= 0 alone
        untouched = np.array(v) * gain <= 0
        np.testing.assert_array_equal(damped[untouched], plain[untouched])
    assert b.sensory_value == gain


def test_at_gain_zero_the_amplitude_entry_is_the_state_entry_bit_for_bit_in_mujoco():
    brain = random_cpg_brain(SPIDER, np.random.default_rng(2))
    channel = dataclasses.replace(brain, input_weights=np.linspace(-1, 1, 8), carrier="command")
    simulator = Simulator(SPIDER, "RK4@5ms")
    state = simulator.run(channel, 4.0)
    amplitude = simulator.run(dataclasses.replace(channel, sensory_entry="amplitude"), 4.0)
    for field in ("x", "y", "z", "heading"):
        np.testing.assert_array_equal(getattr(state, field), getattr(amplitude, field))


def test_a_command_that_damps_every_hinge_holds_the_body_and_the_other_sign_walks_as_at_gain_zero():
    brain = dataclasses.replace(
        random_cpg_brain(SPIDER, np.random.default_rng(2)),
        input_weights=np.ones(8),
        carrier="command",
        sensory_entry="amplitude",
    )
    simulator = Simulator(SPIDER, "RK4@5ms")
    targets: dict[float, list[np.ndarray]] = {}

    def run(gain: float):
        seen = targets.setdefault(gain, [])
        brain_ = dataclasses.replace(brain, sensory_gain=gain)
        return simulator.run(brain_, 6.0, observe=lambda data: seen.append(data.ctrl.copy()))

    walk, held, other = run(0.0), run(1.0), run(-1.0)
    assert not np.any(targets[1.0]) and np.abs(targets[0.0]).max() > 0.5  # every target 0 rad
    assert np.hypot(held.x[-1] - held.x[0], held.y[-1] - held.y[0]) < 0.01
    assert np.hypot(walk.x[-1] - walk.x[0], walk.y[-1] - walk.y[0]) > 0.05
    # s = -1 scales no hinge (v >= 0): the closed loop runs the open loop's targets, the same bits
    np.testing.assert_array_equal(other.x, walk.x)


@pytest.mark.parametrize("twin", ["targeted-quick", "arrival-quick"])
def test_an_amplitude_preset_is_its_twin_with_the_amplitude_entry_at_left_gain_1(twin):
    amplitude, state = preset(twin.replace("-", "-amplitude-", 1)).to_dict(), preset(twin).to_dict()
    changed = {key for key in amplitude if amplitude[key] != state[key]}
    assert changed == {"name", "sensory_entry", "fitness_gain"}
    assert (amplitude["sensory_entry"], amplitude["fitness_gain"], state["sensory_entry"]) == (
        "amplitude",
        1.0,
        "state",
    )


def test_the_entry_travels_with_the_settings_into_every_run_and_the_agents():
    settings_ = preset("targeted-amplitude-quick").replace(body="gecko")
    genome = genome_to_dict(random_genome(np.random.default_rng(4), with_channel=True))
    body, brain = settings_.develop(genome)
    assert brain.sensory_entry == "amplitude" and brain.carrier == "command"
    fitness = settings_.fitness_function(seed=3)
    assert fitness.sensory_entry == "amplitude"
    runs = fitness.brains(brain, genome)
    assert len(runs) == 6 and all(run.cpg.sensory_entry == "amplitude" for run in runs)
    assert preset("targeted-quick").fitness_function(seed=3).sensory_entry == "state"
    restored = phenotype_from_dict(phenotype_to_dict(body, brain))[1]
    assert restored == brain and restored.sensory_entry == "amplitude"


def test_a_phenotype_file_without_the_entry_reads_as_the_state_entry():
    body, brain = SPIDER, random_cpg_brain(SPIDER, np.random.default_rng(1))
    data = phenotype_to_dict(body, brain)
    del data["brain"]["sensory_entry"]
    assert phenotype_from_dict(data)[1].sensory_entry == "state"


@pytest.mark.parametrize("entry", ["offset", "", 1, None])
def test_an_unknown_entry_is_refused_by_the_brain_the_fitness_and_the_settings(entry):
    with pytest.raises(MorphevoError, match="unknown sensory_entry"):
        CpgBrain(WEIGHTS, sensory_entry=entry)
    with pytest.raises(MorphevoError, match="unknown sensory_entry"):
        Fitness("targeted", sensory_entry=entry)
    with pytest.raises(MorphevoError, match="unknown sensory_entry"):
        preset("targeted-quick").replace(sensory_entry=entry)


def test_evolve_refuses_an_unknown_entry_and_stores_nothing(tmp_path, capsys):
    config = tmp_path / "bad.toml"
    config.write_text(
        'name = "bad"\npopulation_size = 4\noffspring_size = 2\ngenerations = 1\n'
        'repetitions = 1\nsensory_entry = "phase"\n'
    )
    db = tmp_path / "bad.sqlite"
    assert main(["evolve", "--config", str(config), "--db", str(db), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "sensory_entry" in err and "Traceback" not in err
    assert not db.exists()
