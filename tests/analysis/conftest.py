"""Shared compiled models of the analysis tests (one compile per session, from the code cache)."""

from __future__ import annotations

from pathlib import Path

import pytest

import mphlang

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="session")
def oscillator():
    return mphlang.load(ROOT / "models" / "mechanical" / "DampedOscillator.mph")


@pytest.fixture(scope="session")
def rlc():
    return mphlang.load(ROOT / "models" / "electrical" / "RLC.mph")


@pytest.fixture(scope="session")
def motor():
    return mphlang.load(ROOT / "models" / "electromechanical" / "DCMotorPI.mph")


@pytest.fixture(scope="session")
def rlc_filter():
    return mphlang.load(HERE / "models" / "RLCFilter.mph")


@pytest.fixture(scope="session")
def pendulum():
    return mphlang.load(ROOT / "models" / "mechanical" / "CartesianPendulum.mph")
