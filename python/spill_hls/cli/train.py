"""`spill-hls train METHOD`: train or tune a controller (PID, GRU, TCN, LRU, observer) through the model."""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import check_output_file

if TYPE_CHECKING:
    from spill_hls.controllers.base import TorchController

#: The most DAgger rounds one command runs: the gathered data grows by a round's rollouts each
#: round, so the fitting time grows with the square of the rounds.
MAX_ROUNDS = 40
#: The most passes of the observer's coordinate search (ObserverTuneConfig's limit).
MAX_SEARCH_ROUNDS = 20
#: The largest --lr: Adam's state overflows float32 far below 1e300 (L2: a traceback after a step).
MAX_LR = 10.0
METHODS = ("pid-grid", "pid-gd", "gru", "tcn", "lru", "observer", "observer-gru")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train a controller (PID grid/GD, GRU+SL, TCN+SL, harmonic observer, "
        "a residual GRU on an observer)",
        description=__doc__,
    )
    p.add_argument("method", choices=METHODS)
    p.add_argument(
        "--hidden", type=int, default=16, help="GRU hidden size / TCN channels / LRU readout width (16)"
    )
    p.add_argument("--train-spills", type=int, default=100, help="training set size (100)")
    p.add_argument("--clip", type=float, default=None, help="action clip in A (default none)")
    p.add_argument(
        "--error-clip",
        default=None,
        metavar="LO,HI",
        help="gru: clamp the error s - 1 to [LO, HI] before the network (a `clip` layer on the FPGA); "
        "write a negative LO as --error-clip=-1,2",
    )
    p.add_argument(
        "--dilations",
        default=None,
        metavar="D1,D2,...",
        help="tcn: the layers' dilations (default 1,2,4,8,14: the paper's 59-sample window; with "
        "--teacher 1,2,4,8,16,32,64,128, which sees 511 samples, a whole spill)",
    )
    p.add_argument(
        "--action-noise",
        type=float,
        default=None,
        metavar="A",
        help="--teacher: std (A) of the noise on the previous-action input while fitting (0.3)",
    )
    p.add_argument(
        "--feedback",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="tcn --teacher: the first layer also reads the previous applied action (default on; "
        "--no-feedback: the error alone, as the paper's TCN)",
    )
    p.add_argument(
        "--lines",
        default=None,
        metavar="F1,F2,...",
        help="lru: the mains lines (Hz) its resonant modes start at (default: the spill model's 11 "
        "harmonics)",
    )
    p.add_argument("--free", type=int, default=None, help="lru: modes started spread up to 2 kHz (16)")
    p.add_argument(
        "--slow-taus",
        default=None,
        metavar="T1,T2,...",
        help="lru: time constants (s) of its slow real modes (default 1e-3,3e-3,1e-2,3e-2,1e-1; "
        "'none': none); a GRU started from an LRU has 2 units per mode",
    )
    p.add_argument(
        "--epochs",
        type=int,
        default=None,
        help="passes over the training set (default: --steps Adam steps); "
        "with --teacher: passes over the gathered data per DAgger round (20)",
    )
    p.add_argument("--steps", type=int, default=None, help="Adam steps (gru/tcn 300, pid-gd 60)")
    p.add_argument(
        "--batch", type=int, default=None, help="spills per Adam step (32; with --teacher: sequences, 64)"
    )
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate")
    p.add_argument(
        "--loss",
        choices=("sl", "sdf"),
        default="sl",
        help="gru/tcn training loss: sl, the paper's mean |I - 1| (default); "
        "sdf, 1 - mean SDF (what the experiment tables use)",
    )
    p.add_argument(
        "--schedule",
        choices=("constant", "cosine"),
        default="constant",
        help="gru/tcn learning rate: constant (default) or cosine decay to lr/10",
    )
    p.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="observer: passes of the coordinate search over its constants (2; 0 keeps the "
        "start's, for instance --init's); "
        "gru/tcn --teacher: DAgger rounds (12)",
    )
    p.add_argument(
        "--val-spills",
        type=int,
        default=200,
        help="observer: validation spills that score the tuned constants (200)",
    )
    p.add_argument(
        "--machine",
        default=None,
        metavar="SPEC",
        help="observer: build it for this machine (a machine.json from `spill-hls identify`, or "
        "SpillConfig FIELD=VALUE pairs) instead of the model's nominal one; the tuned constants "
        "carry over (--init's, or builtin:observer's) and no search runs unless --rounds says so",
    )
    p.add_argument(
        "--hypotheses",
        default=None,
        metavar="SPEC",
        help="observer: carry what is not known exactly as hypotheses mixed by likelihood "
        "(the self-calibrating observer), e.g. 'latency=0,1 slow_fraction=0.7,1,1.3 "
        "machine_temper=0.03': latency offsets in cycles, factors on f_screen, "
        "slow_fraction, slow_mean; line=LO:HI:STEP (or F1,F2,...) adds one ripple line the model "
        "lacks at each candidate frequency in Hz, modelled harmonics skipped (line_prior, "
        "line_scale, line_temper, line_bank tune it) (default: none, the fixed observer)",
    )
    p.add_argument(
        "--randomize",
        default=None,
        metavar="SPEC",
        help="observer, gru, tcn, observer-gru: train over a distribution of machines (domain "
        "randomisation), e.g. 'latency=2|3 slow_fraction=0.7:1.3 f_screen=0.7:1.5': FIELD=LO:HI "
        "multiplies the nominal value by U(LO, HI), FIELD=A|B picks a value; line=LO:HI gives half "
        "the machines a ripple line the model lacks, at U(LO, HI) Hz",
    )
    p.add_argument(
        "--machines",
        type=int,
        default=8,
        help="--randomize: machines drawn; the training spills are split among them (8)",
    )
    p.add_argument(
        "--base",
        default="builtin:observer",
        help="observer-gru: the observer model the GRU corrects (builtin:observer)",
    )
    p.add_argument(
        "--teacher",
        default=None,
        metavar="MODEL",
        help="gru/tcn/lru: distil from this observer, or observer with its residual GRU (observer-gru), "
        "(DAgger, --rounds rounds) instead of backpropagation through the loop",
    )
    p.add_argument(
        "--init",
        default=None,
        metavar="MODEL",
        help="gru/tcn/observer-gru: start from this model's weights (fine-tuning); with --teacher "
        "(gru/tcn/lru): distil starting from it (lr 3e-4 by default), and for gru it may be an lru "
        "model, whose modes the GRU starts as (--hidden twice its modes); observer: from its "
        "constants and, unless --hypotheses is given, its hypotheses",
    )
    p.add_argument(
        "--truncate",
        type=int,
        default=None,
        metavar="K",
        help="gru/tcn/observer-gru through the loop: backpropagate at most K cycles "
        "(truncated BPTT; default: all 430)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("-o", "--output", required=True, help="model file to write (model.pt)")
    p.add_argument("--force", action="store_true", help="overwrite the output file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def command_line(args: argparse.Namespace) -> str:
    """The canonical command that reproduces this training (recorded in the provenance)."""
    parts = ["spill-hls", "train", args.method]
    if args.method in ("gru", "tcn", "lru", "observer-gru"):
        parts += ["--hidden", str(args.hidden)]
    if args.method == "observer-gru":
        parts += ["--base", str(args.base)]
    if args.teacher is not None:
        parts += ["--teacher", str(args.teacher), "--rounds", str(_rounds(args))]
        if args.randomize is not None:
            parts += ["--randomize", args.randomize, "--machines", str(args.machines)]
    if args.init is not None:
        parts += ["--init", str(args.init)]
    parts += ["--train-spills", str(args.train_spills)]
    for flag, value in (
        ("--clip", args.clip),
        ("--error-clip", args.error_clip),
        ("--dilations", args.dilations),
        ("--lines", args.lines),
        ("--free", args.free),
        ("--slow-taus", args.slow_taus),
        ("--epochs", args.epochs),
        ("--steps", args.steps),
        ("--lr", args.lr),
        ("--action-noise", args.action_noise),
    ):
        if value is not None:
            parts += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    if args.feedback is not None:
        parts.append("--feedback" if args.feedback else "--no-feedback")
    if args.method in ("gru", "tcn", "observer-gru") and args.teacher is None:
        parts += ["--loss", args.loss, "--schedule", args.schedule]
        if args.truncate is not None:
            parts += ["--truncate", str(args.truncate)]
        if args.randomize is not None:
            parts += ["--randomize", args.randomize, "--machines", str(args.machines)]
    if args.method == "observer":
        parts += ["--rounds", str(_rounds(args)), "--val-spills", str(args.val_spills)]
        if args.machine is not None:
            parts += ["--machine", args.machine]
        if args.hypotheses is not None:
            parts += ["--hypotheses", args.hypotheses]
        if args.randomize is not None:
            parts += ["--randomize", args.randomize, "--machines", str(args.machines)]
    elif args.method != "pid-grid":
        if args.batch is not None:
            parts += ["--batch", str(args.batch)]
        parts += ["--seed", str(args.seed)]
    parts += ["-o", str(args.output)]
    return " ".join(shlex.quote(p) for p in parts)


def _rounds(args: argparse.Namespace) -> int:
    """--rounds, or the method's default: DAgger rounds for a student, search passes for the observer."""
    if args.rounds is not None:
        return int(args.rounds)
    if getattr(args, "machine", None) is not None:
        return 0  # a machine rebuilt between spills: the tuned constants carry over
    from spill_hls.training.distill import DistillConfig
    from spill_hls.training.observer_tune import ObserverTuneConfig

    return DistillConfig.rounds if args.teacher is not None else ObserverTuneConfig.rounds


def parse_error_clip(text: str | None) -> tuple[float, float] | None:
    """--error-clip LO,HI: two finite numbers with LO < HI."""
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise SpillHlsError(f"--error-clip must be LO,HI (two numbers), got {text[:40]!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise SpillHlsError(f"--error-clip must be finite with LO < HI, got {text[:40]!r}")
    return lo, hi


def parse_dilations(text: str | None) -> tuple[int, ...] | None:
    """--dilations D1,D2,...: integers (the TCN itself checks them, see _check)."""
    if text is None:
        return None
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise SpillHlsError(f"--dilations must be integers D1,D2,..., got {text[:40]!r}") from None


def lru_architecture(args: argparse.Namespace) -> dict | None:
    """--lines, --free, --slow-taus as LRUController keywords (None: none given, the defaults)."""
    if args.lines is None and args.free is None and args.slow_taus is None:
        return None
    if args.method != "lru" or args.init is not None:
        raise SpillHlsError("--lines, --free and --slow-taus are for lru trained from scratch (no --init)")
    kw: dict = {}
    for flag, name, text in (("--lines", "lines", args.lines), ("--slow-taus", "slow_taus", args.slow_taus)):
        if text is None:
            continue
        if text.strip().lower() == "none":
            kw[name] = ()
            continue
        try:
            kw[name] = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise SpillHlsError(f"{flag} must be numbers V1,V2,... or none, got {text[:40]!r}") from None
    if args.free is not None:
        kw["free"] = args.free
    from spill_hls.controllers import LRUController

    try:
        LRUController(width=args.hidden, **kw)
    except ValueError as exc:
        raise SpillHlsError(f"lru: {exc}") from None
    return kw


def _check_tcn(args: argparse.Namespace) -> None:
    """Build the TCN once before any training: --hidden (its channels) and --dilations."""
    from spill_hls.controllers import TCNController

    try:
        TCNController(channels=args.hidden, dilations=parse_dilations(args.dilations))
    except ValueError as exc:
        raise SpillHlsError(f"tcn with --hidden {args.hidden}: {exc}") from None


def _check(args: argparse.Namespace) -> None:
    if args.method == "lru" and args.teacher is None:
        raise SpillHlsError("lru is trained by distillation: pass --teacher OBSERVER")
    if args.dilations is not None and args.method != "tcn":
        raise SpillHlsError("--dilations is for tcn")
    if args.action_noise is not None:
        if args.teacher is None:
            raise SpillHlsError("--action-noise is for a distillation (--teacher)")
        if not 0 <= args.action_noise < math.inf:
            raise SpillHlsError(f"--action-noise must be finite and >= 0, got {args.action_noise:g}")
    if args.feedback is not None and (args.method != "tcn" or args.teacher is None or args.init is not None):
        raise SpillHlsError(
            "--feedback/--no-feedback is for tcn distilled from scratch (--teacher, no --init)"
        )
    lru_architecture(args)
    if args.method == "tcn":
        _check_tcn(args)
    if args.error_clip is not None:
        if args.method != "gru":
            raise SpillHlsError("--error-clip is for gru")
        parse_error_clip(args.error_clip)
    if args.hidden < 1 or args.hidden > 1024:
        raise SpillHlsError(f"--hidden must be in [1, 1024], got {args.hidden}")
    if not 1 <= args.train_spills <= 500_000:
        raise SpillHlsError(f"--train-spills must be in [1, 500000], got {args.train_spills}")
    if args.clip is not None and not 0 < args.clip <= 80:
        raise SpillHlsError(f"--clip must be in (0, 80] A, got {args.clip:g}")
    for name in ("epochs", "steps", "batch"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise SpillHlsError(f"--{name} must be >= 1, got {value}")
    if not 1 <= args.val_spills <= 100_000:
        raise SpillHlsError(f"--val-spills must be in [1, 100000], got {args.val_spills}")
    low = 0 if args.method == "observer" else 1  # observer: 0 keeps the start's constants
    high = MAX_SEARCH_ROUNDS if args.method == "observer" else MAX_ROUNDS
    if args.rounds is not None and not low <= args.rounds <= high:
        raise SpillHlsError(f"--rounds must be in [{low}, {high}], got {args.rounds}")
    if args.lr is not None and not 0 < args.lr <= MAX_LR:
        raise SpillHlsError(f"--lr must be in (0, {MAX_LR:g}], got {args.lr:g}")
    if args.truncate is not None:
        if args.truncate < 1:
            raise SpillHlsError(f"--truncate must be >= 1 cycles, got {args.truncate}")
        if args.method not in ("gru", "tcn", "observer-gru") or args.teacher is not None:
            raise SpillHlsError("--truncate is for gru, tcn or observer-gru trained through the loop")
    if not 0 <= args.seed < 2**63:  # torch.manual_seed takes a 64-bit integer
        raise SpillHlsError(f"--seed must be in [0, 2^63), got {str(args.seed)[:30]}")
    if args.method != "observer" and args.hypotheses is not None:
        raise SpillHlsError("--hypotheses is for train observer")
    if args.machine is not None:
        if args.method != "observer":
            raise SpillHlsError("--machine is for train observer")
        from spill_hls.controllers.observer import observer_machine
        from spill_hls.sim.plant import parse_plant

        # the tuned constants carry over with the ripple law they were tuned on (observer_machine)
        args.machine_config = observer_machine(parse_plant(args.machine))
    if args.randomize is not None and args.method in ("pid-grid", "pid-gd"):
        raise SpillHlsError("--randomize is for train observer, gru, tcn or observer-gru")
    if args.randomize is not None and args.method != "observer":
        parse_randomize(args.randomize, args.machines, args.train_spills)
    if args.method == "observer":
        parse_hypotheses(args.hypotheses)
        parse_randomize(args.randomize, args.machines, args.train_spills)
    from spill_hls.cli.train_options import refuse_unread

    refuse_unread(args)  # last: the checks above name their own options more precisely
    _check_models(args)
    check_output_file(args.output, args.force, (".pt",), parents=True)  # before the training, not after it


def _spec_items(spec: str, flag: str) -> list[tuple[str, str]]:
    items: list[tuple[str, str]] = []
    for token in spec.replace(";", " ").split():
        name, eq, value = token.partition("=")
        if not eq or not name or not value:
            raise SpillHlsError(f"{flag}: expected FIELD=VALUES, got {token[:40]!r}")
        if any(name == seen for seen, _ in items):  # the last one silently won (L16)
            raise SpillHlsError(f"{flag}: field {name[:40]!r} given twice; list its values once (A,B,...)")
        items.append((name, value))
    if not items:
        raise SpillHlsError(f"{flag}: empty specification")
    return items


def _number(text: str, flag: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SpillHlsError(f"{flag}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise SpillHlsError(f"{flag}: {text!r} is not finite")
    return value


def parse_hypotheses(spec: str | None):  # -> ObserverHypotheses
    """--hypotheses 'latency=0,1 slow_fraction=0.7,1,1.3 machine_temper=0.03'."""
    from spill_hls.controllers.observer import HarmonicObserver, ObserverHypotheses
    from spill_hls.sim import SpillConfig

    if spec is None:
        return ObserverHypotheses()
    scalars = {"machine_temper", "line_prior", "line_scale", "line_temper", "line_bank"}
    fields = {"latency", "f_screen", "slow_fraction", "slow_mean", "line", *scalars}
    kw: dict = {}
    for name, value in _spec_items(spec, "--hypotheses"):
        if name not in fields:
            raise SpillHlsError(f"--hypotheses: unknown field {name!r} (one of: {', '.join(sorted(fields))})")
        if name in scalars:
            kw[name] = _number(value, "--hypotheses")
            if name == "line_bank":
                if kw[name] != int(kw[name]):
                    raise SpillHlsError("--hypotheses: line_bank is a whole number of hypotheses")
                kw[name] = int(kw[name])
            continue
        if name == "line" and value.count(":") == 2:
            kw[name] = _line_grid(value)
            continue
        values = [_number(v, "--hypotheses") for v in value.split(",")]
        if name == "latency":
            if any(v != int(v) for v in values):
                raise SpillHlsError("--hypotheses: latency offsets are whole cycles")
            values = [int(v) for v in values]
        kw[name] = tuple(values)
    try:
        hypotheses = ObserverHypotheses(**kw)
        HarmonicObserver(SpillConfig(), hypotheses=hypotheses)  # every hypothesis a valid machine
    except ValueError as exc:
        raise SpillHlsError(f"--hypotheses: {exc}") from None
    return hypotheses


def _line_grid(value: str) -> tuple[float, ...]:
    """line=LO:HI:STEP: every STEP Hz from LO to HI, skipping the nominal model's harmonics."""
    from spill_hls.controllers.observer import line_grid
    from spill_hls.sim import SpillConfig

    lo, hi, step = (_number(v, "--hypotheses") for v in value.split(":"))
    if not (0 < lo <= hi and step > 0 and (hi - lo) / step <= 1000):
        raise SpillHlsError(f"--hypotheses: line=LO:HI:STEP needs 0 < LO <= HI and STEP > 0, got {value!r}")
    return line_grid(SpillConfig(), lo, hi, step)


def parse_randomize(spec: str | None, machines: int, train_spills: int):  # -> Randomization
    """--randomize 'latency=2|3 slow_fraction=0.7:1.3'."""
    from spill_hls.sim import SpillConfig
    from spill_hls.training.observer_tune import Randomization

    if spec is None:
        return Randomization()
    factors, choices = [], []
    line = None
    for name, value in _spec_items(spec, "--randomize"):
        if name == "line":  # line=LO:HI Hz, an unmodelled ripple line on half the machines
            lo, sep, hi = value.partition(":")
            if not sep:
                raise SpillHlsError("--randomize: line takes a frequency range LO:HI in Hz")
            line = (_number(lo, "--randomize"), _number(hi, "--randomize"))
        elif ":" in value:
            lo, _, hi = value.partition(":")
            factors.append((name, (_number(lo, "--randomize"), _number(hi, "--randomize"))))
        else:
            choices.append((name, tuple(_number(v, "--randomize") for v in value.split("|"))))
    if not 1 <= machines <= 256:
        raise SpillHlsError(f"--machines must be in [1, 256], got {machines}")
    if machines > train_spills:
        raise SpillHlsError(f"--machines {machines} is more than --train-spills {train_spills}")
    try:
        randomization = Randomization(
            factors=tuple(factors), choices=tuple(choices), configs=machines, line=line
        )
        randomization.check(SpillConfig())  # every machine it can draw (L1: latency=0 at training time)
    except ValueError as exc:
        raise SpillHlsError(f"--randomize: {exc}") from None
    return randomization


def _check_models(args: argparse.Namespace) -> None:
    """The models a training starts from (--base, --teacher, --init): readable and of the right kind."""
    from spill_hls.artifact import read_artifact

    if args.method == "observer-gru" and read_artifact(args.base)["kind"] != "observer":
        raise SpillHlsError(f"--base must be an observer model, {args.base} is not")
    if args.teacher is not None:
        if args.method not in ("gru", "tcn", "lru"):
            raise SpillHlsError("--teacher is for gru, tcn or lru (distillation from an observer)")
        if read_artifact(args.teacher)["kind"] not in ("observer", "observer-gru"):
            raise SpillHlsError(f"--teacher must be an observer or observer-gru model, {args.teacher} is not")
    if args.init is not None and args.teacher is not None:
        _check_distill_start(args)
    elif args.init is not None:
        if args.method not in ("gru", "tcn", "observer-gru", "observer"):
            raise SpillHlsError("--init is for observer, gru, tcn, observer-gru, or lru with --teacher")
        init = read_artifact(args.init)
        if init["kind"] != args.method:
            raise SpillHlsError(f"--init must be a {args.method} model, {args.init} is not")
        if args.method == "observer":
            from spill_hls.sim import SpillConfig

            theirs, nominal = SpillConfig(**init["hyperparameters"]["config"]), SpillConfig()
            differ = [f for f in SpillConfig.field_names() if getattr(theirs, f) != getattr(nominal, f)]
            if differ:
                raise SpillHlsError(
                    f"--init {args.init} was built for another SpillConfig ({', '.join(differ)} differ); "
                    "train observer tunes for the nominal one"
                )
            return
        size = init["hyperparameters"].get("channels" if args.method == "tcn" else "hidden")
        if size != args.hidden:
            raise SpillHlsError(f"--init {args.init} has size {size}, not --hidden {args.hidden}")


def _check_distill_start(args: argparse.Namespace) -> None:
    """--init with --teacher: an earlier student of the same kind and size, or (gru) an LRU whose
    modes the GRU starts as (2 units per mode)."""
    from spill_hls.artifact import load_model_with_payload
    from spill_hls.controllers import LRUController
    from spill_hls.training.distill import student_size

    given = [f for f, v in (("--clip", args.clip), ("--error-clip", args.error_clip)) if v is not None]
    if args.dilations is not None:
        given.append("--dilations")
    if given:  # the start's architecture and limits are its own
        raise SpillHlsError(f"{', '.join(given)}: a distillation from --init keeps its start's")
    start = load_model_with_payload(args.init)[0]
    if args.method == "gru" and isinstance(start, LRUController):
        if args.hidden != 2 * start.modes:
            raise SpillHlsError(
                f"--init {args.init} has {start.modes} modes: the GRU that starts as it has "
                f"--hidden {2 * start.modes}, not {args.hidden}"
            )
        return
    if start.kind != args.method:
        also = " or an lru model" if args.method == "gru" else ""
        raise SpillHlsError(f"--init with --teacher must be a {args.method} model{also}, {args.init} is not")
    if student_size(start) != args.hidden:
        raise SpillHlsError(f"--init {args.init} has size {student_size(start)}, not --hidden {args.hidden}")


def distill_start(args: argparse.Namespace) -> TorchController | None:
    """The student a distillation starts from: --init's (a GRU built from it if it is an LRU), or
    a fresh LRU of the --lines/--free/--slow-taus architecture; None: a fresh default student."""
    from spill_hls.artifact import load_model
    from spill_hls.controllers import LRUController

    modes = lru_architecture(args)
    if modes is not None:  # a fresh LRU of the asked architecture
        return LRUController(width=args.hidden, clip=args.clip, **modes)
    if args.init is None:
        return None
    start = load_model(args.init)
    if args.method == "gru" and isinstance(start, LRUController):
        from spill_hls.training.lru_to_gru import gru_from_lru

        gru, fit = gru_from_lru(start)
        print(
            f"GRU-{gru.hidden} from the LRU's {start.modes} modes: head residual "
            f"{fit['head_rms_residual']:.3f} A rms of {fit['action_rms']:.3f} A"
        )
        return gru
    return start


def run(args: argparse.Namespace) -> int:
    _check(args)
    from spill_hls.artifact import save_model
    from spill_hls.training.common import resolve_device

    device = resolve_device(args.device)
    progress = not args.quiet
    if args.method == "pid-grid":
        from spill_hls.training.grid import train_pid_grid

        result = train_pid_grid(args.train_spills, clip=args.clip, device=device)
    elif args.method == "pid-gd":
        from spill_hls.training.pid_gd import PIDGDConfig, train_pid_gd

        pcfg = PIDGDConfig(
            train_spills=args.train_spills,
            clip=args.clip,
            batch=args.batch or PIDGDConfig.batch,
            seed=args.seed,
            steps=args.steps or PIDGDConfig.steps,
            lr=args.lr or PIDGDConfig.lr,
        )
        result = train_pid_gd(pcfg, device=device, progress=progress)
    elif args.teacher is not None:
        from spill_hls.training.distill import START_LR, DistillConfig, distill

        student_start = distill_start(args)
        dcfg = DistillConfig(
            kind=args.method,
            hidden=args.hidden,
            train_spills=args.train_spills,
            rounds=_rounds(args),
            epochs=args.epochs or DistillConfig.epochs,
            batch=args.batch or DistillConfig.batch,
            lr=args.lr or (DistillConfig.lr if args.init is None else START_LR),
            teacher=args.teacher,
            clip=args.clip,
            error_clip=parse_error_clip(args.error_clip),
            dilations=parse_dilations(args.dilations),
            feedback=DistillConfig.feedback if args.feedback is None else args.feedback,
            action_noise=DistillConfig.action_noise if args.action_noise is None else args.action_noise,
            randomize=parse_randomize(args.randomize, args.machines, args.train_spills),
            seed=args.seed,
        )
        result = distill(dcfg, device=device, progress=progress, start=student_start)
    elif args.method == "observer":
        from spill_hls.training.observer_tune import ObserverTuneConfig, train_observer

        start: dict = {}
        machine = getattr(args, "machine_config", None)
        if args.init is not None or machine is not None:
            # its constants (E_0 prior included) and, by default, hypotheses
            from spill_hls.artifact import load_model_with_payload

            init = load_model_with_payload(args.init or "builtin:observer")[0]
            start = {"start": init.params, "e0_from_spills": False, "hypotheses": init.hypotheses}
        if args.hypotheses is not None or (args.init is None and machine is None):
            start["hypotheses"] = parse_hypotheses(args.hypotheses)
        tune = ObserverTuneConfig(
            train_spills=args.train_spills,
            rounds=_rounds(args),
            val_spills=args.val_spills,
            clip=args.clip,
            randomize=parse_randomize(args.randomize, args.machines, args.train_spills),
            **start,
        )
        result = train_observer(tune, machine, device=device, progress=progress)
    else:
        from spill_hls.training.supervised import SLConfig, train_supervised

        cfg = SLConfig(
            kind=args.method,
            hidden=args.hidden,
            train_spills=args.train_spills,
            clip=args.clip,
            error_clip=parse_error_clip(args.error_clip),
            dilations=parse_dilations(args.dilations),
            epochs=args.epochs,
            steps=args.steps or SLConfig.steps,
            batch=args.batch or SLConfig.batch,
            lr=args.lr or SLConfig.lr,
            seed=args.seed,
            loss=args.loss,
            schedule=args.schedule,
            base=args.base if args.method == "observer-gru" else None,
            init=args.init,
            truncate=args.truncate,
            randomize=parse_randomize(args.randomize, args.machines, args.train_spills),
        )
        result = train_supervised(cfg, device=device, progress=progress)
    prov = dict(result.provenance, command=command_line(args))
    # a file another run wrote to -o meanwhile is kept, and this run's model saved beside it (L13)
    path = save_model(args.output, result.controller, prov, force=args.force, beside=True)
    if path != Path(args.output):
        print(f"warning: {args.output} was written by another run meanwhile; kept it", file=sys.stderr)
    print(result.controller.summary())
    print(
        f"validation SDF {prov['validation_sdf']:.4f} on {prov.get('validation_spills', 64)} "
        f"spills; trained on {args.train_spills} spills in {result.wall_s:.1f} s"
    )
    print(f"wrote {path}")
    return 0
