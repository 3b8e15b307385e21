"""The fault-kind registry: every kind states what it is, its example parses, and a new kind is one class.

The transforms of the shipped kinds are proven in tests/test_faults.py; this file checks the registry
itself, and that a kind defined here (outside the package) flows through the spec parser and the
frame stage without a change anywhere else.
"""

from __future__ import annotations

import pytest

from rig.injection import registry
from rig.injection.kinds import KIND_MODULES
from rig.injection.registry import NodeKind, Output, ProxyKind, UnknownKindError, register
from rig.injection.spec import KINDS, NODE_KINDS, OPTIONS, PROXY_KINDS, FaultSpec, FaultSpecError, options, parse_fault
from rig.injection.stage import FaultStage


def test_every_kind_module_registers_one_kind_in_order():
    assert tuple(m.replace("_", "-") for m in KIND_MODULES) == KINDS
    assert PROXY_KINDS + NODE_KINDS == KINDS
    assert NODE_KINDS == ("flood-unknown", "spoof-command")


@pytest.mark.parametrize("name", KINDS)
def test_each_kind_describes_itself_and_its_example_parses(name: str):
    kind = registry.get(name)
    assert kind.help and kind.verb
    assert set(kind.options) <= {"p", "delay", "value", "rate", "mode"}
    assert OPTIONS[name][-3:] == ("start", "stop", "seed")
    spec = parse_fault(kind.example)
    assert spec.kind == name
    assert parse_fault(spec.to_text()) == spec
    assert spec.message is None or kind.target != "none"
    assert isinstance(kind, NodeKind) == (kind.target == "none")


def test_unknown_kind_and_double_registration_are_refused():
    with pytest.raises(UnknownKindError, match="valid kinds: drop"):
        registry.get("dorp")

    class AnotherDrop(ProxyKind):
        name = "drop"
        verb = "dropped"
        options = ("p",)
        help = "again"
        example = "drop"

    with pytest.raises(ValueError, match="registered twice"):
        register(AnotherDrop)


def test_a_new_kind_is_one_class():
    """A kind that zeroes the payload: registered here, parsed, applied by the stage, counted."""

    @register
    class ZeroPayload(ProxyKind):
        name = "zero-payload-test"
        verb = "zeroed"
        options = ("p",)
        help = "every byte set to 0"
        example = "zero-payload-test:ECU_DAMPER_CMD"

        def apply(self, spec, state, item, rng, values, counter, contract):
            return [item._replace(data=bytes(len(item.data)))]

    try:
        spec = parse_fault("zero-payload-test:ECU_DAMPER_CMD,start=1")
        assert spec == FaultSpec("zero-payload-test", "ECU_DAMPER_CMD", start_s=1.0)
        assert options("zero-payload-test") == ("p", "start", "stop", "seed")
        stage = FaultStage([spec])
        frame_id = stage.contract.by_name("ECU_DAMPER_CMD").frame_id
        data = bytes(range(1, 9))
        assert stage.process(frame_id, data, 0.0) == [Output(0.0, frame_id, data)]  # before its window
        stage.set_time(1.0, 0.0)
        assert stage.process(frame_id, data, 0.5) == [Output(0.5, frame_id, bytes(8))]
        assert stage.counters["zeroed"] == 1
    finally:
        registry._KINDS.pop("zero-payload-test", None)
    with pytest.raises(FaultSpecError, match="unknown kind 'zero-payload-test'"):
        parse_fault("zero-payload-test:ECU_DAMPER_CMD")
