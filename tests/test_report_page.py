"""The report page's parts: Markdown as Markdown renders it, the tables' road order for figures, provenance."""

from __future__ import annotations

import re
from pathlib import Path

from ecu.virtual_sensor import SHIPPED_MODEL
from rig.report.page import build_report, figure_key, markdown_to_html
from rig.report.provenance import git_commit, model_hashes, provenance, provenance_html


def test_wrapped_lines_are_one_paragraph_and_list_items_continue() -> None:
    md = "# Card\n\nOne sentence that\nwraps over two lines.\n\n- item one\n  continues here\n- item two\n\nNext."
    html = markdown_to_html(md)
    assert "<p>One sentence that wraps over two lines.</p>" in html
    assert "<li>item one continues here</li><li>item two</li>" in html
    assert html.count("<p>") == 2


def test_the_shipped_model_card_has_no_one_line_paragraphs() -> None:
    card = (SHIPPED_MODEL / "MODEL_CARD.md").read_text()
    paragraphs = re.findall(r"<p>(.*?)</p>", markdown_to_html(card))
    blocks = [b for b in card.split("\n\n") if b.strip() and not b.lstrip().startswith(("#", "|", "-", "```"))]
    assert len(paragraphs) == len(blocks)  # one <p> per blank-line separated block, however it wraps


def test_figures_follow_the_road_order_of_the_tables(tmp_path: Path) -> None:
    names = ["comfort_angled_psd.png", "comfort_angled_time.png", "comfort_cleats_time.png", "pareto_thesis.png",
             "comfort_parallel_psd.png", "comfort_parallel_time.png", "comfort_fatigue_time.png"]
    ordered = sorted((tmp_path / n for n in names), key=figure_key(("parallel", "angled", "cleats", "fatigue")))
    assert [p.name for p in ordered] == ["comfort_parallel_time.png", "comfort_parallel_psd.png",
                                         "comfort_angled_time.png", "comfort_angled_psd.png",
                                         "comfort_cleats_time.png", "comfort_fatigue_time.png", "pareto_thesis.png"]


def test_provenance_names_commit_models_command_and_configuration(tmp_path: Path) -> None:
    p = provenance(["rig", "report", "--out", "r"], [SHIPPED_MODEL], {"held-out set": "computed now"})
    assert re.fullmatch(r"[0-9a-f]{40}( \+ local changes)?|not a git checkout", str(p["commit"]))
    assert p["command"] == "rig report --out r" and re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", str(p["date"]))
    hashes = model_hashes([SHIPPED_MODEL])
    shipped = "ecu/models/hybrid-ripple/hybrid-ripple.onnx"
    assert list(hashes) == [shipped] and all(len(h) == 16 for h in hashes.values())
    html = provenance_html(p)
    assert "held-out set" in html and hashes[shipped] in html
    assert git_commit(tmp_path) == "not a git checkout"
    page = build_report([], tmp_path / "r.html", "T", preface="<div class='summary'>S</div>")
    assert page.read_text().index("class='summary'") < page.read_text().index("</body>")


def test_the_balanced_label_turns_right_near_the_left_edge_of_the_pareto_axes() -> None:
    from rig.comfort.set_tables import proposed_label_offset

    assert proposed_label_offset("comfort", 0.05) == ((8, -12), "left")
    assert proposed_label_offset("balanced", 0.5) == ((-10, -14), "right")  # clear of the labels near (1, 1)
    (dx, dy), ha = proposed_label_offset("balanced", 0.15)  # near the left edge: written to the right
    assert ha == "left" and dx > 0 and dy < -12
