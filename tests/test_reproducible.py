"""A fresh install reproduces the committed numbers: the lock, the provenance, the drift report."""

from __future__ import annotations

import importlib.util
import re

from conftest import REPO
from geofence_mujoco.provenance import NUMERIC_PACKAGES, versions

LOCK = REPO / "requirements" / "lock-py311.txt"


def _readme_blocks():
    spec = importlib.util.spec_from_file_location("readme_blocks", REPO / "scripts" / "readme_blocks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _locked() -> dict[str, str]:
    return dict(re.findall(r"^([a-z0-9-]+)==(\S+) \\", LOCK.read_text(), re.M))


def test_the_lock_pins_every_numeric_package_with_hashes_and_honours_the_pins():
    locked = _locked()
    assert set(NUMERIC_PACKAGES) <= set(locked)
    for line in (REPO / "requirements" / "pins.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            assert locked[name] == version, line
    blocks = LOCK.read_text().split("\n\n")[0]
    assert blocks.count("--hash=sha256:") >= len(locked)


def test_this_environment_is_the_locked_one():
    """The generated README blocks run now; they are current only with the locked versions."""
    locked = _locked()
    found = versions()
    assert {k: found[k] for k in NUMERIC_PACKAGES} == {k: locked[k] for k in NUMERIC_PACKAGES}


def test_drift_lists_each_moved_number_with_its_size():
    drift = _readme_blocks().drift
    old = "x\n<!-- begin:run-example -->\nmargin +0.425 m, error 0.0085 m\n<!-- end:run-example -->\n"
    assert drift(old, old) == []
    moved = drift(old, old.replace("+0.425", "+0.422"))
    assert moved == ["run-example: +0.425 -> +0.422, change -0.003 (-0.71 %)"]
    reworded = drift(old, old.replace("error", "residual"))
    assert reworded == [
        "run-example: -margin +0.425 m, error 0.0085 m",
        "run-example: +margin +0.425 m, residual 0.0085 m",
    ]
