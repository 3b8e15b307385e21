"""Where a report's numbers came from: date, commit, models, command line, configuration.

A reader who gets the page by mail must be able to tell which code and which models produced it, and
rerun it. So the page states the UTC date, the git commit (and whether the tree had local changes),
the SHA-256 of every ONNX file it evaluated, the library versions that move results (numpy, scipy,
onnxruntime), the command line and each input folder (given, or computed now).
"""

from __future__ import annotations

import hashlib
import html
import importlib.metadata
import platform
import shlex
import subprocess
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_LIBRARIES = ("numpy", "scipy", "onnxruntime", "python-can", "cantools")


def git_commit(root: Path = ROOT) -> str:
    """``<hash>`` (``+ local changes`` when the tree is dirty), or ``not a git checkout``."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return head + (" + local changes" if dirty else "")


def model_hashes(models: Sequence[Path]) -> dict[str, str]:
    """SHA-256 (first 16 hex digits) of every ONNX file of each model file or folder, by relative path."""
    out = {}
    for model in models:
        files = sorted(model.glob("*.onnx")) if model.is_dir() else [model]
        for f in files:
            name = str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else str(f)
            out[name] = hashlib.sha256(f.read_bytes()).hexdigest()[:16]
    return out


def provenance(argv: Sequence[str], models: Sequence[Path], config: Mapping[str, str]) -> dict[str, object]:
    versions = {}
    for lib in _LIBRARIES:
        try:
            versions[lib] = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            versions[lib] = "not installed"
    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": git_commit(),
        "command": shlex.join(argv),
        "python": platform.python_version(),
        "libraries": versions,
        "models": model_hashes(models),
        "configuration": dict(config),
    }


def provenance_html(p: Mapping[str, object]) -> str:
    """The provenance as a two-column table (HTML)."""
    def row(k: str, v: str) -> str:
        return f"<tr><th>{html.escape(k)}</th><td><code>{html.escape(v)}</code></td></tr>"

    rows = [row("date", str(p["date"])), row("git commit", str(p["commit"])), row("command line", str(p["command"])),
            row("python", str(p["python"]))]
    rows += [row(lib, v) for lib, v in p["libraries"].items()]  # type: ignore[union-attr]
    rows += [row(f"model {name}", f"sha256 {h}") for name, h in p["models"].items()]  # type: ignore[union-attr]
    rows += [row(k, v) for k, v in p["configuration"].items()]  # type: ignore[union-attr]
    return "<table class='provenance'>" + "".join(rows) + "</table>"
