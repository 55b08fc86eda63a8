"""Command line: serve, evaluate, calibrate, report."""

from __future__ import annotations

import argparse
import json
import sys

from .damage import DAMAGE_HELP, DamageError, parse_damages
from .gait import GaitError, load


def _legs(text: str) -> int:
    if text not in ("6", "8"):
        raise argparse.ArgumentTypeError(f"--legs {text}: the robots have 6 or 8 legs")
    return int(text)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: must be at least 1")
    return value


def _add_robot(parser: argparse.ArgumentParser, legs_default: int | None = 6) -> None:
    parser.add_argument("--legs", type=_legs, default=legs_default, help="6 (default) or 8")
    parser.add_argument(
        "--damage",
        action="append",
        default=[],
        metavar="SPEC",
        help="leg damage, repeatable (see `--help` of the main command)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m gaitd_physics",
        description="A MuJoCo Stiquito II (6 legs) and arachnid (8 legs) for gaitd.",
        epilog=DAMAGE_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="the robot on the wire, in real time")
    where = serve.add_mutually_exclusive_group(required=True)
    where.add_argument("--serial", metavar="PATH", help="open an existing serial device or pty")
    where.add_argument(
        "--pty",
        metavar="LINK",
        help="create a pty pair; LINK becomes a symlink to the slave (give it to gaitd)",
    )
    serve.add_argument("--framing", choices=["framed", "raw"], default="framed")
    serve.add_argument("--baud", type=_positive_int, default=9600, help="for --serial devices")
    serve.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    serve.add_argument("--telemetry", metavar="FILE", help="JSON lines here instead of stdout")
    _add_robot(serve)

    evaluate = sub.add_parser("evaluate", help="gait files on the robot, from rest")
    evaluate.add_argument("gaits", nargs="+", metavar="GAIT")
    evaluate.add_argument("--moves", type=_positive_int, default=100)
    evaluate.add_argument("--json", action="store_true", help="one JSON object per line")
    evaluate.add_argument(
        "--tenths",
        action="store_true",
        help="also each move's tenths: the body's yaw and each foot's share of the load",
    )
    _add_robot(evaluate, legs_default=None)

    calibrate = sub.add_parser("calibrate", help="measure each leg; write a capability file")
    calibrate.add_argument("--out", required=True, metavar="FILE")
    _add_robot(calibrate)

    report = sub.add_parser("report", help="write docs/reality.md and docs/reality/*.svg")
    report.add_argument("--repo", default=".", help="repository root (binaries in target/release)")
    report.add_argument("--random", type=_positive_int, default=200, help="random gaits per plan")
    report.add_argument("--winners", type=_positive_int, default=30, help="CGA winners per plan")
    report.add_argument("--jobs", type=_positive_int, default=2)
    report.add_argument(
        "--render-only", action="store_true", help="re-render the saved measurements"
    )
    report.add_argument(
        "--part",
        choices=["all", "ranking", "loops"],
        default="all",
        help="sections 1-3, or section 4, alone (run both, in parallel if you like)",
    )
    report.add_argument(
        "--loops", type=_positive_int, default=None, help="only the first N damages of section 4"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "evaluate":
            return _evaluate(args)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "serve":
            return _serve(args)
        if args.command == "report":
            from .report import write_report

            write_report(
                args.repo,
                random_gaits=args.random,
                winners=args.winners,
                jobs=args.jobs,
                loops=args.loops,
                render_only="saved" if args.render_only else None,
                part=args.part,
            )
            return 0
    except (GaitError, DamageError, OSError, ValueError) as error:
        print(f"gaitd_physics {args.command}: {error}", file=sys.stderr)
        return 2
    return 2


def _evaluate(args: argparse.Namespace) -> int:
    from .evaluate import Evaluator

    gaits = [load(path) for path in args.gaits]
    legs = args.legs if args.legs is not None else gaits[0].legs
    for path, gait in zip(args.gaits, gaits, strict=True):
        if gait.legs != legs:
            raise GaitError(f"{path}: gait is for {gait.legs} legs, the robot has {legs}")
    evaluator = Evaluator(legs, parse_damages(args.damage, legs))
    for path, gait in zip(args.gaits, gaits, strict=True):
        if args.tenths:
            outcome, moves = evaluator.run_in_tenths(gait, args.moves)
        else:
            outcome, moves = evaluator.run(gait, args.moves), []
        record: dict[str, object] = {"gait": path, **outcome.to_dict()}
        if args.tenths:
            record["tenths"] = [[tenth.to_dict() for tenth in move] for move in moves]
        if args.json:
            print(json.dumps(record), flush=True)
        else:
            for index, move in enumerate(moves):
                yaws = " ".join(f"{tenth.yaw_deg:+.3f}" for tenth in move)
                turned = sum(tenth.yaw_deg for tenth in move)
                print(f"{path} move {index}: yaw per tenth {yaws} (deg), move {turned:+.3f}")
            print(
                f"{path}: {outcome.distance_m * 1000:.1f} mm forward "
                f"({outcome.body_lengths:.2f} body lengths) in {outcome.seconds:g} s, "
                f"lateral {outcome.lateral_m * 1000:.1f} mm, heading {outcome.heading_deg:.1f} deg"
                f"{', FELL' if outcome.fell else ''}",
                flush=True,
            )
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from .calibrate import calibrate, capability_toml

    measured = calibrate(args.legs, parse_damages(args.damage, args.legs))
    with open(args.out, "w", encoding="utf-8") as f:
        f.write(capability_toml(args.legs, measured))
    summary = {
        "legs": args.legs,
        "out": args.out,
        "flagged": [leg for leg, caps in enumerate(measured) if caps.flagged()],
        "measured": [caps.as_dict() for caps in measured],
    }
    print(json.dumps(summary))
    return 0


def _serve(args: argparse.Namespace) -> int:
    from .serve import serve

    damages = parse_damages(args.damage, args.legs)
    out = open(args.telemetry, "w", encoding="utf-8") if args.telemetry else sys.stdout
    try:
        serve(
            legs=args.legs,
            damages=damages,
            framing=args.framing,
            serial=args.serial,
            pty_link=args.pty,
            create_pty=args.pty is not None,
            baud=args.baud,
            duration=args.duration,
            telemetry=out,
        )
    finally:
        if out is not sys.stdout:
            out.close()
    return 0
