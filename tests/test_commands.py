"""The ``wmrtrack`` console script: every command is a subcommand; bad input lists the real ones."""

from __future__ import annotations

import pytest

from tuners.commands import COMMANDS, main
from tuners.experiments import COMMANDS as EXPERIMENT_COMMANDS


def test_every_command_and_the_paper_reproduction_are_subcommands():
    assert set(EXPERIMENT_COMMANDS) | {"reproduce", "bench", "export", "score"} == set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_subcommand_hands_over_to_its_own_parser(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([name, "--help"])
    assert exit_.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_an_unknown_subcommand_lists_the_real_ones_and_exits_2(capsys):
    assert main(["tnue"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'tnue' (did you mean 'tune'?)" in err
    assert all(name in err for name in COMMANDS)
    assert main([]) == 2 and "usage: wmrtrack COMMAND" in capsys.readouterr().out
