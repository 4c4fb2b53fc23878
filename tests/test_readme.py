"""The README's commands and code are true: CI runs its test command, its Python runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def test_ci_runs_the_readmes_test_command():
    test_command = next(line for block in _blocks("bash") for line in block.splitlines() if "pytest" in line)
    assert test_command in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_main_command_runs_lc_eval_on_the_default_scenario():
    main = _blocks("bash")[0].strip()
    assert main.endswith("&& lc-eval") and 'pip install -q -e ".[eval]"' in main


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_snippets_run(index):
    exec(compile(_blocks("python")[index], f"README.md python block {index}", "exec"), {})


def _cli_lines() -> list[str]:
    lines = []
    for block in _blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith(("lc-eval", "lc-train")):
                lines.append(line)
    return lines


@pytest.mark.parametrize("line", _cli_lines())
def test_cli_examples_parse(line):
    """Every lc-eval and lc-train example parses with the CLI's own parser (they run in test_cli)."""
    import shlex

    from eval.cli import _parser as eval_parser
    from train.cli import _parser as train_parser

    program, *args = shlex.split(line)
    parser = eval_parser() if program == "lc-eval" else train_parser()
    parser.parse_args(args)
