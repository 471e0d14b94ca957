"""The README's generated blocks match what the code and the committed reports give now."""

from __future__ import annotations

import importlib.util

import pytest

from conftest import REPO


@pytest.mark.slow
def test_readme_generated_blocks_are_current(capsys):
    spec = importlib.util.spec_from_file_location("readme_blocks", REPO / "scripts" / "readme_blocks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    code = module.main(["--check"])
    assert code == 0, capsys.readouterr().err
