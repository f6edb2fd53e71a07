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
