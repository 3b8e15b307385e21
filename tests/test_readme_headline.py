"""The README's headline is generated from the held-out headline.json, never typed: it must be the text of
the shipped copy, and rewriting it from another file changes exactly that block."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from rig.comfort.headline import KEYS, MODE_KEYS, headline_text, read_headline
from rig.report.readme_headline import SHIPPED_HEADLINE, ReadmeError, block, current_block, update_readme

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_headline_is_the_shipped_headline_json() -> None:
    doc = read_headline(SHIPPED_HEADLINE)
    assert tuple(doc) == KEYS and doc["set"] == "held-out" and doc["in_sample_runs"] == 0
    assert all(tuple(m) == MODE_KEYS for m in doc["modes"].values())
    assert current_block(README) == block(doc)


def test_update_rewrites_only_the_block(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rig.report.readme_headline as rh

    readme = tmp_path / "README.md"
    shutil.copyfile(README, readme)
    doc = json.loads(SHIPPED_HEADLINE.read_text())
    doc["modes"]["comfort"]["aw_change_pct_mean"] = -42.0
    new = tmp_path / "headline.json"
    new.write_text(json.dumps(doc))
    monkeypatch.setattr(rh, "SHIPPED_HEADLINE", tmp_path / "kept.json")
    before = README.read_text()
    update_readme(readme, new)
    after = readme.read_text()
    assert "-42.0 %" in current_block(readme) and headline_text(doc) in after
    assert after.replace(current_block(readme), "") == before.replace(current_block(README), "")
    assert json.loads((tmp_path / "kept.json").read_text()) == doc
    (tmp_path / "bare.md").write_text("# no block here\n")
    with pytest.raises(ReadmeError, match="no headline block"):
        update_readme(tmp_path / "bare.md", new)
