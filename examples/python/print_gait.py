#!/usr/bin/env python3
"""Prints the gait a running gaitd publishes, in the paper's Figure 4 text.

Uses only the official iceoryx2 Python package (the same version as the daemon's crate) and the
GaitSample layout documented in docs/ipc.md. Run it as the daemon's user: iceoryx2 resources are
owner-only. The Figure 4 text goes to stdout; a line about the gait's provenance to stderr.
With --status it prints the daemon's status instead (StatusSample.v3): the certified optimum of
the current model, the active gait's fitness and the gap between them, one `key value` per line.

Exit codes: 0 printed, 2 daemon not running, 3 no gait within the timeout, 4 permission denied,
1 anything else.
"""

import argparse
import ctypes
import os
import pwd
import re
import sys
import time

import iceoryx2 as iox2

MAX_SECTION_LEN = 4096
MAX_GENES = 4096
CHROMOSOME_KINDS = {0: "fixed", 1: "variable"}
SOURCES = {0: "cga", 1: "solver"}
OPTIMUM_STATES = {0: "off", 1: "solving", 2: "exact", 3: "bound"}
DRIVER_NAME_CAPACITY = 64

EXIT_NOT_RUNNING = 2
EXIT_TIMEOUT = 3
EXIT_PERMISSION = 4


class Gene(ctypes.Structure):
    """One chromosome gene: an activation word held for `repetitions` moves."""

    _fields_ = [
        ("activation", ctypes.c_uint16),
        ("repetitions", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8),
    ]


class GaitSample(ctypes.Structure):
    """Mirror of gaitd's `#[repr(C)]` GaitSample (49 216 bytes, alignment 8)."""

    _fields_ = [
        ("model_version", ctypes.c_uint64),
        ("generation", ctypes.c_uint64),
        ("fitness", ctypes.c_double),
        ("published_unix_ns", ctypes.c_uint64),
        ("legs", ctypes.c_uint8),
        ("chromosome_kind", ctypes.c_uint8),
        ("source", ctypes.c_uint8),
        ("reserved0", ctypes.c_uint8),
        ("start_len", ctypes.c_uint32),
        ("iterative_len", ctypes.c_uint32),
        ("coordinators", ctypes.c_uint32),
        ("inhibitors", ctypes.c_uint32),
        ("start_gene_count", ctypes.c_uint32),
        ("iterative_gene_count", ctypes.c_uint32),
        ("reserved1", ctypes.c_uint32),
        ("start", ctypes.c_uint16 * MAX_SECTION_LEN),
        ("iterative", ctypes.c_uint16 * MAX_SECTION_LEN),
        ("start_genes", Gene * MAX_GENES),
        ("iterative_genes", Gene * MAX_GENES),
    ]

    @staticmethod
    def type_name() -> str:
        """The name the Rust side gives the type; iceoryx2 refuses the service without it."""
        return "gaitd.GaitSample.v1"


assert ctypes.sizeof(GaitSample) == 49216, ctypes.sizeof(GaitSample)
assert ctypes.alignment(GaitSample) == 8
assert GaitSample.start.offset == 64 and GaitSample.iterative_genes.offset == 32832


