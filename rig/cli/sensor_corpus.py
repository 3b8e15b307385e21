"""``rig train --corpus``: a sensor family trained on the scenario corpus (rig/sensor/corpus_train.py).

Its own module because the corpus families (and the recurrent one) have their own options and
progress reporting, apart from the thesis's per-corner networks of ``rig train --data``.
"""

from __future__ import annotations

import argparse
import sys


def refuse_corpus_options(args: argparse.Namespace) -> bool:
    """True (and one line on stderr) if a ``--data`` training was given options only a corpus family takes."""
    given = [f for f, v in (("--limit", args.limit), ("--window", args.window), ("--loss", args.loss),
                            ("--no-noise", args.no_noise or None)) if v is not None]
    if given:
        print(f"rig train: error: {', '.join(given)}: only with --corpus (the thesis network of --data trains as "
              "Table 2.3 says)", file=sys.stderr)
    return bool(given)


def cmd_train_corpus(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from rig.sensor.corpus_train import CORPUS_MODELS, CORPUS_TRAIN, train_corpus_model, write_corpus_card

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
    cfg = replace(CORPUS_TRAIN, epochs=args.epochs or CORPUS_TRAIN.epochs, seed=args.seed)
    bar = tqdm(total=cfg.epochs, unit="epoch", disable=not sys.stderr.isatty())
    relative = args.model != "gru" and (args.loss or CORPUS_MODELS[args.model].loss) == "relative"

    def on_epoch(epoch: int, train_loss: float, val_loss: float) -> None:
        what = (f"validation loss {val_loss:.4g} (relative)" if relative
                else f"validation RMSE {val_loss ** 0.5:.4f} m/s")
        bar.set_description(what)
        bar.update(1)
        if not sys.stderr.isatty():
            print(f"rig train: epoch {epoch}/{cfg.epochs}, {what}", file=sys.stderr, flush=True)

    say = lambda s: print(f"rig train: {s}", file=sys.stderr, flush=True)  # noqa: E731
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
                                  window=args.window, hidden=args.hidden, loss=args.loss, on_epoch=on_epoch,
                                  progress=say)
    finally:
        bar.close()
    card = write_corpus_card(done)
    print(f"wrote {done.path} and {card}: validation RMSE {done.val_rmse_mps:.4f} m/s on held-back corpus scenarios "
          f"(epoch {done.best_epoch}); score it with: rig evaluate-sensor --set held-out --models {done.path} "
          "--out DIR")
    return 0
