"""Packaging: one version everywhere, the licence the metadata declares, a changelog entry."""

import importlib.metadata
from pathlib import Path

import pytest

import quadform_env
from quadform_env.cli import main

tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

ROOT = Path(__file__).resolve().parent.parent


def test_the_version_has_one_source():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in pyproject["project"] and "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "quadform_env.__version__"}
    assert importlib.metadata.version("quadform-env") == quadform_env.__version__


def test_quadform_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"quadform {quadform_env.__version__}"


def test_licence_and_changelog():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["license"] == "MIT" and pyproject["project"]["license-files"] == ["LICENSE"]
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("MIT License") and "Permission is hereby granted, free of charge" in licence
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog and f"## [{quadform_env.__version__}]" in changelog
    for layer in ("physics", "control", "sim", "task", "envs"):
        assert f"`quadform_env.{layer}`" in changelog