class StatusSample(ctypes.Structure):
    """Mirror of gaitd's `#[repr(C)]` StatusSample.v3 (264 bytes, alignment 8)."""

    _fields_ = [
        ("generation", ctypes.c_uint64),
        ("generations_per_second", ctypes.c_double),
        ("best_fitness", ctypes.c_double),
        ("mean_fitness", ctypes.c_double),
        ("model_version", ctypes.c_uint64),
        ("active_gait_generation", ctypes.c_uint64),
        ("active_gait_fitness", ctypes.c_double),
        ("active_gait_model_version", ctypes.c_uint64),
        ("uptime_ms", ctypes.c_uint64),
        ("ticks_sent", ctypes.c_uint64),
        ("late_ticks", ctypes.c_uint64),
        ("missed_ticks", ctypes.c_uint64),
        ("write_errors", ctypes.c_uint64),
        ("guard_trips", ctypes.c_uint64),
        ("gait_switches", ctypes.c_uint64),
        ("lateness_p50_us", ctypes.c_uint32),
        ("lateness_p99_us", ctypes.c_uint32),
        ("lateness_max_us", ctypes.c_uint32),
        ("driver_state", ctypes.c_uint8),
        ("driver_name_len", ctypes.c_uint8),
        ("storage_state", ctypes.c_uint8),
        ("reserved0", ctypes.c_uint8),
        ("driver_name", ctypes.c_uint8 * DRIVER_NAME_CAPACITY),
        ("storage_failures", ctypes.c_uint64),
        ("last_checkpoint_unix_ns", ctypes.c_uint64),
        ("optimum_fitness", ctypes.c_double),
        ("long_run_optimum_fitness", ctypes.c_double),
        ("optimum_gap", ctypes.c_double),
        ("optimum_model_version", ctypes.c_uint64),
        ("solve_ms", ctypes.c_uint64),
        ("optimum_state", ctypes.c_uint8),
        ("certified_optimal", ctypes.c_uint8),
        ("learner_idle", ctypes.c_uint8),
        ("active_gait_source", ctypes.c_uint8),
        ("reserved1", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "gaitd.StatusSample.v3"


assert ctypes.sizeof(StatusSample) == 264, ctypes.sizeof(StatusSample)
assert ctypes.alignment(StatusSample) == 8
assert StatusSample.optimum_fitness.offset == 216 and StatusSample.optimum_state.offset == 256


def status_lines(status: StatusSample) -> str:
    """The optimum and gap of a status sample, `key value` per line, validated as docs/ipc.md says."""
    if status.optimum_state not in OPTIMUM_STATES:
        raise ValueError(f"optimum_state is {status.optimum_state}, expected 0 to 3")
    for flag in ("certified_optimal", "learner_idle"):
        if getattr(status, flag) not in (0, 1):
            raise ValueError(f"{flag} is {getattr(status, flag)}, expected 0 or 1")
    if status.active_gait_source not in SOURCES:
        raise ValueError(f"active_gait_source is {status.active_gait_source}, expected 0 or 1")
    rows = [
        ("model_version", status.model_version),
        ("active_gait_fitness", status.active_gait_fitness),
        ("active_gait_source", SOURCES[status.active_gait_source]),
        ("optimum_state", OPTIMUM_STATES[status.optimum_state]),
        ("optimum_model_version", status.optimum_model_version),
        ("optimum_fitness", status.optimum_fitness),
        ("long_run_optimum_fitness", status.long_run_optimum_fitness),
        ("optimum_gap", status.optimum_gap),
        ("certified_optimal", bool(status.certified_optimal)),
        ("learner_idle", bool(status.learner_idle)),
        ("solve_ms", status.solve_ms),
    ]
    return "".join(f"{key} {value}\n" for key, value in rows)


def figure4_line(word: int, legs: int) -> str:
    """Character i is bit i: leg 0's lift bit first, then its pull-back bit, then leg 1's..."""
    return " ".join("1" if word >> bit & 1 else "0" for bit in range(2 * legs))


def figure4_text(sample: GaitSample) -> str:
    if sample.legs not in (6, 8):
        raise ValueError(f"legs is {sample.legs}, expected 6 or 8")
    if (
        not 0 <= sample.start_len <= MAX_SECTION_LEN
        or not 1 <= sample.iterative_len <= MAX_SECTION_LEN
    ):
        raise ValueError(f"section lengths {sample.start_len}, {sample.iterative_len} out of range")
    lines = [figure4_line(sample.start[i], sample.legs) for i in range(sample.start_len)]
    lines.append("-1")
    lines += [figure4_line(sample.iterative[i], sample.legs) for i in range(sample.iterative_len)]
    return "\n".join(lines) + "\n"


def default_root_path() -> str:
    """gaitd's root path without [ipc] root_path (docs/ipc.md): $XDG_RUNTIME_DIR/gaitd, else
    /tmp/gaitd-<user name>, or /tmp/gaitd-<uid> for a user without a plain name."""
    runtime = os.environ.get("XDG_RUNTIME_DIR", "")
    if os.path.isabs(runtime) and len(runtime.encode()) < 100:
        return os.path.join(runtime, "gaitd")
    uid = os.geteuid()
    try:
        name = pwd.getpwuid(uid).pw_name
    except KeyError:
        name = ""
    plain = re.fullmatch(r"[A-Za-z0-9_.-]{1,32}", name) and not name.startswith(".")
    return f"/tmp/gaitd-{name}" if plain else f"/tmp/gaitd-{uid}"


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--ipc-prefix",
        metavar="NAME",
        help="the daemon's --ipc-prefix: iceoryx2 prefix NAME_ and service prefix NAME",
    )
    parser.add_argument("--prefix", default="iox2_", help="iceoryx2 global prefix (default iox2_)")
    parser.add_argument(
        "--service-prefix", default="gaitd", help="service-name prefix (default gaitd)"
    )
    parser.add_argument(
        "--root-path",
        default=default_root_path(),
        help="iceoryx2 root path (default: gaitd's, a private directory of this user)",
    )
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the gait")
    parser.add_argument(
        "--status",
        action="store_true",
        help="print the status (optimum, gap, certified) instead of the gait",
    )
    args = parser.parse_args()
    if args.ipc_prefix:
        args.prefix = args.ipc_prefix + "_"
        args.service_prefix = args.ipc_prefix
    return args


def main() -> int:
    args = parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)

    config = iox2.config.global_config()
    config.global_cfg.prefix = iox2.FileName.new(args.prefix)
    config.global_cfg.root_path = iox2.Path.new(args.root_path.rstrip("/") + "/")

    try:
        node = iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc)
    except iox2.NodeCreationFailure as error:
        # A root path of another user shows up as an "InternalError" of node creation.
        problem = root_path_access_problem(config.global_cfg.root_path.to_string())
        if problem or str(error) == "InsufficientPermissions":
            return permission_denied("node", problem)
        print(f"cannot create the iceoryx2 node: {error}", file=sys.stderr)
        return 1

    payload = StatusSample if args.status else GaitSample
    service_name = f"{args.service_prefix}/{'status' if args.status else 'gait'}"
    try:
        service = (
            node.service_builder(iox2.ServiceName.new(service_name))
            .publish_subscribe(payload)
            .open()
        )
    except iox2.PublishSubscribeOpenError as error:
        if str(error) == "DoesNotExist":
            print(
                f"gaitd is not running: service {service_name!r} does not exist "
                f"(prefix {args.prefix!r})",
                file=sys.stderr,
            )
            return EXIT_NOT_RUNNING
        if str(error) == "InsufficientPermissions":
            return permission_denied(f"service {service_name!r}")
        raise

    # The publisher's history hands a late subscriber the current gait, once the daemon's IPC
    # thread refreshes its connections: notifying `P/wake` makes that happen at once instead of
    # on the thread's 50 ms fallback cycle (docs/ipc.md, "Writing a client", step 3).
    subscriber = service.subscriber_builder().history_request(1).create()
    notify_wake(node, f"{args.service_prefix}/wake")
    deadline = time.monotonic() + args.timeout
    latest = None
    while True:
        sample = subscriber.receive()
        while sample is not None:
            latest = payload.from_buffer_copy(sample.payload().contents)
            sample = subscriber.receive()
        if latest is not None:
            break
        if time.monotonic() >= deadline:
            what = "status" if args.status else "gait"
            print(f"no {what} from gaitd within {args.timeout} s", file=sys.stderr)
            return EXIT_TIMEOUT
        node.wait(iox2.Duration.from_millis(10))

    if args.status:
        sys.stdout.write(status_lines(latest))
        return 0
    kind = CHROMOSOME_KINDS.get(latest.chromosome_kind, str(latest.chromosome_kind))
    source = SOURCES.get(latest.source, str(latest.source))
    print(
        f"# {latest.legs} legs, model version {latest.model_version}, generation "
        f"{latest.generation}, fitness {latest.fitness}, {kind} chromosome, found by the {source}",
        file=sys.stderr,
    )
    sys.stdout.write(figure4_text(latest))
    return 0


