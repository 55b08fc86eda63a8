"""`report`: measures the reality gap with gaitd's release binaries and writes docs/reality.md."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import params as P
from . import robot as robot_module
from .damage import parse_damages
from .gait import Gait, alternating, parse_any, parse_json, reference_gaits, to_bits
from .robot import Robot
from .stats import bars_svg, scatter_svg, spearman

RANDOM_SEED = 20261216
MOVES = 100
# Seconds the daemon learns on the healthy model before the measurement, and after it.
WARM_UP_S = 4.0
ADAPT_S = 6.0
# The physics search: generations of 12 children each.
SEARCH_GENERATIONS = 4

# The catalogue of section 4: (body plan, label, damage specs).
CATALOGUE: list[tuple[int, str, list[str]]] = [
    (6, "front leg 0 disabled", ["leg=0,lift=frozen"]),
    (6, "middle leg 3 disabled", ["leg=3,lift=frozen"]),
    (6, "rear leg 4 disabled", ["leg=4,lift=frozen"]),
    (6, "leg 2 stroke halved", ["leg=2,stroke=0.5"]),
    (6, "leg 1 swing wire dead", ["leg=1,swing=dead"]),
    (8, "legs 2 and 5 disabled", ["leg=2,lift=frozen", "leg=5,lift=frozen"]),
    (8, "rear leg 7 disabled", ["leg=7,lift=frozen"]),
]


CATALOGUE_INDEX = {label: i for i, (_, label, _) in enumerate(CATALOGUE)}

# ---------------------------------------------------------------------------------------------
# Physics evaluation in worker processes (one robot per body plan and damage, reused), on the
# nominal robot or on a variant of its parameters (the robustness table of docs/reality.md).

# Parameters given as a factor of the nominal value; the others replace it.
SCALED = {"stroke_length"}

_VARIANT: dict[str, float] = {}
_EVALUATORS: dict[tuple[int, tuple[str, ...]], Any] = {}


def use_variant(changes: dict[str, float]) -> None:
    """Makes every robot built from now on in this process use the varied parameters ({} for the
    nominal robot)."""
    global _VARIANT
    _VARIANT = dict(changes)
    _EVALUATORS.clear()
    nominal = P.parameters

    def varied(legs: int) -> P.RobotParameters:
        base = nominal(legs)
        fields = {k: (getattr(base, k) * v if k in SCALED else v) for k, v in _VARIANT.items()}
        return dataclasses.replace(base, **fields)

    robot_module.parameters = varied  # type: ignore[assignment]


def _physics_job(job: tuple[dict[str, float], int, tuple[str, ...], str, int]) -> dict[str, Any]:
    from .evaluate import Evaluator

    changes, legs, damage, gait_json, moves = job
    if changes != _VARIANT:
        use_variant(changes)
    key = (legs, damage)
    if key not in _EVALUATORS:
        _EVALUATORS[key] = Evaluator(legs, parse_damages(list(damage), legs))
    return _EVALUATORS[key].run(parse_json(gait_json), moves).to_dict()


class Physics:
    def __init__(self, jobs: int) -> None:
        self.pool = ProcessPoolExecutor(max_workers=jobs)

    def run(
        self,
        legs: int,
        gaits: list[Gait],
        damage: list[str] | None = None,
        changes: dict[str, float] | None = None,
        moves: int = MOVES,
    ) -> list[dict[str, Any]]:
        key = tuple(damage or [])
        work = [(dict(changes or {}), legs, key, g.to_json(), moves) for g in gaits]
        return list(self.pool.map(_physics_job, work, chunksize=4))

    def close(self) -> None:
        self.pool.shutdown()


# ---------------------------------------------------------------------------------------------
# gaitd's side.


@dataclass
class Binaries:
    gaitd: str
    gaitctl: str
    work: Path

    def run(self, *args: str) -> str:
        result = subprocess.run(
            ["nice", "-n", "10", *args], capture_output=True, text=True, check=False
        )
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(args)} failed: {result.stderr.strip()}")
        return result.stdout

    def model_fitness(self, gait: Gait, capabilities: str | None = None) -> float:
        path = self.work / "gait.json"
        path.write_text(gait.to_json())
        args = [self.gaitd, "evaluate", str(path), "--json"]
        if capabilities:
            args += ["--capabilities", capabilities]
        return float(json.loads(self.run(*args))["fitness"])

    def winners(self, legs: int, count: int) -> list[tuple[Gait, str]]:
        out = []
        for seed in range(1, count + 1):
            directory = self.work / f"evolve-{legs}-{seed}"
            report = json.loads(
                self.run(
                    self.gaitd,
                    "evolve",
                    "--legs",
                    str(legs),
                    "--seed",
                    str(seed),
                    "--out",
                    str(directory),
                    "--json",
                )
            )
            gait = parse_any((directory / "best.json").read_text())
            out.append((gait, str(report["runs"][0]["class"])))
        return out

    def optimum(self, legs: int) -> dict[str, Any]:
        return json.loads(self.run(self.gaitd, "optimum", "--legs", str(legs), "--json"))


def random_gaits(legs: int, count: int, seed: int = RANDOM_SEED) -> list[Gait]:
    rng = np.random.default_rng(seed + legs)
    gaits = []
    for _ in range(count):
        start_len = int(rng.integers(0, 3))
        iterative_len = int(rng.integers(1, 9))
        words = rng.integers(0, 1 << (2 * legs), size=start_len + iterative_len)
        gaits.append(
            Gait(
                legs,
                tuple(int(w) for w in words[:start_len]),
                tuple(int(w) for w in words[start_len:]),
            )
        )
    return gaits


@dataclass
class Point:
    group: str
    name: str
    gait: Gait
    model: float
    physics: dict[str, Any]

    @property
    def speedmm_s(self) -> float:
        return float(self.physics["speed_m_s"]) * 1000.0


@dataclass
class PlanResult:
    legs: int
    points: list[Point] = field(default_factory=list)
    optimum: dict[str, Any] = field(default_factory=dict)
    search_best: Point | None = None
    search_evaluations: int = 0
    phase_lengths: list[tuple[int, float, float]] = field(default_factory=list)
    switch: dict[str, float] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# Section 1 and 2: the ranking, the disagreements, the physics search.


def collect(
    legs: int,
    bins: Binaries,
    physics: Physics,
    n_random: int,
    n_winners: int,
    log: Callable[[str], None],
) -> PlanResult:
    result = PlanResult(legs)
    entries: list[tuple[str, str, Gait]] = []
    for name, gait in reference_gaits(legs).items():
        entries.append(("reference", name, gait))
    log(f"{legs} legs: {n_winners} CGA winners")
    for i, (gait, cls) in enumerate(bins.winners(legs, n_winners)):
        entries.append(("CGA winner", f"seed {i + 1}: {cls}", gait))
    log(f"{legs} legs: optimum")
    result.optimum = bins.optimum(legs)
    witness = parse_json(json.dumps(result.optimum["witness"]))
    horizon = parse_json(json.dumps(result.optimum["horizon"]["witness"]))
    entries.append(("optimum witness", "long-run witness", witness))
    entries.append(("optimum witness", "100-move witness", horizon))
    for i, gait in enumerate(random_gaits(legs, n_random)):
        entries.append(("random", f"random {i}", gait))
    log(f"{legs} legs: model fitness of {len(entries)} gaits")
    models = [bins.model_fitness(g) for _, _, g in entries]
    log(f"{legs} legs: physics of {len(entries)} gaits")
    outcomes = physics.run(legs, [g for _, _, g in entries])
    for (group, name, gait), model, outcome in zip(entries, models, outcomes, strict=True):
        result.points.append(Point(group, name, gait, model, outcome))

    # Phase length: the model scores one and two moves per tripod phase alike.
    group = [1, 2, 5] if legs == 6 else [0, 3, 4, 7]
    for k in (1, 2, 3, 4):
        base = alternating(legs, group)
        a, b = base.iterative[0], base.iterative[2]
        gait = Gait(legs, (), (a,) * k + (b,) * k)
        speed = float(physics.run(legs, [gait])[0]["speed_m_s"]) * 1000
        result.phase_lengths.append((k, bins.model_fitness(gait), speed))
    result.switch = switch_anatomy(legs, group)

    log(f"{legs} legs: physics search")
    result.search_best, result.search_evaluations = physics_search(legs, result, physics)
    result.search_best.model = bins.model_fitness(result.search_best.gait)
    return result


def switch_anatomy(legs: int, group: list[int]) -> dict[str, float]:
    """Feet on the ground and body advance, move by move, in switch moves and steady moves."""
    robot = Robot(legs)
    robot.settle()
    gait = alternating(legs, group)
    words = list(gait.activations(MOVES))
    low_support = {"switch": 0, "steady": 0}
    samples = {"switch": 0, "steady": 0}
    feet_sum = {"switch": 0.0, "steady": 0.0}
    advance = {"switch": 0.0, "steady": 0.0}
    moves = {"switch": 0, "steady": 0}
    previous = 0
    for word in words:
        kind = "switch" if word != previous else "steady"
        before = robot.pose().forward_m
        robot.set_activation(word)
        for _ in range(10):
            robot.step(robot.params.steps_per_move // 10)
            down = len(robot.feet_down())
            feet_sum[kind] += down
            samples[kind] += 1
            if down < legs // 2:
                low_support[kind] += 1
        advance[kind] += robot.pose().forward_m - before
        moves[kind] += 1
        previous = word
    unit = P.METRES_PER_UNIT * 10  # the model's forward movement per move at defaults
    return {
        "switch_feet": feet_sum["switch"] / max(samples["switch"], 1),
        "steady_feet": feet_sum["steady"] / max(samples["steady"], 1),
        "switch_low_support": low_support["switch"] / max(samples["switch"], 1),
        "switch_advance_mm": advance["switch"] / max(moves["switch"], 1) * 1000,
        "steady_advance_mm": advance["steady"] / max(moves["steady"], 1) * 1000,
        "model_advance_mm": unit * 1000,
    }


def search_children(parents: list[Gait], legs: int, rng: np.random.Generator) -> list[Gait]:
    """One generation of the physics search's children: two random parents, one-point crossover
    of their iterative sections (at most 16 words), bit-flip mutation, sometimes a repeated word."""
    bits = 2 * legs
    children = []
    for _ in range(12):
        a = parents[int(rng.integers(0, len(parents)))]
        b = parents[int(rng.integers(0, len(parents)))]
        cut_a = int(rng.integers(0, len(a.iterative) + 1))
        cut_b = int(rng.integers(0, len(b.iterative) + 1))
        words = list(a.iterative[:cut_a] + b.iterative[cut_b:]) or list(a.iterative)
        words = words[:16]
        for i in range(len(words)):
            for bit in range(bits):
                if rng.random() < 1.0 / (bits * 2):
                    words[i] ^= 1 << bit
        if rng.random() < 0.2 and len(words) < 16:
            j = int(rng.integers(0, len(words)))
            words.insert(j, words[j])
        children.append(Gait(legs, (), tuple(words)))
    return children


def physics_search(legs: int, plan: PlanResult, physics: Physics) -> tuple[Point, int]:
    """A short evolutionary search with physics speed as fitness, seeded from the random sample
    only (never from the model's gaits): truncation selection, one-point crossover of the
    iterative sections, bit-flip mutation."""
    rng = np.random.default_rng(RANDOM_SEED + 100 + legs)
    randoms = [p for p in plan.points if p.group == "random"]
    pool = sorted(randoms, key=lambda p: -p.speed_mm_s)[:12]
    population = [(p.speed_mm_s, p.gait, p.physics) for p in pool]
    evaluations = 0
    for _generation in range(SEARCH_GENERATIONS):
        children = search_children([g for _, g, _ in population], legs, rng)
        outcomes = physics.run(legs, children)
        evaluations += len(children)
        for gait, outcome in zip(children, outcomes, strict=True):
            population.append((float(outcome["speed_m_s"]) * 1000, gait, outcome))
        population.sort(key=lambda t: -t[0])
        population = population[:12]
    speed, gait, outcome = population[0]
    return Point("physics search", "physics-search best", gait, math.nan, outcome), evaluations


# ---------------------------------------------------------------------------------------------
# Section 4: the anytime loop through a real daemon and serve on a pty.


@dataclass
class LoopResult:
    legs: int
    label: str
    damage: list[str]
    flagged: list[int]
    healthy_gait: Gait
    adapted_gait: Gait
    healthy_on_healthy: dict[str, Any]
    healthy_on_damaged: dict[str, Any]
    adapted_on_damaged: dict[str, Any]
    wire_unadapted_mm_s: float
    wire_adapted_mm_s: float
    publish_s: float
    wire_s: float
    model_before: float
    model_after: float
    frames: int
    bad_checks: int


def _gaitctl_json(bins: Binaries, config: Path, prefix: str, *args: str) -> dict[str, Any]:
    result = subprocess.run(
        [bins.gaitctl, "--config", str(config), "--ipc-prefix", prefix, "--json", *args],
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        raise RuntimeError(f"gaitctl {' '.join(args)}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def _wire_speed(frames: list[dict[str, Any]], t0: float, t1: float) -> float:
    """Speed along the body's heading at t0 over telemetry frames between unix times t0 and t1."""
    window = [f for f in frames if t0 <= float(f["unix"]) <= t1]
    if len(window) < 2:
        return math.nan
    a, b = window[0], window[-1]
    h = math.radians(float(a["heading_deg"]))
    dx = float(b["x_m"]) - float(a["x_m"])
    dy = float(b["y_m"]) - float(a["y_m"])
    along = -math.sin(h) * dx + math.cos(h) * dy
    return along / (float(b["unix"]) - float(a["unix"])) * 1000


def _gait_of(reply: dict[str, Any]) -> Gait:
    return parse_json(json.dumps(reply["gait"]))


def _first_on_wire(frames: list[dict[str, Any]], gait: Gait, after: float) -> float | None:
    """Unix time of the first frame after `after` from which the wire plays `gait` from its start."""
    expected = list(gait.activations(min(8, len(gait.start) + 2 * len(gait.iterative))))
    words = [int(f["activation"]) for f in frames]
    for i, f in enumerate(frames):
        if float(f["unix"]) < after:
            continue
        if words[i : i + len(expected)] == expected:
            return float(f["unix"])
    return None


def anytime_loop(
    legs: int, label: str, damage: list[str], bins: Binaries, physics: Physics, python: str
) -> LoopResult:
    work = Path(tempfile.mkdtemp(prefix="gaitd-reality-", dir=bins.work))
    caps = work / "caps.toml"
    calibration = json.loads(
        bins.run(
            python,
            "-m",
            "gaitd_physics",
            "calibrate",
            "--legs",
            str(legs),
            *[a for d in damage for a in ("--damage", d)],
            "--out",
            str(caps),
        )
    )
    link = work / "robot"
    telemetry = work / "telemetry.jsonl"
    serve = subprocess.Popen(
        [
            "nice",
            "-n",
            "10",
            python,
            "-m",
            "gaitd_physics",
            "serve",
            "--pty",
            str(link),
            "--legs",
            str(legs),
            "--telemetry",
            str(telemetry),
            "--duration",
            "120",
            *[a for d in damage for a in ("--damage", d)],
        ],
    )
    config = work / "gaitd.toml"
    # iceoryx2 puts unix-domain sockets under the root path, named with the prefix: a long root
    # path plus a long prefix overflows the socket-path limit (measured: gaitctl's event listener
    # then fails with ResourceCreationFailed), so both stay short.
    iox_root = Path(tempfile.mkdtemp(prefix="gr", dir="/tmp"))
    config.write_text(f'[daemon]\nstatus_interval_ms = 200\n[ipc]\nroot_path = "{iox_root}/"\n')
    prefix = f"gr{os.getpid() % 10000}{CATALOGUE_INDEX.get(label, 0)}"
    gaitd: subprocess.Popen[bytes] | None = None
    try:
        deadline = time.monotonic() + 120
        while not link.exists():
            if time.monotonic() > deadline:
                raise RuntimeError("serve did not create its pty")
            time.sleep(0.05)
        with open(work / "gaitd.log", "wb") as log:
            gaitd = subprocess.Popen(
                [
                    "nice",
                    "-n",
                    "10",
                    bins.gaitd,
                    "run",
                    "--config",
                    str(config),
                    "--state-dir",
                    str(work / "state"),
                    "--ipc-prefix",
                    prefix,
                    "--legs",
                    str(legs),
                    "--driver",
                    f"serial:{link}",
                ],
                stdout=subprocess.DEVNULL,
                stderr=log,
            )
        deadline = time.monotonic() + 120
        while True:
            try:
                _gaitctl_json(bins, config, prefix, "gait")
                break
            except RuntimeError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        time.sleep(WARM_UP_S)
        before = _gaitctl_json(bins, config, prefix, "gait")
        healthy = _gait_of(before)
        measured_at = time.time()
        reply = _gaitctl_json(bins, config, prefix, "measure", "--file", str(caps))
        if not reply.get("accepted"):
            raise RuntimeError(f"measurement refused: {reply}")
        new_version = int(reply["model_version"])
        # Every distinct gait of the new model version, in the order they were seen: a gait
        # superseded before its cycle boundary never reaches the wire, its successor does.
        adapted_seen: list[dict[str, Any]] = []
        while time.time() - measured_at < ADAPT_S:
            current = _gaitctl_json(bins, config, prefix, "gait")
            if int(current["model_version"]) >= new_version and (
                not adapted_seen or adapted_seen[-1]["gait"] != current["gait"]
            ):
                adapted_seen.append(current)
            time.sleep(0.1)
        after = _gaitctl_json(bins, config, prefix, "gait")
        end = time.time()
    finally:
        if gaitd is not None:
            gaitd.send_signal(signal.SIGTERM)
            gaitd.wait(timeout=30)
        time.sleep(0.3)
        serve.send_signal(signal.SIGTERM)
        serve.wait(timeout=30)
    lines = [json.loads(x) for x in telemetry.read_text().splitlines()]
    frames = [x for x in lines if "activation" in x]
    summary = lines[-1]["summary"]
    adapted = _gait_of(after)
    if not adapted_seen:
        adapted_seen = [after]
    published = int(adapted_seen[0]["published_unix_ns"]) / 1e9
    on_wire = [_first_on_wire(frames, _gait_of(seen), measured_at - 0.001) for seen in adapted_seen]
    wire = min((t for t in on_wire if t is not None), default=None)
    capfile = str(caps)
    result = LoopResult(
        legs=legs,
        label=label,
        damage=damage,
        flagged=list(calibration["flagged"]),
        healthy_gait=healthy,
        adapted_gait=adapted,
        healthy_on_healthy=physics.run(legs, [healthy])[0],
        healthy_on_damaged=physics.run(legs, [healthy], damage)[0],
        adapted_on_damaged=physics.run(legs, [adapted], damage)[0],
        wire_unadapted_mm_s=_wire_speed(frames, measured_at - 3.0, measured_at),
        wire_adapted_mm_s=_wire_speed(frames, end - 3.0, end),
        publish_s=published - measured_at,
        wire_s=(wire - measured_at) if wire is not None else math.nan,
        model_before=bins.model_fitness(healthy, capfile),
        model_after=bins.model_fitness(adapted, capfile),
        frames=int(summary["frames"]),
        bad_checks=int(summary["bad_checks"]),
    )
    shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(iox_root, ignore_errors=True)
    return result


# ---------------------------------------------------------------------------------------------
# The document.


def mm_s(outcome: dict[str, Any]) -> float:
    return float(outcome["speed_m_s"]) * 1000


def moves_per_activation(gait: Gait) -> float:
    """Mean length of the runs of one activation in the iterative section, taken cyclically:
    2 for the tripod of docs/model.md, 1 for a gait that changes activation every move."""
    words = list(gait.iterative)
    changes = sum(1 for i in range(len(words)) if words[i] != words[i - 1])
    return len(words) / changes if changes else float(len(words))


def _gait_line(gait: Gait) -> str:
    start = " ".join(to_bits(w, gait.legs) for w in gait.start)
    iterative = " ".join(to_bits(w, gait.legs) for w in gait.iterative)
    return f"start [{start}] iterative [{iterative}]"


def write_report(
    repo: str,
    random_gaits: int = 200,
    winners: int = 30,
    jobs: int = 2,
    loops: int | None = None,
    render_only: str | None = None,
    part: str = "all",
) -> None:
    """Measures and writes. Sections 1-3 (`part="ranking"`) and section 4 (`part="loops"`) can
    run as separate processes, at the same time; each pickles its measurements in the temporary
    directory, and the document is rendered once both exist (`render_only` re-renders them)."""
    root = Path(repo).resolve()
    release = root / "target" / "release"
    gaitd, gaitctl = release / "gaitd", release / "gaitctl"
    for binary in (gaitd, gaitctl):
        if not binary.exists():
            raise OSError(f"{binary} is missing: cargo build --release first")
    docs = root / "docs"
    plots = docs / "reality"
    plots.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()

    def log(message: str) -> None:
        print(f"[{time.monotonic() - started:6.1f} s] {message}", file=sys.stderr, flush=True)

    saved = {
        "ranking": Path(tempfile.gettempdir()) / "gaitd-reality-ranking.pickle",
        "loops": Path(tempfile.gettempdir()) / "gaitd-reality-loops.pickle",
    }
    if render_only is None:
        with tempfile.TemporaryDirectory(prefix="gaitd-reality-") as tmp:
            bins = Binaries(str(gaitd), str(gaitctl), Path(tmp))
            physics = Physics(jobs)
            try:
                if part in ("all", "ranking"):
                    plans = {
                        legs: collect(legs, bins, physics, random_gaits, winners, log)
                        for legs in (6, 8)
                    }
                    _save(saved["ranking"], (plans, time.monotonic() - started))
                    log(f"sections 1-3 saved in {saved['ranking']}")
                if part in ("all", "loops"):
                    loop_started = time.monotonic()
                    results = []
                    for legs, label, damage in CATALOGUE[:loops]:
                        log(f"anytime loop: {label}")
                        for attempt in (1, 2):
                            try:
                                results.append(
                                    anytime_loop(legs, label, damage, bins, physics, sys.executable)
                                )
                                break
                            except RuntimeError as error:
                                log(f"anytime loop {label}, attempt {attempt} failed: {error}")
                    _save(saved["loops"], (results, time.monotonic() - loop_started))
                    log(f"section 4 saved in {saved['loops']}")
            finally:
                physics.close()
    if not all(path.exists() for path in saved.values()):
        log("not rendering yet: the other part (--part ranking / --part loops) has not run")
        return
    with open(saved["ranking"], "rb") as f:
        plans, ranking_s = pickle.load(f)
    with open(saved["loops"], "rb") as f:
        results, loops_s = pickle.load(f)
    timing = (
        f"Sections 1-3 took {ranking_s:.0f} s and section 4 {loops_s:.0f} s (as two processes "
        "side by side, `--part ranking` and `--part loops`)"
    )
    _write(docs, plots, plans, results, random_gaits, winners, timing)


def _save(path: Path, value: object) -> None:
    with open(path, "wb") as f:
        pickle.dump(value, f)


def _write(
    docs: Path,
    plots: Path,
    plans: dict[int, PlanResult],
    results: list[LoopResult],
    random_gaits: int,
    winners: int,
    timing: str,
) -> None:
    text = render(plans, results, random_gaits, winners, timing)
    (docs / "reality.md").write_text(text)
    for legs, plan in plans.items():
        (plots / f"scatter-{legs}.svg").write_text(scatter_plot(plan))
    (plots / "anytime.svg").write_text(anytime_plot(results))
    data = {
        str(legs): [
            {
                "group": p.group,
                "name": p.name,
                "model": p.model,
                **p.physics,
                "gait": json.loads(p.gait.to_json()),
            }
            for p in plan.points
        ]
        for legs, plan in plans.items()
    }
    (plots / "points.json").write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {docs / 'reality.md'}", file=sys.stderr)


COLOURS = {
    "random": "#999999",
    "CGA winner": "#1f77b4",
    "reference": "#111111",
    "optimum witness": "#d62728",
    "physics search": "#2ca02c",
}


def scatter_plot(plan: PlanResult) -> str:
    series = []
    for group, colour in COLOURS.items():
        pts = [(p.model, p.speed_mm_s) for p in plan.points if p.group == group]
        if group == "physics search" and plan.search_best is not None:
            pts = [(plan.search_best.model, plan.search_best.speed_mm_s)]
        series.append((group, colour, pts))
    rho = spearman([p.model for p in plan.points], [p.speed_mm_s for p in plan.points])
    return scatter_svg(
        f"{plan.legs} legs: model fitness vs physics speed (Spearman {rho:.2f})",
        "model fitness (u per move, gaitd evaluate)",
        "physics speed (mm/s, 10 s from rest)",
        series,
    )


def anytime_plot(loops: list[LoopResult]) -> str:
    groups = [
        (
            f"{r.legs}L {r.label.split(' ')[0]} {r.label.split(' ')[1]}",
            [mm_s(r.healthy_on_healthy), mm_s(r.healthy_on_damaged), mm_s(r.adapted_on_damaged)],
        )
        for r in loops
    ]
    return bars_svg(
        "Anytime loop: physics speed (10 s from rest)",
        "mm/s",
        groups,
        [
            ("healthy gait, healthy robot", "#999999"),
            ("healthy gait, damaged", "#d62728"),
            ("adapted gait, damaged", "#2ca02c"),
        ],
    )


def _rho(points: list[Point]) -> str:
    value = spearman([p.model for p in points], [p.speed_mm_s for p in points])
    return "n/a" if math.isnan(value) else f"{value:.3f}"


def render(
    plans: dict[int, PlanResult],
    loops: list[LoopResult],
    n_random: int,
    n_winners: int,
    timing: str,
) -> str:
    out: list[str] = []
    w = out.append
    w("# The reality gap, measured\n")
    w(
        "Everything below is measured by `gaitd_physics report` (physics/, issue 11) against a MuJoCo "
        "robot nobody here wrote the walking of: gaitd's release binaries give the model's side "
        "(`gaitd evaluate`, `gaitd evolve`, `gaitd optimum`, a running `gaitd run` with "
        "`gaitctl measure --file`), the physics robot gives the other. Regenerate with:\n"
    )
    w(
        "```sh\ncargo build --release\nbash .ci/python-venv.sh\n"
        "# what produced this page: the two parts side by side, then rendered once both are saved\n"
        "nice -n 10 .venv/bin/python -m gaitd_physics report --part ranking --random 100 --jobs 3 &\n"
        "nice -n 10 .venv/bin/python -m gaitd_physics report --part loops --random 100 --jobs 1\n"
        "# or in one process: nice -n 10 .venv/bin/python -m gaitd_physics report --random 100\n```\n"
    )
    w(
        f"{timing}, under `nice -n 10` on a 2-core machine shared with six other engineers' "
        "builds (load average 12-19), which also starved the real-time `serve` at times (see "
        "section 4). Nothing here is tuned: the "
        "numbers are what the run produced, and gaitd's model was not changed for them (findings "
        "about the model are findings only; model2 is a later issue).\n"
    )

    w("## The robots\n")
    w(
        "Both robots come from one parameter table (`physics/gaitd_physics/params.py`); the "
        "eight-legged one differs only where the table says. Each leg has two hinges: a swing "
        "hinge about the vertical (its pull-back wire, bit 2k+1) and a lift hinge about the body's "
        "long axis (its lift wire, bit 2k). A Nitinol wire is a rate-limited position servo: a "
        "MuJoCo `intvelocity` actuator whose control is plus or minus (hinge range / contraction "
        "or relaxation time) and whose activation is clamped to the hinge range. Only feet and "
        "body touch the floor. Legs are numbered as gaitd numbers them (even right, front to "
        'back). Angles are radians (`<compiler angle="radian"/>`); the simulation is headless.\n'
    )
    w("| parameter | six legs | eight legs | unit | source |")
    w("|---|---|---|---|---|")
    for a, b in zip(P.table(6), P.table(8), strict=True):
        source = a.source if a.source == b.source else f"{a.source} / {b.source}"
        w(f"| {a.name} | {a.value:g} | {b.value:g} | {a.unit} | {source} |")
    w("")
    w(
        f"**Length scale.** One model unit (u) is {P.METRES_PER_UNIT * 1000:g} mm of foot travel "
        "on both axes, and rates are u per 100 ms move: gaitd's default capabilities (max_up 10, "
        "max_back 20, both rates 10) are this robot's nominal 3 mm lift, 6 mm stroke, lift in one "
        "move and stroke in two. `calibrate` writes capability files at this scale. Where the "
        "Stiquito literature gives a value it is cited; the times are gaitd's nominal model, not a "
        "real Stiquito's: Mills' Stiquito walks up to 10 cm per minute with one-actuator legs "
        "making 2-3 mm strokes and wires that need about a second, so this robot's legs are about "
        "ten times faster and its stroke twice as long as the original's. The damage `rate=F` "
        "slows a leg's wires.\n"
    )
    w("Damage syntax (`--damage`, repeatable):\n")
    from .damage import DAMAGE_HELP

    w("```text\n" + DAMAGE_HELP + "```\n")

    # Section 1.
    w("## 1. Does the model rank gaits as physics does?\n")
    w(
        f"Per body plan: the reference gaits, {n_winners} CGA winners (`gaitd evolve --legs L "
        f"--seed 1..{n_winners} --out DIR`, the default improved preset, 2000 generations), the "
        "certified optimum's two witnesses (`gaitd optimum --legs L --json`: the long-run cycle "
        f"and the 100-move plan) and {n_random} random gaits per body plan, {2 * n_random} in all (seeded: start 0-2, iterative 1-8 "
        "uniformly random activations). Model fitness is `gaitd evaluate GAIT --json` (100 moves, "
        "default capabilities); physics speed is forward distance along the initial heading over "
        "100 moves (10 s) from rest, divided by 10 s.\n"
    )
    w("| body plan | gaits | Spearman (all) | random only | CGA winners + witnesses + references |")
    w("|---|---|---|---|---|")
    for legs, plan in plans.items():
        good = [p for p in plan.points if p.group != "random"]
        rnd = [p for p in plan.points if p.group == "random"]
        w(
            f"| {legs} legs | {len(plan.points)} | {_rho(plan.points)} | {_rho(rnd)} | {_rho(good)} |"
        )
    w("")
    for legs in plans:
        w(f"![{legs} legs](reality/scatter-{legs}.svg)\n")
    w("Reference gaits and the best of each group:\n")
    w(
        "| body plan | gait | model fitness | physics mm/s | body lengths in 10 s | lateral mm | heading deg | max roll deg | max pitch deg |"
    )
    w("|---|---|---|---|---|---|---|---|---|")
    for legs, plan in plans.items():
        shown = [p for p in plan.points if p.group in ("reference", "optimum witness")]
        winners = sorted(
            (p for p in plan.points if p.group == "CGA winner"), key=lambda p: -p.speed_mm_s
        )
        rnd = sorted((p for p in plan.points if p.group == "random"), key=lambda p: -p.speed_mm_s)
        if winners:
            shown += [winners[0], winners[-1]]
        if rnd:
            shown.append(rnd[0])
        for p in shown:
            o = p.physics
            w(
                f"| {legs} | {p.group}: {p.name} | {p.model:.3f} | {p.speed_mm_s:.2f} | "
                f"{float(o['body_lengths']):.2f} | {float(o['lateral_m']) * 1000:.1f} | "
                f"{float(o['heading_deg']):.1f} | {float(o['max_roll_deg']):.1f} | "
                f"{float(o['max_pitch_deg']):.1f} |"
            )
    w("")

    w("### Where the two disagree, and why (measured)\n")
    for legs, plan in plans.items():
        s = plan.switch
        w(
            f"**{legs} legs, the switch between support groups.** In the model a lowering leg "
            "supports the body in the same move and a lifting leg does not (docs/model.md section "
            "11), so every move of the alternating gait advances the body the full "
            f"{s['model_advance_mm']:.1f} mm. In physics, during the moves where the groups switch, "
            f"the robot has {s['switch_feet']:.2f} feet on the ground on average (steady moves "
            f"{s['steady_feet']:.2f}), fewer than half its legs {s['switch_low_support'] * 100:.0f} % "
            f"of the time, and the body advances {s['switch_advance_mm']:.2f} mm per switch move "
            f"against {s['steady_advance_mm']:.2f} mm per steady move.\n"
        )
        w("| moves per phase | model fitness | physics mm/s |")
        w("|---|---|---|")
        for k, model, speed in plan.phase_lengths:
            w(f"| {k} | {model:.3f} | {speed:.2f} |")
        w("")
    w(
        "The phase-length rows test that assumption directly: the model scores one and two moves "
        "per phase alike (half strokes are as fast, docs/model.md section 8) while physics pays for "
        "every switch; three or four moves per phase leave legs standing at the end of their "
        "stroke, which both agree is slower. **Model change that would fix it:** make the support "
        "of a move depend on the vertical state before and after the move (a leg lowering this "
        "move supports only from the next one; both groups grounded at a switch), or charge each "
        "switch a fraction of a move's progress.\n"
    )
    for legs, plan in plans.items():
        pts = plan.points
        turning = [p for p in pts if abs(float(p.physics["heading_deg"])) > 10]
        model_zero = [p for p in pts if p.model <= 0.0]
        moving_zero = [p for p in model_zero if p.speed_mm_s > 1.0]
        fell = [p for p in pts if p.physics["fell"]]
        top = sorted(pts, key=lambda p: -p.model)[: max(1, len(pts) // 10)]
        top_turn = [p for p in top if abs(float(p.physics["heading_deg"])) > 10]
        w(
            f"**{legs} legs, turning, stability and falls.** {len(turning)} of {len(pts)} gaits turn "
            f"more than 10 degrees in 10 s ({len(top_turn)} of the model's top {len(top)}); the model "
            "has no heading, only an asymmetry deduction. "
            f"{len(model_zero)} gaits score 0 or less in the model (an unstable stance scores exactly "
            f"0); {len(moving_zero)} of them still move the physics body forward faster than 1 mm/s "
            f"(a body dragged on its belly, or a stance the nominal-foot hull calls unstable that "
            f"stands). {len(fell)} gaits fell over.\n"
        )
    w(
        "**Model change that would fix the turning:** score heading (the difference of the sides' "
        "pushes integrated over the gait, not per move) rather than a per-move asymmetry.\n"
    )

    # Section 2.
    w("## 2. Are the model's best gaits the physics robot's best gaits?\n")
    w(
        "The physics search: a short evolutionary search with physics speed as its fitness, seeded "
        f"only from the random sample (the best 12 random gaits; {SEARCH_GENERATIONS} generations of 12 children, "
        "one-point crossover of the iterative sections, bit-flip mutation) so nothing of the "
        "model leaks into it. Its best, and the best of everything evaluated in physics, against "
        "the model's certified optimum witnesses:\n"
    )
    w("| body plan | gait | model fitness | physics mm/s | ratio to the physics-search best |")
    w("|---|---|---|---|---|")
    for legs, plan in plans.items():
        best = plan.search_best
        assert best is not None
        everything = plan.points + [best]
        top = max(everything, key=lambda p: p.speed_mm_s)
        for p in [*[q for q in plan.points if q.group == "optimum witness"], best, top]:
            ratio = p.speed_mm_s / best.speed_mm_s if best.speed_mm_s > 0 else math.nan
            w(
                f"| {legs} | {p.group}: {p.name} | {p.model:.3f} | {p.speed_mm_s:.2f} | {ratio:.2f} |"
            )
        w(
            f"\nPhysics-search best ({legs} legs, {plan.search_evaluations} evaluations): "
            f"`{_gait_line(best.gait)}`\n"
        )

    # Section 3.
    w("## 3. The paper's open question for eight legs\n")
    w("Do the quadripod and the other near-optimal eight-legged gaits walk straight and fast?\n")
    w(
        "| gait | model fitness | physics mm/s | body lengths in 10 s | lateral mm | heading deg | max roll deg | max pitch deg | fell |"
    )
    w("|---|---|---|---|---|---|---|---|---|")
    eight = plans.get(8)
    if eight is not None:
        rows = [p for p in eight.points if p.group in ("reference", "optimum witness")]
        winners = [p for p in eight.points if p.group == "CGA winner"]
        rows += sorted(winners, key=lambda p: -p.model)[:5]
        for p in rows:
            o = p.physics
            w(
                f"| {p.group}: {p.name} | {p.model:.3f} | {p.speed_mm_s:.2f} | "
                f"{float(o['body_lengths']):.2f} | {float(o['lateral_m']) * 1000:.1f} | "
                f"{float(o['heading_deg']):.1f} | {float(o['max_roll_deg']):.1f} | "
                f"{float(o['max_pitch_deg']):.1f} | {o['fell']} |"
            )
        classes: dict[str, list[Point]] = {}
        for p in winners:
            cls = p.name.split(": ", 1)[-1]
            classes.setdefault(cls, []).append(p)
        w("\nEight-legged CGA winners by class (mean over the winners of the class):\n")
        w("| class | winners | model fitness | physics mm/s | abs heading deg |")
        w("|---|---|---|---|---|")
        for cls, ps in sorted(classes.items(), key=lambda kv: -len(kv[1])):
            w(
                f"| {cls} | {len(ps)} | {np.mean([p.model for p in ps]):.3f} | "
                f"{np.mean([p.speed_mm_s for p in ps]):.2f} | "
                f"{np.mean([abs(float(p.physics['heading_deg'])) for p in ps]):.1f} |"
            )
        w("")

    # Section 4.
    w("## 4. The anytime loop end to end\n")
    w(
        "For each damage: the damaged physics robot is calibrated (`calibrate --damage ... --out "
        "caps.toml`); `serve --pty LINK --damage ...` runs the damaged robot in real time on a "
        "fresh pseudo-terminal; a real `gaitd run --driver serial:LINK` (its own state directory, "
        f"iceoryx2 root path and prefix) learns on its default model for {WARM_UP_S:g} s while "
        "streaming to it; then `gaitctl measure --file caps.toml` sends the measurement, and the "
        f"daemon goes on for {ADAPT_S:g} s. *Healthy gait*: what gaitd was streaming before the "
        "measurement; *adapted gait*: what it streams at the end. Speeds in the first three "
        "columns are `evaluate` runs (10 s from rest); *on the wire* is the damaged robot's "
        "speed in serve's telemetry over the last 3 s before the measurement and the last 3 s of "
        "the run. *Publish* and *wire* are the times from the measurement (when `gaitctl measure` "
        "was started) to the first gait of the new model version being published, and to its "
        "first activations appearing on the wire in order (serve's telemetry).\n"
    )
    w(
        "| body plan | damage | calibration flagged | healthy gait, healthy robot mm/s | healthy gait, damaged mm/s (heading deg) | adapted gait, damaged mm/s (heading deg) | adapted / unadapted | on the wire: before -> after mm/s | model fitness before -> after | publish s | on the wire s | frames (bad) |"
    )
    w("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ratios = []
    wires = []
    for r in loops:
        un, ad = mm_s(r.healthy_on_damaged), mm_s(r.adapted_on_damaged)
        ratio = ad / un if un > 0 else math.inf
        ratios.append(ratio)
        wires.append(r.wire_s)
        w(
            f"| {r.legs} | {r.label} (`{' '.join(r.damage)}`) | {r.flagged} | "
            f"{mm_s(r.healthy_on_healthy):.2f} | {un:.2f} ({float(r.healthy_on_damaged['heading_deg']):.1f}) | "
            f"{ad:.2f} ({float(r.adapted_on_damaged['heading_deg']):.1f}) | {ratio:.2f} | "
            f"{r.wire_unadapted_mm_s:.2f} -> {r.wire_adapted_mm_s:.2f} | {r.model_before:.3f} -> "
            f"{r.model_after:.3f} | {moves_per_activation(r.healthy_gait):.2f} -> "
            f"{moves_per_activation(r.adapted_gait):.2f} | {r.publish_s:.2f} | {r.wire_s:.2f} | "
            f"{r.frames} ({r.bad_checks}) |"
        )
    w("")
    w("![anytime loop](reality/anytime.svg)\n")
    fast_switching = [r for r in loops if moves_per_activation(r.adapted_gait) < 1.5]
    w(
        f"*Moves per activation* is the mean run length of one activation in the iterative "
        f"section (2 for the tripod, 1 when the activation changes every move). "
        f"{len(fast_switching)} of the {len(loops)} adapted gaits change activation nearly every "
        "move (below 1.5), the pattern section 1 measures the physics robot cannot walk with "
        "(one move per phase) while the model scores it as high as two.\n"
    )
    met_ratio = sum(1 for x in ratios if x >= 1.2)
    met_time = sum(1 for x in wires if not math.isnan(x) and x <= 2.0)
    w(
        f"**Goals.** Adapted gait at least 1.2x the unadapted one in physics: met for {met_ratio} "
        f"of {len(loops)} damages. The adapted gait on the wire within 2 s of the measurement: met "
        f"for {met_time} of {len(loops)}. IT&E (Cully et al. 2015) recovered a real hexapod in "
        "under two minutes of trials on the robot; here no trial runs on the robot, only one "
        "calibration, so what limits the recovery is how well the model's ranking (section 1) "
        "carries over to the damaged robot.\n"
    )
    for r in loops:
        w(
            f"- {r.legs} legs, {r.label}: healthy `{_gait_line(r.healthy_gait)}`; adapted "
            f"`{_gait_line(r.adapted_gait)}`"
        )
    w("")
    return "\n".join(out) + "\n"
