"""``robofdc --help`` says what the tool is for; each command's help ends with examples
that its own parser accepts."""

from __future__ import annotations

import argparse
import shlex

import pytest

from robofdc.cli import build_parser, main


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _help(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--help"])
    assert exc.value.code == 0
    return capsys.readouterr().out


def _examples(text: str) -> list[str]:
    """The command lines after ``examples:`` (comments dropped)."""
    assert "\nexamples:\n" in text, text
    tail = text.split("\nexamples:\n", 1)[1]
    return [line.split("  #", 1)[0].strip() for line in tail.splitlines()
            if line.strip().startswith("robofdc ")]


def test_robofdc_help_introduces_the_tool(capsys):
    text = _help([], capsys)
    intro = text.split("\n\n")[1]           # the paragraph after the usage lines
    assert intro.startswith("robofdc: model-based fault diagnosis and fault-tolerant "
                            "control of robot manipulators.")
    assert "parses arguments" not in text   # the module docstring is for developers
    examples = _examples(text)
    assert len(examples) >= 3 and {line.split()[1] for line in examples} <= set(_commands())
    parser = build_parser()
    for example in examples:
        parser.parse_args(shlex.split(example)[1:])               # SystemExit(2) if not


@pytest.mark.parametrize("command", sorted(_commands()))
def test_each_command_help_ends_with_examples_its_parser_accepts(command, capsys):
    text = _help([command], capsys)
    examples = _examples(text)
    assert examples, f"no example in `robofdc {command} --help`"
    last = [line for line in text.rstrip().splitlines() if line.strip()][-1]
    assert last.strip().startswith(f"robofdc {command}")        # the help *ends* with them
    parser = build_parser()
    for example in examples:
        argv = shlex.split(example)[1:]
        assert argv[0] == command
        args = parser.parse_args(argv)                           # SystemExit(2) if not
        assert args.command == command


def test_parser_default_samples_is_the_quick_size_and_loads_no_diagnosis():
    """``--samples``' default is the diagnosis' quick size, and building the parser
    (every call, ``--help`` included) imports neither the diagnosis nor scikit-learn."""
    import subprocess
    import sys

    from robofdc.cli.diagnose import QUICK_SAMPLES as cli_quick
    from robofdc.diagnosis import QUICK_SAMPLES
    assert cli_quick == QUICK_SAMPLES
    assert build_parser().parse_args(["diagnose"]).samples == QUICK_SAMPLES
    code = ("import sys; from robofdc.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('robofdc.diagnosis', 'sklearn') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
