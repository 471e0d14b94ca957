"""The documentation site: every command and flag has help text, the pages' generated blocks are
known blocks, and ``mkdocs build --strict`` builds the site (no broken link, no missing page).

That every generated block of README.md and of ``docs/**/*.md`` is current is
``tests/test_readme.py`` (``scripts/readme_blocks.py --check`` checks every file).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys

import pytest

from conftest import REPO
from geofence_mujoco.cli.app import parser


def _generator():
    spec = importlib.util.spec_from_file_location("readme_blocks", REPO / "scripts" / "readme_blocks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _commands() -> argparse._SubParsersAction:
    top = parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return sub


def test_every_command_has_a_summary_and_a_description():
    top = parser()
    assert top.description
    sub = _commands()
    summaries = {a.dest: a.help for a in sub._choices_actions}
    for name, command in sub.choices.items():
        assert summaries.get(name), f"'{name}' has no summary line in 'geofence-mujoco --help'"
        assert command.description and command.description.strip(), f"'{name} --help' has no description"


def test_every_flag_of_every_command_has_help_text():
    missing = []
    for name, command in _commands().choices.items():
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not action.help or action.help == argparse.SUPPRESS or not action.help.strip():
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, f"no help text: {missing}"


def test_the_cli_reference_lists_every_command_and_flag():
    text = _generator().cli_reference()
    for name, command in _commands().choices.items():
        assert f"### `{name}`" in text
        for action in command._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}" in text, (name, flag)


def test_every_block_of_every_page_is_a_known_block_with_an_end():
    known = _generator().BLOCKS
    pages = sorted((REPO / "docs").rglob("*.md"))
    assert pages
    for page in pages:
        text = page.read_text(encoding="utf-8")
        begins = re.findall(r"<!-- begin:([a-z0-9-]+) -->", text)
        ends = re.findall(r"<!-- end:([a-z0-9-]+) -->", text)
        assert begins == ends, page
        assert set(begins) <= set(known), (page, set(begins) - set(known))


def test_the_generator_keeps_every_block_of_the_readme_required():
    module = _generator()
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert set(module.README_BLOCKS) == set(module.blocks(text))


@pytest.mark.slow
def test_mkdocs_builds_the_site_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    pytest.importorskip("mkdocstrings_handlers.python")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(tmp_path / "site")],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    site = tmp_path / "site"
    assert (site / "reference" / "cli" / "index.html").exists()
    assert (site / "reports" / "maps" / "paper_example1" / "map.png").exists()
