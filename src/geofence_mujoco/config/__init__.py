"""Scenario configuration: the typed, self-validating schema, its loading from YAML with
``--set`` overrides, and the strict YAML 1.2 reader.
"""
