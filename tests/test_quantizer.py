"""The generated clamp and quantize functions (dbc/quantizer.py) give the generic loops' doubles, bit for bit."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from dbc.codec import clamp, quantize
from dbc.contract import DBC_PATH, MessageSpec, load_contract
from dbc.errors import CodecError

CONTRACTS = [load_contract(DBC_PATH), load_contract(Path(DBC_PATH).with_name("suspension_fd.dbc"))]
SPECS = [m for c in CONTRACTS for m in c.messages]


def _reference_quantize(spec: MessageSpec, values: dict[str, float]) -> dict[str, float]:
    """What a receiver decodes, straight from SignalSpec.raw and SignalSpec.physical."""
    return {n: spec.signal(n).physical(spec.signal(n).raw(0.0 if math.isnan(v) else v)) for n, v in values.items()}


def _reference_clamp(spec: MessageSpec, values: dict[str, float]) -> tuple[dict[str, float], int]:
    out, n = {}, 0
    for name, v in values.items():
        sig = spec.signal(name)
        c = min(max(0.0, sig.minimum), sig.maximum) if math.isnan(v) else min(max(v, sig.minimum), sig.maximum)
        n += c != v
        out[name] = c
    return out, n


def _hard_values(spec: MessageSpec, rng: random.Random) -> dict[str, float]:
    """Per signal one of: its limits, just past them, a grid point, half a step off one, NaN, anything."""
    out = {}
    for s in spec.signals:
        k = rng.randint(s.raw_min, s.raw_max)
        out[s.name] = rng.choice([
            s.minimum, s.maximum, s.minimum - s.scale, s.maximum + 3 * s.scale, s.physical(k),
            s.physical(k) + 0.5 * s.scale, s.physical(k) - 0.5 * s.scale, float("nan"),
            rng.uniform(s.minimum - abs(s.minimum), s.maximum + abs(s.maximum)), 0.0])
    return out


@pytest.mark.parametrize("spec", SPECS, ids=lambda m: f"{m.name}{'-fd' if m.is_fd else ''}")
def test_generated_functions_equal_the_signal_specs_on_every_signal(spec: MessageSpec) -> None:
    rng = random.Random(spec.frame_id)
    for _ in range(400):
        values = _hard_values(spec, rng)
        got = spec.quantizer.quantize(values)
        want = _reference_quantize(spec, values)
        assert list(got) == list(want) and all(got[n] == want[n] for n in want), (values, got, want)
        assert quantize(spec, values) == got  # the codec takes the generated path for a whole message
        clamped, n = spec.quantizer.clamp(values)
        want_c, want_n = _reference_clamp(spec, values)
        assert n == want_n and clamped == want_c
        assert clamp(spec, values) == (clamped, n)


def test_a_subset_or_a_wrong_name_takes_the_generic_path() -> None:
    spec = next(m for m in SPECS if len(m.signals) >= 3)
    first, second, *_ = spec.signal_names
    part = {first: 1e9, second: float("nan")}
    assert quantize(spec, part) == _reference_quantize(spec, part)
    assert clamp(spec, part) == _reference_clamp(spec, part)
    wrong = {("nosuch" if n == first else n): 0.0 for n in spec.signal_names}  # as many entries, one unknown
    with pytest.raises(CodecError, match="unknown signal"):
        quantize(spec, wrong)
    with pytest.raises(CodecError, match="unknown signal"):
        clamp(spec, wrong)


def test_the_source_holds_only_the_dbc_numbers() -> None:
    spec = SPECS[0]
    src = spec.quantizer.source
    assert src.startswith("def clamp(values):") and "def quantize(values):" in src
    assert all(repr(n) in src for n in spec.signal_names) and "import" not in src