def notify_wake(node: iox2.Node, service_name: str) -> None:
    """Wakes the daemon's IPC thread; a daemon without the wake service is still served."""
    try:
        wake = node.service_builder(iox2.ServiceName.new(service_name)).event().open()
        notifier = wake.notifier_builder().create()
        notifier.notify()
        notifier.delete()
    except (iox2.EventOpenError, iox2.NotifierCreateError, iox2.NotifierNotifyError):
        pass


def root_path_access_problem(root: str):
    """Why this process cannot use iceoryx2's root path, or None."""
    for path in (root, os.path.join(root, "nodes"), os.path.join(root, "services")):
        try:
            owner = os.stat(path).st_uid
        except FileNotFoundError:
            continue
        except PermissionError:
            return f"{path} is not reachable for uid {os.geteuid()}"
        if not os.access(path, os.R_OK | os.W_OK | os.X_OK):
            return f"{path} belongs to uid {owner} and uid {os.geteuid()} may not write to it"
    return None


def permission_denied(what: str, detail=None) -> int:
    detail = f" ({detail})" if detail else ""
    print(
        f"permission denied opening the iceoryx2 {what}{detail}: iceoryx2 resources are "
        "owner-only, so run this client as the daemon's user",
        file=sys.stderr,
    )
    return EXIT_PERMISSION


if __name__ == "__main__":
    sys.exit(main())
