"""Shared fixtures: the repository's robots and scenarios."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def root():
    return ROOT


@pytest.fixture
def rcmm(root):
    return root / "robots" / "rcmm" / "rcmm.toml"


@pytest.fixture
def closed_loop(root):
    return root / "robots" / "rcmm" / "scenarios" / "closed_loop.toml"
