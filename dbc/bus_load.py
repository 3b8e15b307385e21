"""Worst-case CAN bus load of the contract, computed from the DBC.

A classic CAN frame with an 11-bit identifier and ``n`` data bytes occupies at most

    C(n) = 8n + 47 + floor((34 + 8n - 1) / 4)   bits

on the wire: 8n data bits, 47 bits of fixed overhead (SOF, ID, RTR, IDE, r0, DLC, CRC
field, delimiters, ACK, EOF and the 3-bit interframe space), plus the worst-case
stuff bits of the 34 + 8n bits that are subject to bit stuffing. For n = 8 that is
135 bits (111 without stuffing), 0.27 ms at 500 kbit/s.
Source: R. I. Davis, A. Burns, R. J. Bril, J. J. Lukkien, "Controller Area Network
(CAN) schedulability analysis: Refuted, revisited and revised", Real-Time Systems
35(3):239-272, 2007 (frame length C_m with g = 34 for standard IDs).

Load = sum over messages of C(n) * rate / bitrate: 1.0 means the bus is saturated.
``python -m dbc.bus_load`` prints the load of this project's bus at a few control rates.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence

from common.cli import OneLineArgumentParser, positive_float, run_cli

from .contract import Contract, MessageSpec, default_contract, load_contract
from .errors import DbcError

__all__ = ["bus_load", "frame_bits", "frame_time_s", "main", "max_rate_hz"]

#: Bits per frame before stuffing, besides the data: standard-ID overhead of Davis et al.
_OVERHEAD_BITS = 47
#: Bits exposed to stuffing besides the data (SOF to the end of the CRC, standard ID).
_STUFFABLE_BITS = 34
#: Load budget this project keeps for the worst case, leaving room for other traffic (fraction).
DESIGN_BUDGET = 0.35


def frame_bits(n_bytes: int) -> int:
    """Worst-case length in bits of a classic standard-ID frame with ``n_bytes`` data bytes."""
    if not 0 <= n_bytes <= 8:
        raise ValueError(f"classic CAN carries 0..8 data bytes, got {n_bytes}")
    return 8 * n_bytes + _OVERHEAD_BITS + (_STUFFABLE_BITS + 8 * n_bytes - 1) // 4


def frame_time_s(n_bytes: int, bitrate: int) -> float:
    """Worst-case transmission time of one frame, in seconds, at ``bitrate`` bit/s."""
    return frame_bits(n_bytes) / bitrate


def _selected(contract: Contract, include_bench: bool) -> Iterable[MessageSpec]:
    return (m for m in contract.messages if include_bench or not m.bench_only)


def bus_load(contract: Contract | None = None, bitrate: int | None = None, rate_hz: float | None = 100.0,
             include_bench: bool = True) -> float:
    """Worst-case bus load (fraction, 1.0 = saturated).

    Every message is sent once per cycle at ``rate_hz``, or at its own DBC cycle time
    when ``rate_hz`` is None. ``bitrate`` in bit/s defaults to the DBC's Baudrate.
    """
    contract = contract or default_contract()
    bitrate = bitrate or contract.bitrate
    bits_per_s = sum(frame_bits(m.length) * (rate_hz if rate_hz is not None else 1.0 / m.cycle_time_s)
                     for m in _selected(contract, include_bench))
    return bits_per_s / bitrate


def max_rate_hz(contract: Contract | None = None, limit: float = 1.0, bitrate: int | None = None,
                include_bench: bool = True) -> float:
    """Highest common send rate (Hz) whose worst-case load stays at ``limit`` or below."""
    load_at_1hz = bus_load(contract, bitrate, 1.0, include_bench)
    return limit / load_at_1hz if load_at_1hz > 0 else float("inf")


def _table(contract: Contract, bitrate: int, rates: tuple[float, ...]) -> str:
    n_all = len(contract.messages)
    n_ops = n_all - len(contract.bench_only)
    lines = [
        f"{contract.path.name}: {n_all} messages ({n_ops} operational + {n_all - n_ops} bench-only), "
        f"{bitrate // 1000} kbit/s, worst case {frame_bits(8)} bits per 8-byte frame",
        f"{'rate':>10} {'all messages':>14} {'no bench-only':>14}",
    ]
    for rate in rates:
        lines.append(f"{rate:>7.0f} Hz {bus_load(contract, bitrate, rate, True):>13.1%} "
                     f"{bus_load(contract, bitrate, rate, False):>14.1%}")
    lines.append(f"{'DBC cycle':>10} {bus_load(contract, bitrate, None, True):>13.1%} "
                 f"{bus_load(contract, bitrate, None, False):>14.1%}")
    for limit in (1.0, DESIGN_BUDGET):
        lines.append(f"max rate under {limit:.0%}: {max_rate_hz(contract, limit, bitrate, True):.1f} Hz "
                     f"(all), {max_rate_hz(contract, limit, bitrate, False):.1f} Hz (no bench-only)")
    return "\n".join(lines)


def _bitrate(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number of bit/s") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of bit/s, got {text}")
    return value


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineArgumentParser(prog="python -m dbc.bus_load", description=__doc__.splitlines()[0])
    parser.add_argument("--dbc", help="DBC file (default: the project's suspension.dbc)")
    parser.add_argument("--bitrate", type=_bitrate, help="bit/s (default: the DBC's Baudrate)")
    parser.add_argument("--rates", type=positive_float, nargs="+", default=[100.0, 200.0, 500.0], help="Hz")
    args = parser.parse_args(argv)
    contract = load_contract(args.dbc) if args.dbc else default_contract()
    print(_table(contract, args.bitrate or contract.bitrate, tuple(args.rates)))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dbc.bus_load``: a bad DBC or argument is one line on stderr and exit code 2."""
    return run_cli(_main, argv, (DbcError,), "python -m dbc.bus_load")


if __name__ == "__main__":
    sys.exit(main())
