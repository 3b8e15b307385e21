"""The ``ecu`` command.

    ecu run [--model PATH] [--controller NAME] [--oracle] --interface remote --channel URL
    ecu controllers     the registered control laws
    ecu inputs          the virtual sensor's input contract, in order, with units
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace

from common.cli import OneLineArgumentParser, milliseconds, positive_float, run_cli
from common.sched_slice import request_short_slice
from common.stop import StopFlag
from common.summary import add_summary_argument, write_summary
from dbc.bus.config import BusConfigError, add_bus_arguments, bus_config_from_args, open_bus
from dbc.contract import default_contract
from dbc.dbc_option import add_dbc_argument, contract_from_args
from dbc.errors import DbcError
from ecu.calibration import EcuCalibration, law_bias_time_arg
from ecu.contract import VIRTUAL_SENSOR_TARGETS, input_units
from ecu.controllers import DEFAULT_CONTROLLER, controller_names, describe, load_controller_params
from ecu.core import EcuCore
from ecu.cycle_trace import CycleTrace
from ecu.cycle_warmup import WARM_LEAD_S
from ecu.domain_guard import policy_warning
from ecu.errors import EcuError
from ecu.frames import check_ecu_contract
from ecu.node import EcuNode
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor


def _cmd_run(args: argparse.Namespace) -> int:
    stop = StopFlag().install()  # first: a stop during start-up is graceful too
    request_short_slice()  # wake-ups preempt a busy core sooner (common.sched_slice)
    sensor = None if args.model.lower() == "none" else VirtualSensor.load(args.model)
    contract = contract_from_args(args)
    cal = replace(EcuCalibration(), cycle_s=1.0 / (args.rate or contract.cycle_rate_hz),
                  law_bias_time_s=args.law_bias_time)
    core = EcuCore(sensor, args.controller, load_controller_params(args.params, args.controller), cal,
                   oracle=args.oracle, guard=not args.no_guard)
    if core.guard is not None and (warning := policy_warning(sensor.metadata, args.controller)):
        print(f"ecu: warning: {warning}", file=sys.stderr, flush=True)
    check_ecu_contract(contract, core.required_signals)
    bus_cfg = bus_config_from_args(args)
    bus = open_bus(bus_cfg, reconnect=bus_cfg.interface == "remote")  # the hub may restart mid-run
    node = EcuNode(core, bus, contract, warm_lead_s=args.warm_lead_ms / 1000.0)
    if args.trace:
        node.trace = CycleTrace()
    try:
        print("READY", flush=True)
        node.serve(should_stop=stop)
    finally:
        stop.ignore_further()
        bus.shutdown()
        if node.trace is not None:
            node.trace.write_csv(args.trace)
        stats = node.summary()
        write_summary(args.summary_json, stats)
        print("ecu " + json.dumps(stats), file=sys.stderr, flush=True)
    return 0


def _cmd_controllers(_args: argparse.Namespace) -> int:
    for name in controller_names():
        label = f"{name} (default)" if name == DEFAULT_CONTROLLER else name
        print(f"{label:26s} {describe(name)}")
    return 0


def _cmd_inputs(args: argparse.Namespace) -> int:
    from ecu.derived_inputs import DERIVED_INPUTS, FILTER_ACCEL_STD_KEY, filter_calibration, is_derived

    sensor = VirtualSensor.load(args.model)
    names = sensor.input_names
    units = input_units([n for n in names if not is_derived(n)])
    rate = f"{1 / sensor.cycle_s:g} Hz"
    window = (f"; each of the last {sensor.window} samples at {rate}, oldest first (at a faster ECU rate, a whole "
              "multiple of it, every n-th cycle's)" if sensor.window > 1 else f"; trained at {rate}")
    print(f"{args.model}: inputs in ONNX order{window}:")
    for i, name in enumerate(names):
        if is_derived(name):
            unit, what = DERIVED_INPUTS[name]
            print(f"  {i:2d}  {name:22s} [{unit}]  computed by the ECU: {what}")
        else:
            print(f"  {i:2d}  {name:22s} [{units[name]}]  from the bus")
    print("outputs: " + ", ".join(VIRTUAL_SENSOR_TARGETS) + " [m/s]")
    if any(n.startswith(("kf_", "preview_")) for n in names):  # the preview falls back to the filter
        qc = filter_calibration(sensor.metadata)
        print(f"its quarter-car filter assumes {qc.accel_std_mps2:g} m/s^2 of noise on each corner's acceleration"
              f"{'' if FILTER_ACCEL_STD_KEY in sensor.metadata else ' (the default: the model names none)'}")
    others = [n for n in DERIVED_INPUTS if n not in names]
    if others:
        print("the ECU can also compute, for a model that names them in its metadata 'input_names': "
              + ", ".join(others))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineArgumentParser(prog="ecu", description="Suspension ECU: virtual sensor and damper control.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    run = sub.add_parser("run", help="run the ECU as a CAN node",
                         description="Decode and check every frame (CRC, counter, length, range; an input "
                         "message times out after 3 cycles), check the values' plausibility, run the ONNX virtual "
                         "sensor and the control law each cycle, send ECU_DAMPER_CMD, ECU_STATUS and "
                         "ECU_VS_ESTIMATES (one ECU_CONTROL frame on dbc/suspension_fd.dbc, CAN FD). States: INIT "
                         "until every input is valid, ACTIVE (the law), DEGRADED "
                         "(a sensor input or the sensor output unusable: fixed comfort current 0.7 A), FAILSAFE "
                         "(IMU body signals unusable: passive-equivalent current); recovery after 10 good cycles. "
                         "On the hub a lost bus is reported and rejoined. Runs until SIGINT/SIGTERM (exit 0).")
    run.add_argument("--model", default=str(SHIPPED_MODEL),
                     help="ONNX virtual sensor: a file with 4 outputs or a folder of 4 per-corner files (default: "
                     "the corpus-trained ecu/models/hybrid-ripple; the earlier ecu/models/hybrid-preview and "
                     "ecu/models/hybrid and the thesis network ecu/models/thesis-mlp are shipped beside it); "
                     "'none' runs without a sensor (laws that "
                     "need it then stay in FAILSAFE)")
    run.add_argument("--controller", default=DEFAULT_CONTROLLER, choices=controller_names(),
                     help="control law (default %(default)s; 'ecu controllers' lists them)")
    run.add_argument("--controller-params", "--params", dest="params", metavar="FILE",
                     help="TOML file with the controller's parameters ([controller] table; --params is the old name). "
                     "Every law also takes speed_min_kmh and speed_max_kmh: outside them the ECU commands the damper's "
                     "own passive-equivalent setting (ecu/law_domain.py; rig run --tuned adds the tuning speeds)")
    run.add_argument("--law-bias-time", type=law_bias_time_arg, default=0.0, metavar="S",
                     help="DC blocker on the vertical acceleration before the law's heave integrator, time constant "
                     "S seconds (default 0: none); an accelerometer bias then decays out of the body velocity "
                     "instead of holding it at bias x 2 s")
    run.add_argument("--no-guard", action="store_true",
                     help="do not check the virtual sensor against its training domain and the quarter-car filter "
                     "(ecu/domain_guard.py; on by default: outside the domain the ECU goes DEGRADED)")
    run.add_argument("--oracle", action="store_true",
                     help="use the plant's bench-only truth of the unsprung velocities instead of the sensor")
    run.add_argument("--rate", type=positive_float, default=None,
                     help="control rate [Hz] (default: the DBC's cycle rate, "
                          f"{default_contract().cycle_rate_hz:g} for suspension.dbc)")
    run.add_argument("--warm-lead-ms", type=milliseconds, default=WARM_LEAD_S * 1000, metavar="MS",
                     help="in real time, wake this long before the next cycle is due and run the cycle's pure parts "
                     "once on the last inputs, results thrown away, so the cycle finds its code and data in the "
                     "caches (ecu/cycle_warmup.py). Default 0 = never: on a 2-core machine a 1 ms lead cut the "
                     "ECU's latency by a fifth but delayed the plant's own wake-ups. Cycles less than half a period "
                     "apart, as in lock-step, are never warmed")
    run.add_argument("--trace", metavar="FILE.csv",
                     help="write, per step sync, the hub's stamp on the step's first frame, when the ECU had that "
                     "frame, when it had the sync and when its command was encoded [s, wall clock] to this CSV at "
                     "the end; joined with 'plant run --trace' (rig run --trace, benchmarks/step_breakdown.py) they "
                     "say where a lock-step step's time goes")
    add_summary_argument(run)
    add_dbc_argument(run)
    add_bus_arguments(run)
    run.set_defaults(func=_cmd_run)
    sub.add_parser("controllers", help="list the control laws",
                   description="List the control laws 'ecu run --controller' accepts, one line each, the default "
                   "marked; their parameters load with --controller-params FILE.").set_defaults(func=_cmd_controllers)
    inputs = sub.add_parser("inputs", help="print a virtual sensor's inputs, in order, and where each comes from",
                            description="List the inputs a virtual-sensor model asks for (its metadata "
                            "'input_names'), in ONNX order with units, and whether each is read from the bus or "
                            "computed by the ECU itself (its last commanded currents, the quarter-car filter, "
                            "the speed from the wheel speeds).")
    inputs.add_argument("--model", default=str(SHIPPED_MODEL), help="model file or folder (default: the shipped "
                        "default, %(default)s)")
    inputs.set_defaults(func=_cmd_inputs)
    return parser


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(_main, argv, (EcuError, DbcError, BusConfigError), "ecu")


if __name__ == "__main__":
    sys.exit(main())
