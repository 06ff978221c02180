"""`alex`: one command for the whole system. Each subcommand imports what it needs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _compose_path(args: argparse.Namespace) -> Path:
    from services.launcher.compose import compose_file

    return Path(args.file) if args.file else compose_file()


def cmd_up(args: argparse.Namespace) -> int:
    from alex_platform.lifecycle import stop_event
    from services.launcher.compose import default_set
    from services.launcher.processes import Launcher

    launcher = Launcher(_compose_path(args), detach=args.detach)
    default_set(launcher.services, tuple(args.profile))  # an unknown profile: refused now
    stop = stop_event()
    try:
        started = launcher.up(
            args.services or None,
            with_deps=not args.no_deps,
            profiles=tuple(args.profile),
            stop=stop,
        )
        if stop.is_set():
            return 130  # Ctrl-C during start-up: what started is stopped below
        if not started:
            print("nothing to start: already running:", ", ".join(launcher.running()))
            return 0
        if args.detach:
            return 0
        launcher.wait(stop)
    finally:
        if not args.detach or stop.is_set():
            launcher.stop()  # (with -d only an interrupted start-up is undone)
    return 0


def cmd_down(args: argparse.Namespace) -> int:
    from services.launcher.compose import ComposeError
    from services.launcher.processes import Launcher

    launcher = Launcher(_compose_path(args))
    unknown = [n for n in args.services if n not in launcher.services]
    if unknown:
        known = ", ".join(sorted(launcher.services))
        raise ComposeError(f"no service {unknown[0]!r}; known: {known}")
    launcher.stop(args.services or list(launcher.services))
    return 0


def cmd_pair(args: argparse.Namespace) -> int:
    from services.launcher.pairing import cmd_pair as pair

    return pair(_compose_path(args).resolve().parent, args.device, args.keys, args.password)


def cmd_health(args: argparse.Namespace) -> int:
    from alex_platform.health import check

    ok, detail = check(args.what, args.name)
    print(detail)
    return 0 if ok else 1


def cmd_watch(args: argparse.Namespace) -> int:
    from services.watch import watch

    return watch(duration_s=args.duration)


def cmd_demo(args: argparse.Namespace) -> int:
    from services.watch import demo

    return demo(_compose_path(args), duration_s=args.duration)


def cmd_world_snapshot(args: argparse.Namespace) -> int:
    from services.world.snapshot import snapshot

    trajectory = None
    if args.trajectory:
        from services.tutor.reference_run import run_reference

        trajectory = run_reference(args.seed, trajectory=True)["trajectory"]
    pose = args.pose
    for name, value in snapshot(
        args.seed, Path(args.out), pose, trajectory, args.obstacles
    ).items():
        print(f"{name:<7} {value}")
    return 0


def cmd_tutor_run(args: argparse.Namespace) -> int:
    import json

    from services.tutor.reference_run import run_reference

    result = run_reference(args.seed, max_time_s=args.max_time, door_motor=not args.no_door_motor)
    if args.json:
        print(json.dumps(result))
    else:
        for name, value in result.items():
            print(f"{name:<12} {value}")
    return 0 if result["complete"] or args.no_door_motor else 1


def cmd_teleop(args: argparse.Namespace) -> int:
    from alex_platform.settings import BusSettings
    from alex_platform.zenoh_bus import ZenohBus
    from services.tutor.teleop import run

    settings = BusSettings()
    with ZenohBus(settings) as bus:
        return run(bus, settings.prefix)


def cmd_dashboard(args: argparse.Namespace) -> int:
    from services.dashboard.__main__ import main

    main(args.host, args.port)
    return 0


def cmd_experiment_paper(args: argparse.Namespace) -> int:
    from services.runner.cli import run_paper_command

    return run_paper_command(args)


def build_parser() -> argparse.ArgumentParser:
    from alex_platform import arguments as types

    parser = types.OneLineParser(prog="alex", description="ALEX ambient robotics")
    parser.add_argument(
        "-f",
        "--file",
        help="compose file (default: $ALEX_COMPOSE_FILE, ./compose.yaml, or the repo's)",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    up = sub.add_parser("up", help="start services from compose.yaml as local processes")
    up.add_argument("services", nargs="*", help="services to start (default: the default set)")
    up.add_argument("--profile", action="append", default=[], help="also start this profile")
    up.add_argument("--no-deps", action="store_true", help="do not start dependencies")
    up.add_argument("-d", "--detach", action="store_true", help="start and return")
    up.set_defaults(func=cmd_up)

    down = sub.add_parser("down", help="stop services started by `alex up`")
    down.add_argument("services", nargs="*")
    down.set_defaults(func=cmd_down)

    from services import inspect_tools

    sub.add_parser(
        "ps", help="services started by `alex up`, dead ones too: pid, health"
    ).set_defaults(func=inspect_tools.cmd_ps)
    inspect_tools.add_parsers(sub)  # echo, hz, list, describe, logs, restart, forget

    pair = sub.add_parser("pair", help="give a device not in compose.yaml a login of its own")
    pair.add_argument("device", help="its id, as `python -m devices <id>` names it")
    pair.add_argument(
        "--keys", nargs="+", default=[], help="more key expressions it may write (below alex/)"
    )
    pair.add_argument("--password", action="store_true", help="print its password too")
    pair.set_defaults(func=cmd_pair)

    from services.recorder import commands as recorder_commands

    recorder_commands.add_parsers(sub)  # record, replay, relearn
    from services.runner import compare_command

    compare_command.add_parser(sub)  # compare: offline and closed-loop

    health = sub.add_parser("health", help="exit 0 when a service is alive on the bus")
    health.add_argument(
        "what", choices=["router", "device", "learner", "world", "tutor", "dashboard"]
    )
    health.add_argument("name", nargs="?", default=None)
    health.set_defaults(func=cmd_health)

    watch = sub.add_parser("watch", help="print devices as they appear and leave")
    watch.add_argument(
        "--duration", type=types.seconds, default=None, help="seconds (default: forever)"
    )
    watch.set_defaults(func=cmd_watch)

    world = sub.add_parser("world", help="the simulated world").add_subparsers(
        dest="world_command", required=True
    )
    snap = world.add_parser("snapshot", help="top-down PNG of an arena and the camera view")
    from services.world.layout import DEFAULT_OBSTACLES, OBSTACLE_COLOURS

    snap.add_argument("--seed", type=types.seed, default=0)
    snap.add_argument("--out", default="results/snapshot")
    snap.add_argument("--pose", type=types.pose, help="put the rover at x,y,yaw (m, m, rad) first")
    snap.add_argument("--trajectory", action="store_true", help="draw the tutor's path")
    snap.add_argument(
        "--obstacles",
        choices=tuple(OBSTACLE_COLOURS),
        default=DEFAULT_OBSTACLES,
        help=f"the obstacles' colour, on the map and in the camera view "
        f"(default {DEFAULT_OBSTACLES})",
    )
    snap.set_defaults(func=cmd_world_snapshot)

    tutor = sub.add_parser("tutor", help="the virtual tutor").add_subparsers(
        dest="tutor_command", required=True
    )
    tutor_run = tutor.add_parser("run", help="run the tutor in the world alone (no bus)")
    tutor_run.add_argument("--seed", type=types.seed, default=0)
    tutor_run.add_argument("--max-time", type=types.seconds, default=60.0, help="simulated seconds")
    tutor_run.add_argument("--no-door-motor", action="store_true")
    tutor_run.add_argument("--json", action="store_true")
    tutor_run.set_defaults(func=cmd_tutor_run)

    sub.add_parser("teleop", help="drive the rover by hand with the arrow keys").set_defaults(
        func=cmd_teleop
    )

    dashboard = sub.add_parser(
        "dashboard", help="the web page: watch the live system and teach it by hand"
    )
    dashboard.add_argument(
        "--host",
        default=None,
        help="address to listen on (default $ALEX_DASHBOARD_HOST or 127.0.0.1)",
    )
    dashboard.add_argument(
        "--port",
        type=types.port,
        default=None,
        help="port (default $ALEX_DASHBOARD_PORT or 8088)",
    )
    dashboard.set_defaults(func=cmd_dashboard)

    experiment = sub.add_parser("experiment", help="the paper's experiments").add_subparsers(
        dest="experiment_command", required=True
    )
    paper = experiment.add_parser("paper", help="stages 1a, 1b, 2, 3 with hot-plugged devices")
    from services.runner.cli import parse_beam, parse_counts, parse_rate, parse_rates
    from services.runner.schedule import DEFAULT_LEARNER, LEARNERS, PaperConfig

    defaults = PaperConfig()
    paper.add_argument(
        "--demos", type=types.count, default=defaults.demos, help="demonstrations per stage"
    )
    paper.add_argument(
        "--corrections",
        type=parse_counts,
        default=defaults.corrections,
        help="runs with corrective takeover: N for every stage, or "
        "N1a,N1b,N2,N3 (default " + ",".join(map(str, defaults.corrections_per_stage)) + ")",
    )
    paper.add_argument(
        "--nudges",
        type=parse_rate,
        default=defaults.nudges,
        metavar="RATE",
        help="in the demonstrations, the chance per tick that the world "
        "drives the wheels with a random key for 4-12 ticks while the tutor "
        f"teaches on (default {defaults.nudges:g}, about 30 %% of the ticks "
        "nudged; 0 for none; README)",
    )
    paper.add_argument(
        "--correction-nudges",
        type=parse_rates,
        default=defaults.correction_nudges,
        metavar="RATES",
        help="nudges in the corrected runs too (the learners drive, the "
        "tutor takes over when they go wrong): one rate for every stage, or "
        "R1a,R1b,R2,R3 (default "
        + ",".join(f"{r:g}" for r in defaults.correction_nudges)
        + "; README)",
    )
    paper.add_argument(
        "--trial-seeds",
        type=types.seeds,
        default=defaults.trial_seeds,
        help="hold-out seeds, e.g. 1000-1009 or 1000,1003",
    )
    paper.add_argument(
        "--learner",
        choices=tuple(LEARNERS),
        default=DEFAULT_LEARNER,
        help="the learners' config (alex_agent.presets): separating (default), "
        "consistent, memory, or the specification's (spec); README",
    )
    paper.add_argument(
        "--beam",
        type=parse_beam,
        default=defaults.beam,
        metavar="DEG:RAYS",
        help="the distance sensor as the nearest hit of RAYS rays over +-DEG "
        "(default 0:1, one thin ray; README, stage 1b)",
    )
    paper.add_argument(
        "--obstacles",
        choices=tuple(OBSTACLE_COLOURS),
        default=defaults.obstacles,
        help="the obstacles' colour: yellow, which the camera reports as "
        f"camera/yellow_x, yellow_y, or grey, which it does not see (default "
        f"{defaults.obstacles}; README, what limits it)",
    )
    paper.add_argument("--out", default="results/paper")
    paper.add_argument(
        "--record",
        default=None,
        metavar="DIR",
        help="record each stage to DIR/stage-<name>.mcap (alex record; docs/recording.md)",
    )
    paper.add_argument("--port", type=types.port, default=None, help="router port (default: free)")
    paper.set_defaults(func=cmd_experiment_paper)

    demo = sub.add_parser("demo", help="start the system, hot-plug the camera, show devices")
    demo.add_argument("--duration", type=types.seconds, default=20.0)
    demo.set_defaults(func=cmd_demo)
    return parser


def _stop_like_ctrl_c(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> None:
    import signal

    from alex_platform.arguments import refuse
    from alex_platform.bus import BusUnreachable
    from alex_platform.lifecycle import sigterm_self_when_orphaned
    from services.launcher.compose import ComposeError

    args = build_parser().parse_args(argv)
    # the tools log in as the user (an experiment runs a system of its own)
    if args.command not in ("up", "down", "pair", "experiment"):
        from services.launcher.pairing import local_login
        from services.router.logins import REPLAY, USER

        # a replay publishes as the services it recorded: the replay login may, user not
        user = REPLAY if args.command == "replay" else USER
        local_login(_compose_path(args).resolve().parent, user=user)
    # SIGTERM and SIGHUP end a command the way Ctrl-C does, so whatever it started is
    # stopped on the way out (a command that waits on stop_event() takes them over)
    for number in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, _stop_like_ctrl_c)
    sigterm_self_when_orphaned()  # started by a supervisor that is gone: stop as on SIGTERM
    try:
        sys.exit(args.func(args))
    except BusUnreachable as err:  # no router, or a login it refused: one line, no traceback
        refuse("alex", str(err))
    except ComposeError as err:  # an unknown service, or a compose file it cannot read
        refuse(f"alex {args.command}", str(err))


if __name__ == "__main__":
    main()
