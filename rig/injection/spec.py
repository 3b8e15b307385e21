"""Fault injection, the pure part: what a fault is (:class:`FaultSpec`), how the CLI spells it
(:func:`parse_fault`); how one frame becomes zero or more frames is :mod:`rig.injection.stage`.

Why pure: the proxy and the flood node own the sockets, threads and clocks; everything that decides
what happens to a frame takes the frame, the wall time and the simulated time as arguments and
draws from a seeded :class:`random.Random`, so a test can prove each transform exactly.

Spec format (one ``--fault``): ``KIND[:MESSAGE[.SIGNAL]][,KEY=VALUE ...]``, e.g.::

    drop:PLANT_IMU_ACCEL,p=0.5,start=3,stop=6       delay:PLANT_WHEEL_SPEEDS_F,delay=0.05
    stuck-signal:PLANT_IMU_ACCEL.accel_z,start=3      flood-unknown,rate=2000
    spoof-command,rate=100,mode=data-id

Windows (``start``/``stop``) are in *simulated* seconds, so a fault hits the same part of a
scenario whatever the wall-clock pace of the run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from dbc.contract import Contract, default_contract
from dbc.errors import DbcError
from rig.injection import kinds as _kinds  # noqa: F401  (registers every kind)
from rig.injection import registry
from rig.injection.kinds.spoof_command import SPOOF_MODES
from rig.injection.registry import NodeKind, ProxyKind

__all__ = ["KINDS", "NODE_KINDS", "OPTIONS", "PROXY_KINDS", "SPOOF_MODES", "VERBS", "FaultSpec", "FaultSpecError",
           "check_fault", "options", "parse_fault"]

#: CLI key -> FaultSpec field.
_FIELDS = {"p": "probability", "delay": "delay_s", "value": "value", "rate": "rate_hz", "start": "start_s",
           "stop": "stop_s", "seed": "seed", "mode": "mode"}
_COMMON = ("start", "stop", "seed")


def options(kind: str) -> tuple[str, ...]:
    """The CLI keys ``kind`` takes: its own, then the window and seed every kind takes."""
    return (*registry.get(kind).options, *_COMMON)


# The shipped kinds as constants, for readers that list them; the parser and the stage ask the registry.
KINDS = registry.names()
PROXY_KINDS = tuple(k for k in KINDS if isinstance(registry.get(k), ProxyKind))
NODE_KINDS = tuple(k for k in KINDS if isinstance(registry.get(k), NodeKind))  # a third node sends their frames
#: The counter each kind increments when it acts on a frame.
VERBS = {k: registry.get(k).verb for k in KINDS}
OPTIONS = {k: options(k) for k in KINDS}


class FaultSpecError(DbcError, ValueError):
    """A fault spec is malformed or names what the DBC lacks; one line for the user.

    A ``DbcError`` (like the rig's ``HubError``), because a fault is stated in the contract's terms and
    every command already reports that family in one line with exit code 2.
    """


@dataclass(frozen=True)
class FaultSpec:
    """One fault: what it does, to which message, how often and when (simulated seconds)."""

    kind: str
    message: str | None = None  # None: every message (proxy kinds); always None for flood/spoof
    signal: str | None = None  # stuck-signal only
    probability: float = 1.0  # per frame
    delay_s: float = 0.0
    value: float | None = None  # stuck-signal: None = the value at fault start
    rate_hz: float = 100.0  # flood-unknown / spoof-command
    start_s: float = 0.0
    stop_s: float | None = None  # None: until the end
    seed: int = 0
    mode: str = "crc"  # spoof-command: wrong "crc" or CRC with a wrong "data-id"

    def __post_init__(self) -> None:
        bad = self._problem()
        if bad:
            raise FaultSpecError(f"fault '{self.to_text()}': {bad}")

    def _problem(self) -> str | None:
        if self.kind not in registry.names():
            return f"unknown kind '{self.kind}'; valid kinds: {', '.join(registry.names())}"
        kind = registry.get(self.kind)
        if kind.target == "none" and (self.message or self.signal):
            return f"{self.kind} takes no message (it sends its own frames)"
        if (kind.target == "signal") != (self.signal is not None) or (self.signal and not self.message):
            return (f"{self.kind} needs MESSAGE.SIGNAL" if kind.target == "signal"
                    else f"{self.kind} takes a message, not a signal")
        finite = (self.probability, self.delay_s, self.rate_hz, self.start_s, self.stop_s or 0.0, self.value or 0.0)
        if not all(math.isfinite(v) for v in finite):
            return "numbers must be finite"
        if not 0.0 <= self.probability <= 1.0:
            return f"p={self.probability:g} outside 0..1"
        if self.delay_s < 0:
            return "delay needs delay=SECONDS > 0"
        if self.rate_hz <= 0:
            return f"rate={self.rate_hz:g} must be > 0 frames per second"
        if self.start_s < 0 or (self.stop_s is not None and self.stop_s <= self.start_s):
            return f"window start={self.start_s:g} stop={self.stop_s:g} must satisfy 0 <= start < stop"
        return kind.check(self)

    @property
    def target(self) -> str | None:
        """``MESSAGE`` or ``MESSAGE.SIGNAL`` as written in the spec."""
        return f"{self.message}.{self.signal}" if self.signal else self.message

    def active(self, sim_t: float) -> bool:
        """Whether the window holds simulated time ``sim_t`` (start inclusive, stop exclusive)."""
        return self.start_s <= sim_t and (self.stop_s is None or sim_t < self.stop_s)

    def to_text(self) -> str:
        """The spec in CLI form, only options that differ from the defaults (parse_fault reads it back)."""
        head = self.kind + (f":{self.target}" if self.target else "")
        defaults = FaultSpec.__dataclass_fields__
        opts = [f"{key}={_short(getattr(self, name))}" for key, name in _FIELDS.items()
                if getattr(self, name) != defaults[name].default]
        return ",".join([head, *opts])

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _short(v: object) -> str:
    """``3`` for 3.0 and ``0.05`` for 0.05, but every digit when ``:g`` would round."""
    if isinstance(v, float):
        return f"{v:g}" if float(f"{v:g}") == v else repr(v)
    return str(v)


def check_fault(spec: FaultSpec, contract: Contract | None = None, text: str | None = None) -> FaultSpec:
    """``spec`` if its message, signal and stuck value exist in the contract, else :class:`FaultSpecError`.

    ``text`` is the spec as the user wrote it, for the error line (default: :meth:`FaultSpec.to_text`).
    """
    c = contract or default_contract()
    where = f"fault '{spec.to_text() if text is None else text}'"
    if spec.message is not None and spec.message not in c.names:
        raise FaultSpecError(f"{where}: no message '{spec.message}' in {c.path.name}; "
                             f"valid messages: {', '.join(c.names)}")
    if spec.signal is not None:
        msg = c.by_name(spec.message or "")
        if spec.signal not in msg.signal_names:
            raise FaultSpecError(f"{where}: message {msg.name} has no signal '{spec.signal}'; "
                                 f"its signals: {', '.join(msg.signal_names)}")
        sig = msg.signal(spec.signal)
        if spec.value is not None and not sig.minimum <= spec.value <= sig.maximum:
            raise FaultSpecError(f"{where}: value={spec.value:g} outside [{sig.minimum:g}, {sig.maximum:g}] "
                                 f"{sig.unit}".rstrip())
    return spec


def _number(where: str, key: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise FaultSpecError(f"{where}: {key}={text} is not a number") from None
    if not math.isfinite(v):
        raise FaultSpecError(f"{where}: {key}={text} is not finite")
    return v


def parse_fault(text: str, contract: Contract | None = None) -> FaultSpec:
    """The :class:`FaultSpec` of one ``--fault`` argument, checked against the contract."""
    where = f"fault '{text}'"
    head, *parts = [p.strip() for p in text.strip().split(",")]
    kind, _, target = (s.strip() for s in head.partition(":"))
    if kind not in registry.names():
        raise FaultSpecError(f"{where}: unknown kind '{kind}'; valid kinds: {', '.join(registry.names())}")
    message, _, signal = target.partition(".")
    fields: dict[str, object] = {"kind": kind, "message": message or None, "signal": signal or None}
    if registry.get(kind).target == "signal" and not signal:
        raise FaultSpecError(f"{where}: {kind} needs MESSAGE.SIGNAL, e.g. {registry.get(kind).example}")
    for part in parts:
        key, eq, value = (s.strip() for s in part.partition("="))
        if not eq or not key:
            raise FaultSpecError(f"{where}: '{part}' is not KEY=VALUE")
        if key not in options(kind):
            raise FaultSpecError(f"{where}: option '{key}' does not apply to {kind} "
                                 f"({kind} takes {', '.join(options(kind))})")
        if key == "mode":
            fields["mode"] = value
        elif key == "seed":
            try:
                fields["seed"] = int(value, 0)
            except ValueError:
                raise FaultSpecError(f"{where}: seed={value} is not an integer") from None
        else:
            fields[_FIELDS[key]] = _number(where, key, value)
    try:
        spec = FaultSpec(**fields)  # type: ignore[arg-type]
    except FaultSpecError as exc:  # say it about the text as written
        problem = str(exc).split("': ", 1)[-1]
        raise FaultSpecError(f"{where}: {problem}") from None
    return check_fault(spec, contract, text)
