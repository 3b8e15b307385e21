"""``rig train --corpus``: a sensor family trained on the scenario corpus (rig/sensor/corpus_train.py).

Its own module because the corpus families (and the recurrent one) have their own options and
progress reporting, apart from the thesis's per-corner networks of ``rig train --data``.
"""

from __future__ import annotations

import argparse
import math
import sys

from rig.sensor.corpus_data import PREVIEW_NOISES
from rig.sensor.relative_loss import LOSSES


def add_corpus_options(parser: argparse.ArgumentParser) -> None:
    """The options of ``rig train`` that only a corpus family takes (refused with ``--data``)."""
    parser.add_argument("--model", choices=("tdnn-12", "mlp-c", "tdnn-c", "hybrid", "hybrid-preview", "hybrid-ripple",
                                                 "hybrid-damped", "gru"),
                        default="hybrid-ripple",
                        help="with --corpus: tdnn-12 (10-sample window of the 12 thesis signals), mlp-c (one sample of "
                        "those plus accel_x/y and the ECU's own currents), tdnn-c (a 10-sample window of them), "
                        "hybrid (tdnn-c correcting the quarter-car filter), hybrid-preview (hybrid plus its own front "
                        "estimates one wheelbase ago), hybrid-ripple (hybrid-preview plus each wheel's speed over "
                        "the four's mean, which carries the wheel's own vertical motion: the shipped sensor), "
                        "hybrid-damped (hybrid-preview plus the quarter-car filter scheduled on the damping the ECU "
                        "commanded), gru (a recurrent network correcting the filter, its state carried by the ECU); "
                        "default hybrid-ripple")
    parser.add_argument("--limit", type=int, default=None,
                        help="with --corpus: use only the first N finished scenarios (a scenario the corpus "
                        "could not run is skipped, so a grown corpus can give later ones)")
    parser.add_argument("--window", type=int, default=None, help="with --corpus: history length in 10 ms cycles "
                        "(default: the family's, 10 for tdnn-12, tdnn-c and the hybrids, 1 for mlp-c; not for gru)")
    parser.add_argument("--no-noise", action="store_true", help="with --corpus: train on exact sensor signals")
    parser.add_argument("--exact-share", type=float, default=None, metavar="F",
                        help="with --corpus: this share (0..1) of the scenarios, drawn per scenario, keeps exact "
                        "sensor signals, the rest the production errors (default 0: all with errors; "
                        "docs/virtual-sensor.md)")
    parser.add_argument("--loss", choices=tuple(LOSSES), default=None,
                        help="with --corpus: mse, or relative (each corner's squared error / its true RMS velocity "
                        "in that scenario, >= 0.05 m/s: quiet roads count as R^2 counts them; "
                        "rig/sensor/relative_loss.py); default relative for hybrid-preview, "
                        "hybrid-ripple (the shipped sensor) and hybrid-damped, "
                        "mse for the others; not for gru")
    parser.add_argument("--stride", type=int, default=None,
                        help="with --corpus: train on every N-th window of each scenario (default 1: all). "
                        "Windows 10 ms apart share all but one sample, so a corpus N times larger trains on as many "
                        "windows (an epoch's time) as the whole of one N times smaller, but not as well "
                        "(docs/virtual-sensor.md); not for gru")
    parser.add_argument("--preview-noise", choices=PREVIEW_NOISES, default=None,
                        help="with --corpus, for the families with the wheelbase preview: how large the noise on the "
                        "preview's training values "
                        "is: scaled (default, as the shipped sensor: the fed-back estimate's fitted error for that "
                        "scenario's wheel motion, less on smooth roads; rig/sensor/corpus_data.py) or fixed "
                        "(0.08 m/s, as the version before it)")
    parser.add_argument("--filter-accel-std", type=float, default=None, metavar="M/S2",
                        help="with --corpus, for the families that read the quarter-car filter (hybrid, "
                        "hybrid-preview, hybrid-ripple, hybrid-damped): the noise [m/s^2] the filter assumes on "
                        "each corner's acceleration, kept in the model's metadata so the ECU runs the same filter "
                        "(default 0.3, the ECU's own filter; the rate gyros' noise, differenced, is about 0.4 at "
                        "the rear axle: docs/virtual-sensor.md)")
    parser.add_argument("--lr-drop-every", type=int, default=None, metavar="N",
                        help="with --corpus: halve Adam's learning rate (0.003 at the start) every N epochs "
                        "(default 3, as the shipped hybrid-ripple: its 16 epochs end at 1/32 of it); not for gru")


def refuse_corpus_options(args: argparse.Namespace) -> bool:
    """True (and one line on stderr) if a ``--data`` training was given options only a corpus family takes."""
    given = [f for f, v in (("--limit", args.limit), ("--window", args.window), ("--loss", args.loss),
                            ("--stride", args.stride), ("--no-noise", args.no_noise or None),
                            ("--preview-noise", args.preview_noise), ("--exact-share", args.exact_share),
                            ("--lr-drop-every", args.lr_drop_every), ("--filter-accel-std", args.filter_accel_std))
             if v is not None]
    if given:
        print(f"rig train: error: {', '.join(given)}: only with --corpus (the thesis network of --data trains as "
              "Table 2.3 says)", file=sys.stderr)
    return bool(given)


