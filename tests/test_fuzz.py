"""Fuzzing the command line in-process: whatever the input, the contract holds.

Hypothesis builds YAML documents (mutated scenarios with extreme, wrongly typed, nested or
aliased values, and arbitrary YAML text) and ``--set`` values; a corpus replays the cases
of issue 9. For every one, ``cli.main`` must return an exit code in {0, 1, 2, 3}, print
no traceback and at most one line of bounded length on stderr, write nothing outside the
run folder and change no file that existed before. Runs use the kinematic backend, short
durations and no video, so the whole module stays well under a minute.
"""

from __future__ import annotations

import copy
import hashlib
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.errors import MAX_MESSAGE_CHARS

ALLOWED_CODES = {0, 1, 2, 3}
FAST_RUN = ["--set", "backend=kinematic", "--set", "duration=0.3", "--no-video", "--no-progress"]
NUMERIC_FIELDS = (
    "duration", "geometry.orbit.radius", "geometry.fence.radius", "robot.start.x", "robot.start.y",
    "robot.start.heading_deg", "robot.speed", "robot.wheel_speed_limit", "robot.wheel_separation",
    "robot.wheel_radius", "robot.body_radius", "controller.kappa", "controller.rate_hz",
    "controller.fence_margin", "controller.barrier_floor", "controller.convergence_tol",
    "controller.baseline_gain", "sensors.position_noise_std", "sensors.heading_noise_std_deg",
    "sensors.latency_steps", "sensors.seed", "video.fps", "video.width", "physics.timestep",
)  # fmt: skip
EXTREME_TEXT = (
    "1" + "0" * 400, "1e400", "-1e400", "1e308", "-1e308", "5e-324", "0", "-0.0", ".inf", "-.inf",
    ".nan", "1:30", "1e-3", "0x10", "0o17", "yes", "~", "[]", "{}", "[1, 2]", "'3'", "1_000",
    "2001-12-14", "!!binary aGk=", "*nope", "&a 1", "9" * 30, "-" * 3, '"abc\\n"', "!!timestamp x",
    "!!int 0x", "!!bool 7", "!!map [1]", "!!set {a}", "!!float", "!!python/name:os.system", "? [a]\n: 1",
)  # fmt: skip


def snapshot(root: Path) -> dict[str, str]:
    """Every file under ``root`` with a digest of its bytes (links by their target)."""
    files = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            rel = str(path.relative_to(root))
            if path.is_symlink():
                files[rel] = "link:" + os.readlink(path)
            elif path.is_file():
                files[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
            else:
                files[rel] = "dir"
    return files


def assert_contract(code: int, err: str) -> None:
    """Exit code in {0, 1, 2, 3}, no traceback, at most one bounded stderr line besides
    ``check``'s warnings (each one line, ``warning: ...``), no bug."""
    assert code in ALLOWED_CODES, (code, err)
    assert "Traceback" not in err, err
    assert "error: unexpected" not in err, err  # exit 3 for a caught bug is still a bug
    lines = err.strip().splitlines()
    assert all(len(line) <= MAX_MESSAGE_CHARS for line in lines), err
    assert len([line for line in lines if not line.startswith("warning: ")]) <= 1, err


def drive(argv: list, root: Path, out: Path, capsys) -> tuple[int, str, str]:
    """Run ``main(argv)`` and check the whole contract, files included."""
    out_rel = str(out.relative_to(root))

    def ours(rel: str) -> bool:
        return rel == out_rel or rel.startswith(out_rel + os.sep)

    before = snapshot(root)
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert_contract(code, captured.err)
    after = snapshot(root)
    for rel, digest in before.items():
        assert ours(rel) or after.get(rel) == digest, f"{rel} was changed or removed"
    strays = [p for p in set(after) - set(before) if not ours(p)]
    assert not strays, f"written outside the run folder: {strays}"
    return code, captured.out, captured.err


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    """A folder with a user file, a non-run folder and the scenario; cwd is inside it."""
    (tmp_path / "notes.txt").write_text("keep me\n")
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "data.yaml").write_text("a: 1\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def set_path(data: dict, dotted: str, value) -> None:
    node = data
    *parents, last = dotted.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = value


hostile_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from(
        [1e308, -1e308, 5e-324, 0, -1, 1e-9, 3601, 10**20, True, None, "", "x", [1, 2], {"a": 1}]
    ),
    st.text(max_size=20),
)


@st.composite
def mutated_scenarios(draw) -> dict:
    """The paper scenario with one to three fields set to hostile values."""
    data = copy.deepcopy(scenario_dict())
    for _ in range(draw(st.integers(1, 3))):
        set_path(data, draw(st.sampled_from(NUMERIC_FIELDS)), draw(hostile_values))
    return data


