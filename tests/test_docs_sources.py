"""The sources the README's reference tables are generated from are complete."""

import dataclasses
import typing

from geofence_mujoco.config.fields import Section
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.runs.results import CheckResult, RunSummary
from geofence_mujoco.runs.runlog import COLUMN_DOCS, CSV_COLUMNS


def test_every_log_column_is_described_once():
    assert list(COLUMN_DOCS) == [c for c in COLUMN_DOCS if c in CSV_COLUMNS]
    assert set(COLUMN_DOCS) == set(CSV_COLUMNS)


def test_every_scenario_field_has_a_description():
    seen = []

    def walk(cls):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            assert f.metadata.get("doc"), f"{cls.__name__}.{f.name} has no doc"
            seen.append(f.name)
            if isinstance(hints[f.name], type) and issubclass(hints[f.name], Section):
                walk(hints[f.name])

    walk(Scenario)
    assert {"heading_deg", "max_gain", "preset", "wall"} <= set(seen)


def test_result_keys_are_described():
    for cls in (RunSummary, CheckResult):
        assert all(doc for _, doc in cls.key_docs())
