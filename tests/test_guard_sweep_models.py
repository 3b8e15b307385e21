"""benchmarks/guard_sweep.py --models: which sensors a sweep runs, and a one-line error for a wrong name."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "guard_sweep.py"


def _module():
    spec = importlib.util.spec_from_file_location("guard_sweep", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_models_by_name_or_path_and_every_shipped_one_by_default() -> None:
    g = _module()
    shipped = g.shipped_models()
    assert g.chosen_models(None) == shipped and len(shipped) >= 2
    assert g.chosen_models(["hybrid-preview"]) == [p for p in shipped if "hybrid-preview" in p.parts]
    folder = next(p for p in shipped if p.is_dir())  # a per-corner model: its folder by name or by path
    assert g.chosen_models([folder.name, str(folder)]) == [folder, folder]
    with pytest.raises(ValueError, match="--models nosuch: neither a shipped model"):
        g.chosen_models(["nosuch"])


def test_a_wrong_name_is_a_one_line_error_before_any_run() -> None:
    run = subprocess.run([sys.executable, str(SCRIPT), "--models", "nosuch"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines()[-1].startswith("guard_sweep.py: error: --models nosuch:")