yaml_trees = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=10)),
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutated_scenarios())
def test_mutated_scenarios_keep_the_contract_on_check(workspace, capsys, data):
    path = workspace / "fuzz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    drive(["check", path, "--json"], workspace, workspace / "out", capsys)
    path.unlink()


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutated_scenarios())
def test_mutated_scenarios_keep_the_contract_on_run(workspace, capsys, data):
    path = workspace / "fuzz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = workspace / "out"
    code, _, _ = drive(["run", path, "--out", out, *FAST_RUN], workspace, out, capsys)
    if code == 0:
        assert (out / "summary.json").is_file()
    path.unlink()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(yaml_trees, st.text(max_size=200)))
def test_arbitrary_documents_keep_the_contract(workspace, capsys, tree):
    path = workspace / "fuzz.yaml"
    path.write_text(tree if isinstance(tree, str) else yaml.safe_dump(tree))
    drive(["check", path], workspace, workspace / "out", capsys)
    path.unlink()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.sampled_from([*NUMERIC_FIELDS, "name", "video.path", "robot", "controller.root", "x.y.z", ""]),
    st.one_of(st.sampled_from(EXTREME_TEXT), st.text(max_size=30)),
)
def test_set_values_keep_the_contract(workspace, capsys, key, raw):
    drive(["check", SCENARIOS / "paper_example1_small_root.yaml", "--set", f"{key}={raw}"], workspace,
          workspace / "out", capsys)  # fmt: skip


def _nested(depth: int) -> str:
    return "a: " + "[" * depth + "]" * depth + "\n"


def _alias_bomb(levels: int) -> str:
    """A billion-laughs document under an unknown key: 9**levels values once expanded."""
    anchors = ["&l0 [x, x, x, x, x, x, x, x, x]"]
    anchors += [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return _paper() + "video:\n  unknown_key: [" + ", ".join(anchors) + "]\n"


def _paper(**sections) -> str:
    return yaml.safe_dump(scenario_dict(**sections), sort_keys=False)


CORPUS = {
    "overflowing literal": (_paper().replace("kappa: 0.02", "kappa: 1" + "0" * 400), 2),
    "huge kappa": (_paper(controller={"kappa": 1e308}), 2),
    "huge speed": (_paper(robot={"speed": 1e308}), 2),
    "tiny rate": (_paper(controller={"rate_hz": 5e-324}), 2),
    "huge fence": (_paper(geometry={"fence": {"radius": 1e308}}), 2),
    "huge orbit": (_paper(geometry={"orbit": {"radius": 1e308}}), 2),
    "huge wheel limit": (_paper(robot={"wheel_speed_limit": 1e308}), 2),
    "nested brackets": (_nested(500), 2),
    "alias bomb": (_alias_bomb(9), 2),
    "deeper alias bomb": (_alias_bomb(10), 2),
    "duplicate keys": (_paper() + "duration: 5.0\n", 2),
    "sexagesimal": (_paper().replace("duration: 20.0", "duration: 1:30"), 2),
    "name with newline": (_paper().replace("name: paper_test", 'name: "abc\\n"'), 2),
    "video path outside": (_paper(video={"enabled": True, "path": "../../x/up.mp4"}), 2),
    "video path absolute": (_paper(video={"enabled": True, "path": "/tmp/up.mp4"}), 2),
    "pole of the large root": (
        _paper(controller={"root": "large"}, robot={"start": {"x": -0.5, "y": 0.0, "heading_deg": 0.0}}),
        1,
    ),
    "fence nearly touching": (
        _paper(geometry={"fence": {"radius": 1.5 + 1e-8}}, robot={"start": {"x": 0.0, "y": -1.0}}),
        2,
    ),
    "offset of 1e15 m": (
        _paper(
            geometry={"orbit": {"center": [1e15, 0.0]}, "fence": {"center": [1e15 + 0.5, 0.0]}},
            robot={"start": {"x": 1e15 - 0.9, "y": -0.6653}},
        ),
        2,
    ),
    "memory past the limit": (_paper(duration=3600.0, controller={"rate_hz": 10000}), 2),
    "tiny physics timestep": (_paper(physics={"timestep": 1e-7}), 2),
    "yaml 1.2 float accepted": (_paper().replace("kappa: 0.02", "kappa: 1e-2"), 0),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CORPUS))
@pytest.mark.parametrize("command", ["check", "run"])
def test_issue_corpus(name, command, workspace, capsys):
    text, expected = CORPUS[name]
    path = workspace / "case.yaml"
    path.write_text(text)
    out = workspace / "out"
    args = [command, path] + (["--out", out, "--no-video", "--no-progress"] if command == "run" else [])
    if command == "run" and expected == 0:
        args += ["--set", "duration=0.3"]
    code, _, err = drive(args, workspace, out, capsys)
    assert code == expected, err
    assert out.exists() == (command == "run" and expected == 0)


@pytest.mark.parametrize(
    "out", ["folder", "notes.txt", ".", "", "notes.txt/below", "..", "folder/.."], ids=repr
)
def test_out_paths_that_are_not_ours_are_refused(out, workspace, capsys):
    args = ["run", SCENARIOS / "paper_example1_small_root.yaml", "--out", out, *FAST_RUN]
    before = snapshot(workspace)
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    assert_contract(code, err)
    assert code == 2 and "--out" in err
    assert snapshot(workspace) == before
