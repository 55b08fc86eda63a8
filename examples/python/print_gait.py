#!/usr/bin/env python3
"""Prints the gait a running gaitd publishes, in the paper's Figure 4 text.

Uses only the official iceoryx2 Python package (the same version as the daemon's crate) and the
GaitSample layout documented in docs/ipc.md. Run it as the daemon's user: iceoryx2 resources are
owner-only. The Figure 4 text goes to stdout; a line about the gait's provenance to stderr.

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
        ("reserved0", ctypes.c_uint8 * 2),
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

    service_name = f"{args.service_prefix}/gait"
    try:
        service = (
            node.service_builder(iox2.ServiceName.new(service_name))
            .publish_subscribe(GaitSample)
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
            latest = GaitSample.from_buffer_copy(sample.payload().contents)
            sample = subscriber.receive()
        if latest is not None:
            break
        if time.monotonic() >= deadline:
            print(f"no gait from gaitd within {args.timeout} s", file=sys.stderr)
            return EXIT_TIMEOUT
        node.wait(iox2.Duration.from_millis(10))

    kind = CHROMOSOME_KINDS.get(latest.chromosome_kind, str(latest.chromosome_kind))
    print(
        f"# {latest.legs} legs, model version {latest.model_version}, generation "
        f"{latest.generation}, fitness {latest.fitness}, {kind} chromosome",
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
