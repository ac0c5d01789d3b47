"""``morphevo --help`` lists every command once, under the stage of the flow its module names."""

import re

import pytest

from morphevo.cli import GROUPS, _command_modules, main


def _help_groups(capsys) -> dict[str, list[str]]:
    """Stage heading -> the commands listed under it, read from the printed help."""
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    groups: dict[str, list[str]] = {}
    heading = None
    for line in capsys.readouterr().out.splitlines():
        if re.fullmatch(r"[a-z][a-z ]*:", line):
            heading = line[:-1]
            groups[heading] = []
        elif heading in GROUPS and (match := re.match(r"  ([a-z][a-z-]*)( |$)", line)):
            groups[heading].append(match.group(1))
        elif not line.startswith(" "):
            heading = None
    return groups


def test_help_lists_every_command_in_exactly_one_stage(capsys):
    groups = _help_groups(capsys)
    assert [g for g in groups if g in GROUPS] == list(GROUPS)
    listed = [name for group in GROUPS for name in groups[group]]
    commands = [module.replace("_", "-") for module in _command_modules()]
    assert sorted(listed) == sorted(commands)  # each once: no command missing, none twice
    assert all(groups[group] for group in GROUPS)
    assert "goto-eval" in groups["targeted locomotion"] and "evolve" in groups["evolution"]


def test_a_command_still_loads_alone(capsys):
    """Running one command imports its module only; its own help is argparse's."""
    with pytest.raises(SystemExit) as exit_:
        main(["bodies", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: morphevo bodies") and "steering study:" not in out