def cmd_train_corpus(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from ecu.wheelbase_preview import PREVIEW_INPUTS
    from rig.sensor.corpus_train import (
        CORPUS_MODELS,
        CORPUS_TRAIN,
        reads_quarter_car_filter,
        train_corpus_model,
        write_corpus_card,
    )

    if args.window is not None and (args.window < 1 or args.model == "gru"):
        what = "the gru carries its own state" if args.model == "gru" else f"{args.window} is not a positive count"
        print(f"rig train: error: --window: {what} (see 'rig train --help')", file=sys.stderr)
        return 2
    if args.hidden is not None and args.model == "gru":
        print("rig train: error: --hidden: the gru's layers are its own (rig/sensor/recurrent.py); drop --hidden",
              file=sys.stderr)
        return 2
    if args.loss is not None and args.model == "gru":
        print("rig train: error: --loss: the gru trains with its own loss (rig/sensor/recurrent.py); drop --loss",
              file=sys.stderr)
        return 2
    if args.stride is not None and (args.stride < 1 or args.model == "gru"):
        what = "the gru trains on whole sequences" if args.model == "gru" else f"{args.stride} is not a positive count"
        print(f"rig train: error: --stride: {what} (see 'rig train --help')", file=sys.stderr)
        return 2
    with_preview = [n for n, spec in CORPUS_MODELS.items() if set(PREVIEW_INPUTS) & set(spec.inputs)]
    if args.preview_noise is not None and args.model not in with_preview:
        print(f"rig train: error: --preview-noise: {args.model} has no wheelbase preview; only "
              f"{' and '.join(with_preview)} take it", file=sys.stderr)
        return 2
    if args.lr_drop_every is not None and (args.lr_drop_every < 1 or args.model == "gru"):
        what = ("the gru trains with its own schedule (rig/sensor/recurrent.py)" if args.model == "gru"
                else f"{args.lr_drop_every} is not a positive count of epochs")
        print(f"rig train: error: --lr-drop-every: {what} (see 'rig train --help')", file=sys.stderr)
        return 2
    if args.exact_share is not None and (not 0.0 <= args.exact_share <= 1.0 or args.no_noise or args.model == "gru"):
        what = ("--no-noise trains on exact signals only" if args.no_noise else
                "the gru loads its own data" if args.model == "gru" else f"{args.exact_share:g} is not a share 0..1")
        print(f"rig train: error: --exact-share: {what} (see 'rig train --help')", file=sys.stderr)
        return 2
    reads_filter = args.model in CORPUS_MODELS and reads_quarter_car_filter(CORPUS_MODELS[args.model])
    level_ok = args.filter_accel_std is not None and math.isfinite(args.filter_accel_std) and args.filter_accel_std > 0
    if args.filter_accel_std is not None and not (level_ok and reads_filter):
        what = (f"{args.filter_accel_std:g} is not a positive, finite noise level" if not level_ok else
                f"{args.model} takes no filter setting; only the hybrid families do")
        print(f"rig train: error: --filter-accel-std: {what} (see 'rig train --help')", file=sys.stderr)
        return 2
    cfg = replace(CORPUS_TRAIN, epochs=args.epochs or CORPUS_TRAIN.epochs, seed=args.seed,
                  lr_drop_every=args.lr_drop_every or CORPUS_TRAIN.lr_drop_every)
    bar = tqdm(total=cfg.epochs, unit="epoch", disable=not sys.stderr.isatty())
    relative = args.model != "gru" and (args.loss or CORPUS_MODELS[args.model].loss) == "relative"

    def on_epoch(epoch: int, train_loss: float, val_loss: float) -> None:
        what = (f"validation loss {val_loss:.4g} (relative)" if relative
                else f"validation RMSE {val_loss ** 0.5:.4f} m/s")
        bar.set_description(what)
        bar.update(1)
        if not sys.stderr.isatty():
            print(f"rig train: epoch {epoch}/{cfg.epochs}, {what}", file=sys.stderr, flush=True)

    load_bar = tqdm(unit="scenario", desc="loading the corpus", leave=False, disable=not sys.stderr.isatty())

    def say(message: str) -> None:
        load_bar.close()  # the loading is over by the first message; its bar gives way to the line
        tqdm.write(f"rig train: {message}", file=sys.stderr)  # above a running epoch bar, not through it
        sys.stderr.flush()

    def on_load(k: int, n: int) -> None:
        if load_bar.total is None:  # the first scenario loaded (one on an evaluation road is skipped, not counted)
            load_bar.reset(total=n)
            if not sys.stderr.isatty():
                say(f"loading {n} corpus scenarios")
        load_bar.n = k
        load_bar.refresh()
    try:
        if args.model == "gru":
            from rig.sensor.recurrent import GruConfig, train_gru_model

            gcfg = replace(GruConfig(), epochs=args.epochs or GruConfig().epochs, seed=args.seed)
            path, w, n = train_gru_model(args.corpus, args.out, gcfg, noise=not args.no_noise, limit=args.limit,
                                         on_epoch=on_epoch, progress=say)
            print(f"wrote {path}: validation RMSE {w.val_rmse_mps:.4f} m/s on held-back corpus scenarios "
                  f"(epoch {w.best_epoch}, {n} scenarios)")
            return 0
        done = train_corpus_model(args.corpus, args.model, args.out, cfg, noise=not args.no_noise, limit=args.limit,
                                  window=args.window, hidden=args.hidden, loss=args.loss, stride=args.stride or 1,
                                  preview_noise=args.preview_noise, exact_share=args.exact_share or 0.0,
                                  filter_accel_std_mps2=args.filter_accel_std,
                                  on_epoch=on_epoch,
                                  progress=say, loading=on_load)
    finally:
        load_bar.close()
        bar.close()
    card = write_corpus_card(done)
    print(f"wrote {done.path} and {card}: validation RMSE {done.val_rmse_mps:.4f} m/s on held-back corpus scenarios "
          f"(epoch {done.best_epoch}); score it with: rig evaluate-sensor --set held-out --models {done.path} "
          "--out DIR")
    return 0
