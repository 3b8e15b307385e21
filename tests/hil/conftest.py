"""Fixtures of the HIL-style tests: a tiny ONNX virtual sensor and a scratch folder per test."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.onnx_factory import wheel_speed_model


@pytest.fixture(scope="session")
def vs_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return wheel_speed_model(tmp_path_factory.mktemp("models") / "vs_wheel_speed.onnx")
