"""README's first screen: exactly two commands, and CI runs the second one verbatim."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    first_screen = text.split("\n---\n")[0]
    blocks = re.findall(r"```bash\n(.*?)```", first_screen, flags=re.S)
    return [line for block in blocks for line in block.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def test_first_screen_has_exactly_two_commands():
    cmds = commands()
    assert len(cmds) == 2
    assert cmds[0].endswith("tcoaster demo") and "pip install ." in cmds[0]
    assert cmds[1].endswith("bin/pytest") and '".[test]"' in cmds[1]


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert commands()[1] in ci


def _blocks(lang: str) -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_python_blocks_run_as_written(monkeypatch, capsys):
    """Every ```python block of the README runs, in order, from the repository root."""
    blocks = _blocks("python")
    assert blocks
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("completed ")
    assert 0.0 <= float(out[-1]) < 1.5          # max |lateral g| of the third variant
    assert namespace["batch"].position.shape[0] == 3


def test_tour_commands_parse():
    """Every ``tcoaster ...`` command of the tour names a real subcommand with real options
    (parsed by the CLI's own parser, not run: the tour renders videos)."""
    import shlex

    from tcoaster.cli.main import build_parser

    parser = build_parser()
    tour = "\n".join(_blocks("bash")[2:])           # after the first screen's two commands
    lines = [line.split("#")[0].strip() for line in tour.splitlines()]
    commands = [c.strip() for line in lines if line.startswith("tcoaster ")
                for c in line.split("&&")]
    assert len(commands) >= 10
    for command in commands:
        argv = shlex.split(command)[1:]
        if argv == ["--version"]:
            continue
        try:
            parser.parse_args(argv)
        except SystemExit as exc:  # argparse reports a bad command with exit 2
            raise AssertionError(f"README command does not parse: {command}") from exc
