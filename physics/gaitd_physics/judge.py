"""`judge`: gaitd's model version 2 against the physics robot (issue 14's goals, docs/reality.md
section 5): the ranking, the certified optimum against a direct physics search, healthy and after
each damage of the catalogue, and the same over a table of physics parameters.

Each part writes a JSON file; `--part render` turns the saved files into the markdown tables of
docs/reality.md section 5.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .calibrate import calibrate, capability_toml, nominal_capabilities
from .damage import parse_damages
from .gait import Gait, alternating, parse_json, reference_gaits
from .params import METRES_PER_UNIT, parameters
from .report import (
    CATALOGUE,
    MOVES,
    RANDOM_SEED,
    Binaries,
    Physics,
    mm_s,
    random_gaits,
    search_children,
    use_variant,
)
from .stats import spearman

# The physics parameters varied for the robustness table: (label, field changes). Times are the
# lift wire's contraction and relaxation (one move = 100 ms); the stroke scales the foot's travel
# at the same wire times.
VARIANTS: list[tuple[str, dict[str, float]]] = [
    ("nominal (lift 1 move, friction 0.8, stroke 6 mm)", {}),
    ("lift time 0.25 move", {"lift_time": 0.025, "lower_time": 0.025}),
    ("lift time 0.5 move", {"lift_time": 0.05, "lower_time": 0.05}),
    ("friction 0.4", {"friction": 0.4}),
    ("friction 1.2", {"friction": 1.2}),
    ("stroke -30 %", {"stroke_length": 0.7}),
    ("stroke +30 %", {"stroke_length": 1.3}),
]

Log = Callable[[str], None]


def _key(gait: Gait) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return (gait.start, gait.iterative)


def section_one_gaits(repo: Path, legs: int) -> list[tuple[dict[str, Any], Gait]]:
    """Section 1's distinct gaits for a body plan, with their saved physics outcome
    (docs/reality/points.json), in the order first walked."""
    points = json.loads((repo / "docs/reality/points.json").read_text())
    seen: set[Any] = set()
    distinct = []
    for point in points[str(legs)]:
        gait = parse_json(json.dumps(point["gait"]))
        if _key(gait) not in seen:
            seen.add(_key(gait))
            distinct.append((point, gait))
    return distinct


def _evaluate(bins: Binaries, gait: Gait, model: str, caps: str | None = None) -> dict[str, Any]:
    path = bins.work / "gait.json"
    path.write_text(gait.to_json())
    args = [bins.gaitd, "evaluate", str(path), "--json", "--model", model]
    if caps:
        args += ["--capabilities", caps]
    return json.loads(bins.run(*args))


def _optimum(bins: Binaries, legs: int, caps: str | None = None) -> dict[str, Any]:
    args = [bins.gaitd, "optimum", "--legs", str(legs), "--json"]
    if caps:
        args += ["--capabilities", caps]
    return json.loads(bins.run(*args))


def _witnesses(optimum: dict[str, Any]) -> list[tuple[str, Gait]]:
    out = []
    if "witness" in optimum:
        out.append(("long-run witness", parse_json(json.dumps(optimum["witness"]))))
    horizon = optimum.get("horizon") or {}
    if "witness" in horizon:
        out.append(("100-move witness", parse_json(json.dumps(horizon["witness"]))))
    if not out and "best_known_gait" in optimum:
        # A model too large for the exact method: the bound's best known gait stands in.
        out.append(("best known", parse_json(json.dumps(optimum["best_known_gait"]))))
    return out


def _top_tenth(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    ranked = sorted(points, key=lambda p: -p["model"])
    return ranked[: max(5, math.ceil(len(ranked) / 10))]


def _rho(points: list[dict[str, Any]], x: str, y: str) -> float:
    return float(spearman([p[x] for p in points], [p[y] for p in points]))


def ranking(bins: Binaries, physics: Physics, repo: Path, winners: int, log: Log) -> dict[str, Any]:
    """Section 1's gait set (physics outcomes reused from docs/reality/points.json: physics does
    not depend on the model), plus version 2's CGA winners and optimum witnesses, deduplicated."""
    saved = json.loads((repo / "docs/reality/points.json").read_text())
    result: dict[str, Any] = {}
    for legs in (6, 8):
        entries: dict[Any, dict[str, Any]] = {}
        for p in saved[str(legs)]:
            gait = parse_json(json.dumps(p["gait"]))
            entries.setdefault(
                _key(gait), {"group": p["group"], "name": p["name"], "gait": gait, "physics": p}
            )
        fresh: list[tuple[str, str, Gait]] = []
        log(f"{legs} legs: {winners} v2 CGA winners, the v2 optimum")
        for i, (gait, cls) in enumerate(bins.winners(legs, winners)):
            fresh.append(("v2 CGA winner", f"seed {i + 1}: {cls}", gait))
        for name, gait in _witnesses(_optimum(bins, legs)):
            fresh.append(("v2 optimum witness", name, gait))
        new = [(g, n, gait) for g, n, gait in fresh if _key(gait) not in entries]
        for (group, name, gait), outcome in zip(
            new, physics.run(legs, [gait for _, _, gait in new]), strict=True
        ):
            entries[_key(gait)] = {"group": group, "name": name, "gait": gait, "physics": outcome}
        for _, name, gait in fresh:
            entries[_key(gait)].setdefault("v2_names", []).append(name)
        log(f"{legs} legs: model fitness of {len(entries)} distinct gaits")
        points = []
        for e in entries.values():
            v2 = _evaluate(bins, e["gait"], "v2")
            paper = _evaluate(bins, e["gait"], "paper")
            points.append(
                {
                    "group": e["group"],
                    "name": e["name"],
                    "gait": json.loads(e["gait"].to_json()),
                    "model": float(v2["fitness"]),
                    "paper": float(paper["fitness"]),
                    "turn": float(v2["turn"]),
                    "mm_s": mm_s(e["physics"]),
                    "heading_deg": float(e["physics"]["heading_deg"]),
                }
            )
        top = _top_tenth(points)
        top_paper = sorted(points, key=lambda p: -p["paper"])[: len(top)]
        result[str(legs)] = {
            "points": points,
            "rho_all": _rho(points, "model", "mm_s"),
            "rho_top": _rho(top, "model", "mm_s"),
            "top_count": len(top),
            "paper_rho_all": _rho(points, "paper", "mm_s"),
            "paper_rho_top": _rho(top_paper, "paper", "mm_s"),
            "rho_heading": _rho(points, "turn", "heading_deg"),
            "best_physics": max(points, key=lambda p: p["mm_s"]),
            "witnesses": [p for p in points if p["group"] == "v2 optimum witness"]
            + [
                p
                for p in points
                if p["group"] != "v2 optimum witness"
                and any("witness" in n for n in p.get("v2_names", []))
            ],
        }
    return result


def _search(
    legs: int,
    seeds: list[tuple[float, Gait, dict[str, Any]]],
    physics: Physics,
    damage: list[str] | None,
    changes: dict[str, float] | None,
    generations: int,
    rng: np.random.Generator,
) -> tuple[float, Gait, dict[str, Any], int]:
    """The direct physics search of docs/reality.md section 2 (truncation selection, one-point
    crossover of the iterative sections, bit-flip mutation), on the given robot."""
    population = sorted(seeds, key=lambda t: -t[0])[:12]
    evaluations = 0
    for _ in range(generations):
        children = search_children([g for _, g, _ in population], legs, rng)
        outcomes = physics.run(legs, children, damage, changes)
        evaluations += len(children)
        population += [(mm_s(o), g, o) for g, o in zip(children, outcomes, strict=True)]
        population = sorted(population, key=lambda t: -t[0])[:12]
    best = population[0]
    return best[0], best[1], best[2], evaluations


def _robot_case(
    bins: Binaries,
    physics: Physics,
    legs: int,
    damage: list[str],
    changes: dict[str, float],
    unadapted: Gait,
    n_random: int,
    generations: int,
    seed: int,
    log: Log,
) -> dict[str, Any]:
    """Calibrate the robot, solve the model on the measurement, walk the witnesses and the
    unadapted gait, and search physics directly (seeded from random gaits and the references)."""
    use_variant(changes)
    measured = calibrate(legs, parse_damages(damage, legs))
    caps = bins.work / f"caps-{seed}.toml"
    caps.write_text(capability_toml(legs, measured))
    optimum = _optimum(bins, legs, str(caps))
    witnesses = _witnesses(optimum)
    references = list(reference_gaits(legs).items())
    randoms = random_gaits(legs, n_random)
    gaits = [g for _, g in witnesses] + [unadapted] + [g for _, g in references] + randoms
    log(f"  physics of {len(gaits)} gaits")
    outcomes = physics.run(legs, gaits, damage, changes)
    n_w = len(witnesses)
    seeds = [(mm_s(o), g, o) for g, o in zip(gaits[n_w + 1 :], outcomes[n_w + 1 :], strict=True)]
    rng = np.random.default_rng(RANDOM_SEED + 200 + seed)
    log("  physics search")
    best_mm_s, best_gait, best_outcome, evaluations = _search(
        legs, seeds, physics, damage, changes, generations, rng
    )
    everything = [(mm_s(o), g, o) for g, o in zip(gaits, outcomes, strict=True)]
    everything.append((best_mm_s, best_gait, best_outcome))
    top = max(everything, key=lambda t: t[0])
    # The model's ranking on this robot: references and random gaits, on the measured model.
    ranked = []
    for g, o in zip(gaits[n_w + 1 :], outcomes[n_w + 1 :], strict=True):
        ranked.append(
            {"model": float(_evaluate(bins, g, "v2", str(caps))["fitness"]), "mm_s": mm_s(o)}
        )
    witness_rows = []
    for (name, gait), o in zip(witnesses, outcomes[:n_w], strict=True):
        fitness = float(_evaluate(bins, gait, "v2", str(caps))["fitness"])
        witness_rows.append(
            {
                "name": name,
                "gait": json.loads(gait.to_json()),
                "model": fitness,
                "mm_s": mm_s(o),
                "heading_deg": float(o["heading_deg"]),
            }
        )
    unadapted_outcome = outcomes[n_w]
    return {
        "damage": damage,
        "changes": changes,
        "flagged": [i for i, c in enumerate(measured) if c.flagged()],
        "lift_time": [c.lift_time for c in measured],
        "certified": optimum.get("exact", optimum.get("certified")),
        "witnesses": witness_rows,
        "unadapted_mm_s": mm_s(unadapted_outcome),
        "unadapted_heading_deg": float(unadapted_outcome["heading_deg"]),
        "search_best_mm_s": best_mm_s,
        "search_best_gait": json.loads(best_gait.to_json()),
        "best_mm_s": top[0],
        "best_gait": json.loads(top[1].to_json()),
        "search_evaluations": evaluations,
        "rho": float(spearman([r["model"] for r in ranked], [r["mm_s"] for r in ranked])),
        "ranked": len(ranked),
    }


def damages(bins: Binaries, physics: Physics, n_random: int, generations: int, log: Log) -> Any:
    healthy = {legs: _witnesses(_optimum(bins, legs))[0][1] for legs in (6, 8)}
    out = []
    for i, (legs, label, damage) in enumerate(CATALOGUE):
        log(f"{legs} legs, {label}")
        case = _robot_case(
            bins, physics, legs, damage, {}, healthy[legs], n_random, generations, i, log
        )
        case["label"] = label
        case["legs"] = legs
        out.append(case)
    return out


def robustness(bins: Binaries, physics: Physics, n_random: int, generations: int, log: Log) -> Any:
    """Each parameter variant, healthy six legs and six legs with leg 0 disabled: the unadapted
    gait is the healthy nominal optimum witness."""
    healthy = _witnesses(_optimum(bins, 6))[0][1]
    out = []
    for i, (label, changes) in enumerate(VARIANTS):
        for damage in ([], ["leg=0,lift=frozen"]):
            log(f"{label}, damage {damage or 'none'}")
            case = _robot_case(
                bins, physics, 6, damage, changes, healthy, n_random, generations, 50 + 2 * i, log
            )
            case["label"] = label
            case["legs"] = 6
            out.append(case)
    return out


def load_reference_model(repo: Path) -> Any:
    """tests/reference_model/model.py, the independent Python model of docs/model.md."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "reference_model", repo / "tests/reference_model/model.py"
    )
    assert spec is not None and spec.loader is not None
    reference = importlib.util.module_from_spec(spec)
    sys.modules["reference_model"] = reference
    spec.loader.exec_module(reference)
    return reference


def reference_ranking(repo: Path) -> dict[str, Any]:
    """Section 1's distinct gaits scored by tests/reference_model/model.py (which
    tests/independent_model.rs holds equal to `gaitd evaluate`, both versions), against the
    physics outcomes saved in docs/reality/points.json: no binary and no new physics needed."""
    reference = load_reference_model(repo)
    result: dict[str, Any] = {}
    for legs in (6, 8):
        caps = reference.default_capabilities(legs)
        points = []
        for p, gait in section_one_gaits(repo, legs):
            model_gait = reference.Gait(legs, list(gait.start), list(gait.iterative))
            v2 = reference.evaluate(model_gait, caps, MOVES, model="v2")
            paper = reference.evaluate(model_gait, caps, MOVES, model="paper")
            points.append(
                {
                    "group": p["group"],
                    "name": p["name"],
                    "model": float(v2["fitness"]),
                    "paper": float(paper["fitness"]),
                    "turn": float(v2["turn"]),
                    "mm_s": float(p["speed_m_s"]) * 1000.0,
                    "heading_deg": float(p["heading_deg"]),
                    "gait": p["gait"],
                }
            )
        top = _top_tenth(points)
        top_paper = sorted(points, key=lambda q: -q["paper"])[: len(top)]
        result[str(legs)] = {
            "gaits": len(points),
            "rho_all": _rho(points, "model", "mm_s"),
            "rho_top": _rho(top, "model", "mm_s"),
            "top": top,
            "paper_rho_all": _rho(points, "paper", "mm_s"),
            "paper_rho_top": _rho(top_paper, "paper", "mm_s"),
            "rho_heading": _rho(points, "turn", "heading_deg"),
            "points": points,
        }
    return result


def transit(
    repo: Path, physics: Physics, n_random: int, log: Log, bins: Binaries | None = None
) -> dict[str, Any]:
    """The transit-plane rule (contacts.transit_walk) against version 2, first on section 1's
    distinct gaits (the sample the rule was chosen on; physics saved in docs/reality/points.json),
    then held out: robots and gaits it was not chosen on. Each robot of the robustness variants
    (healthy and with leg 0 disabled) and of the damage catalogue, plus the nominal eight-legged
    one, is calibrated; both rules score new random gaits (another seed than section 1's) and the
    references on that measurement, and physics walks them. With `bins`, gaitd's model version 5
    (`gaitd evaluate --model v5`, the `moving` reading) scores them too, and each held-out robot
    keeps its gaits with what physics measured (`points`), so a later model can be ranked on them
    without walking them again."""
    from .contacts import transit_trace

    def moving(gait: Gait, caps: str | None) -> tuple[float, float]:
        assert bins is not None
        result = _evaluate(bins, gait, "v5", caps)
        return float(result["fitness"]), float(result["turn"])

    reference = load_reference_model(repo)
    saved = reference_ranking(repo)
    in_sample: dict[str, Any] = {}
    for legs in (6, 8):
        defaults = nominal_capabilities(legs)
        rows = saved[str(legs)]["points"]
        for row in rows:
            gait = parse_json(json.dumps(row["gait"]))
            walk = transit_trace(list(gait.activations(MOVES)), defaults)
            row["transit"], row["transit_turn"] = walk.forward, walk.turn
            walk = transit_trace(list(gait.activations(MOVES)), defaults, rule="elastic")
            row["elastic"], row["elastic_turn"] = walk.forward, walk.turn
            if bins is not None:
                row["moving"], row["moving_turn"] = moving(gait, None)
        in_sample[str(legs)] = _rule_figures(rows)
        log(f"in sample, {legs} legs: {in_sample[str(legs)]}")
    robots: list[tuple[int, str, list[str], dict[str, float]]] = [
        (6, f"{label}, {'leg 0 disabled' if damage else 'healthy'}", damage, changes)
        for label, changes in VARIANTS
        for damage in ([], ["leg=0,lift=frozen"])
    ]
    robots += [(legs, label, damage, {}) for legs, label, damage in CATALOGUE]
    robots.append((8, "eight legs, nominal", [], {}))
    held_out = []
    for index, (legs, label, damage, changes) in enumerate(robots):
        use_variant(changes)
        measured = calibrate(legs, parse_damages(damage, legs))
        caps = reference.parse_capabilities(capability_toml(legs, measured), legs)
        caps_path = None
        if bins is not None:
            caps_path = bins.work / f"held-out-{index}.toml"
            caps_path.write_text(capability_toml(legs, measured))
        gaits = random_gaits(legs, n_random, RANDOM_SEED + 1000 * (index + 1))
        gaits += list(reference_gaits(legs).values())
        outcomes = physics.run(legs, gaits, damage, changes)
        rows = []
        for gait, outcome in zip(gaits, outcomes, strict=True):
            model_gait = reference.Gait(legs, list(gait.start), list(gait.iterative))
            v2 = reference.evaluate(model_gait, caps, MOVES, model="v2")
            walk = transit_trace(list(gait.activations(MOVES)), measured)
            loaded = transit_trace(list(gait.activations(MOVES)), measured, rule="elastic")
            row = {
                "model": float(v2["fitness"]),
                "turn": float(v2["turn"]),
                "transit": walk.forward,
                "transit_turn": walk.turn,
                "elastic": loaded.forward,
                "elastic_turn": loaded.turn,
                "mm_s": mm_s(outcome),
                "heading_deg": float(outcome["heading_deg"]),
            }
            if caps_path is not None:
                row["moving"], row["moving_turn"] = moving(gait, str(caps_path))
            rows.append(row)
        figures = {"legs": legs, "robot": label, "damage": damage, "changes": changes}
        figures.update(_rule_figures(rows))
        if bins is not None:
            figures["points"] = [
                {
                    "gait": json.loads(gait.to_json()),
                    "mm_s": row["mm_s"],
                    "heading_deg": row["heading_deg"],
                }
                for gait, row in zip(gaits, rows, strict=True)
            ]
        log(f"held out: {figures}")
        held_out.append(figures)
    use_variant({})
    return {"in_sample": in_sample, "held_out": held_out}


def rescore(bins: Binaries, repo: Path, log: Log, model: str) -> dict[str, Any]:
    """gaitd's `model` ranked against physics on the gaits `--part transit` walked, without
    walking them again: section 1's gaits (docs/reality/points.json) and every held-out robot's
    `points` in docs/reality/judge-transit.json, each robot calibrated again (the same
    measurement, so the same capabilities) and every gait scored by `gaitd evaluate --model`."""
    saved = json.loads((repo / "docs/reality/judge-transit.json").read_text())

    def figures(rows: list[dict[str, Any]]) -> dict[str, Any]:
        top = _top_tenth(rows)
        return {
            "gaits": len(rows),
            "all": _rho(rows, "model", "mm_s"),
            "top": _rho(top, "model", "mm_s"),
            "heading": _rho(rows, "turn", "heading_deg"),
        }

    def scored(gait: Gait, caps: str | None, point: dict[str, Any]) -> dict[str, Any]:
        result = _evaluate(bins, gait, model, caps)
        return {
            "model": float(result["fitness"]),
            "turn": float(result["turn"]),
            "mm_s": point["mm_s"],
            "heading_deg": point["heading_deg"],
        }

    in_sample = {}
    for legs in (6, 8):
        rows = [
            scored(gait, None, {"mm_s": p["speed_m_s"] * 1000, "heading_deg": p["heading_deg"]})
            for p, gait in section_one_gaits(repo, legs)
        ]
        in_sample[str(legs)] = figures(rows)
        log(f"in sample, {legs} legs: {in_sample[str(legs)]}")
    held_out = []
    for index, robot in enumerate(saved["held_out"]):
        use_variant(robot["changes"])
        legs = robot["legs"]
        measured = calibrate(legs, parse_damages(robot["damage"], legs))
        caps = bins.work / f"rescore-{index}.toml"
        caps.write_text(capability_toml(legs, measured))
        rows = [scored(parse_json(json.dumps(p["gait"])), str(caps), p) for p in robot["points"]]
        entry = {"legs": legs, "robot": robot["robot"], **figures(rows)}
        held_out.append(entry)
        log(f"held out: {entry}")
    use_variant({})
    return {"model": model, "in_sample": in_sample, "held_out": held_out}


# The search under the transit-plane rule: population, children per generation, generations per
# body plan (eight legs cost about three times as much per evaluation).
TRANSIT_POPULATION = 24
TRANSIT_GENERATIONS = {6: 60, 8: 40}


def _transit_search(
    caps: list[Any],
    seeds: list[Gait],
    generations: int,
    rng: random.Random,
    track_u: float | None = None,
) -> tuple[float, Gait]:
    """A plain evolutionary search with the transit-plane rule as fitness (its travel per move,
    or with `track_u` its travel along the initial heading, `TransitWalk.straight_forward`):
    truncation to the best `TRANSIT_POPULATION` distinct gaits, children by one-point crossover of
    the iterative sections (30 %) and mutation (bit flips, a word repeated, dropped or added to the
    start section)."""
    from .contacts import transit_trace

    legs = seeds[0].legs
    bits = 2 * legs

    def fitness(gait: Gait) -> float:
        walk = transit_trace(list(gait.activations(MOVES)), caps)
        return walk.forward if track_u is None else walk.straight_forward(MOVES, track_u)

    def mutate(gait: Gait) -> Gait:
        start, iterative = list(gait.start), list(gait.iterative)
        roll = rng.random()
        if roll < 0.6:
            for _ in range(rng.randint(1, 3)):
                section = iterative if (not start or rng.random() < 0.8) else start
                i = rng.randrange(len(section))
                section[i] ^= 1 << rng.randrange(bits)
        elif roll < 0.75 and len(iterative) < 8:
            i = rng.randrange(len(iterative))
            iterative.insert(i, iterative[i])
        elif roll < 0.85 and len(iterative) > 1:
            del iterative[rng.randrange(len(iterative))]
        elif roll < 0.93 and len(start) < 2:
            start.append(rng.randrange(1 << bits))
        elif start:
            del start[rng.randrange(len(start))]
        else:
            i = rng.randrange(len(iterative))
            iterative[i] ^= 1 << rng.randrange(bits)
        return Gait(legs, tuple(start), tuple(iterative))

    def cross(a: Gait, b: Gait) -> Gait:
        i, j = rng.randint(0, len(a.iterative)), rng.randint(0, len(b.iterative))
        iterative = (a.iterative[:i] + b.iterative[j:])[:8] or a.iterative
        return Gait(legs, a.start, iterative)

    population = sorted(((fitness(g), g) for g in seeds), key=lambda t: -t[0])
    population = population[:TRANSIT_POPULATION]
    half = TRANSIT_POPULATION // 2
    for _ in range(generations):
        children = []
        for _ in range(TRANSIT_POPULATION):
            parent = rng.choice(population[:half])[1]
            if rng.random() < 0.3:
                parent = cross(parent, rng.choice(population[:half])[1])
            children.append(mutate(parent))
        population += [(fitness(c), c) for c in children]
        population.sort(key=lambda t: -t[0])
        distinct: dict[tuple[Any, Any], tuple[float, Gait]] = {}
        for f, g in population:
            distinct.setdefault((g.start, g.iterative), (f, g))
        population = list(distinct.values())[:TRANSIT_POPULATION]
    return population[0]


def _transit_seeds(saved_damages: list[dict[str, Any]], legs: int) -> list[Gait]:
    """The searches' seeds: the references, 40 random gaits (not section 1's) and version 2's
    witnesses on every robot of the damage table."""
    seeds = list(reference_gaits(legs).values()) + random_gaits(legs, 40, RANDOM_SEED + 5000)
    seeds += [
        parse_json(json.dumps(w["gait"]))
        for case in saved_damages
        if case["legs"] == legs
        for w in case["witnesses"]
    ]
    return seeds


def _adapt(
    legs: int,
    damage: list[str],
    measured: list[Any],
    seeds: list[Gait],
    unadapted: Gait,
    saved_case: dict[str, Any],
    search: Callable[[list[Any], list[Gait]], tuple[float, Gait]],
) -> tuple[Gait, dict[str, Any]]:
    """One robot: the search on its measured model (seeded also with version 2's witnesses on it
    and the unadapted gait), and both gaits walked on it, with version 2's figures beside."""
    from .evaluate import Evaluator

    witnesses = [parse_json(json.dumps(w["gait"])) for w in saved_case["witnesses"]]
    fit, adapted = search(measured, seeds + witnesses + [unadapted])
    robot = Evaluator(legs, parse_damages(damage, legs))
    walked, before = robot.run(adapted), robot.run(unadapted)
    return adapted, {
        "damage": damage,
        "transit": fit,
        "gait": json.loads(adapted.to_json()),
        "adapted_mm_s": walked.speed_m_s * 1000,
        "adapted_heading_deg": walked.heading_deg,
        "unadapted_mm_s": before.speed_m_s * 1000,
        "unadapted_heading_deg": before.heading_deg,
        "v2_adapted_mm_s": max(w["mm_s"] for w in saved_case["witnesses"]),
        "v2_unadapted_mm_s": saved_case["unadapted_mm_s"],
    }


def track_width_u(legs: int) -> float:
    """How far apart across the body the feet sit, in model units: the robot's geometry, as a
    tape measure would give it (docs/reality.md's parameter table)."""
    p = parameters(legs)
    return (p.body_width + 2 * p.hip_to_foot_lateral) / METRES_PER_UNIT


def transit_adaptation(repo: Path, log: Log, straight: bool = False) -> list[dict[str, Any]]:
    """Would a model with the transit-plane rule adapt? Per body plan: search the healthy robot's
    nominal model (the *unadapted* gait, what the daemon would stream before a measurement), then
    per damage of the catalogue the damaged robot's calibrated model (*adapted*), seeded from the
    references, random gaits, version 2's witnesses and the unadapted gait; physics walks both on
    the damaged robot. Version 2's figures from docs/reality/judge-damages.json stand beside.
    With `straight`, every search scores the travel along the initial heading instead (the
    turning push turning the robot by `turn / track_width_u` radians)."""
    from .contacts import transit_trace
    from .evaluate import Evaluator

    saved = json.loads((repo / "docs/reality/judge-damages.json").read_text())
    rows: list[dict[str, Any]] = []
    for legs in (6, 8):
        rng = random.Random(legs)
        generations = TRANSIT_GENERATIONS[legs]
        track = track_width_u(legs) if straight else None

        def search(caps: list[Any], seeds: list[Gait]) -> tuple[float, Gait]:
            return _transit_search(caps, seeds, generations, rng, track)  # noqa: B023

        def predicted_heading_deg(gait: Gait, caps: list[Any]) -> float:
            walk = transit_trace(list(gait.activations(MOVES)), caps)
            return math.degrees(walk.turn / track_width_u(gait.legs))

        seeds = _transit_seeds(saved, legs)
        healthy_fit, unadapted = search(nominal_capabilities(legs), seeds)
        healthy = Evaluator(legs).run(unadapted)
        rows.append(
            {
                "legs": legs,
                "label": "healthy",
                "transit": healthy_fit,
                "gait": json.loads(unadapted.to_json()),
                "mm_s": healthy.speed_m_s * 1000,
                "heading_deg": healthy.heading_deg,
                "predicted_heading_deg": predicted_heading_deg(
                    unadapted, nominal_capabilities(legs)
                ),
            }
        )
        log(f"{legs} legs healthy: {rows[-1]}")
        for plan, label, damage in CATALOGUE:
            if plan != legs:
                continue
            measured = calibrate(legs, parse_damages(damage, legs))
            case = next(c for c in saved if c["label"] == label)
            adapted, row = _adapt(legs, damage, measured, seeds, unadapted, case, search)
            row.update(
                legs=legs,
                label=label,
                unadapted_transit=transit_trace(
                    list(unadapted.activations(MOVES)), measured
                ).forward,
                adapted_predicted_heading_deg=predicted_heading_deg(adapted, measured),
            )
            rows.append(row)
            log(f"{legs} legs, {label}: {rows[-1]}")
    return rows


def transit_robustness(repo: Path, log: Log) -> list[dict[str, Any]]:
    """`transit_adaptation` over the robustness table's robots: the unadapted gait is the
    transit rule's best on the nominal six-legged model (the same search as there), the adapted
    one its best on each variant's calibrated model, healthy and with leg 0 disabled; physics
    walks both on the variant. Version 2's figures from docs/reality/judge-robustness.json stand
    beside."""
    saved = json.loads((repo / "docs/reality/judge-robustness.json").read_text())
    legs = 6
    rng = random.Random(legs)
    generations = TRANSIT_GENERATIONS[legs]

    def search(caps: list[Any], seeds: list[Gait]) -> tuple[float, Gait]:
        return _transit_search(caps, seeds, generations, rng)

    damages_saved = json.loads((repo / "docs/reality/judge-damages.json").read_text())
    seeds = _transit_seeds(damages_saved, legs)
    _, unadapted = search(nominal_capabilities(legs), seeds)
    rows: list[dict[str, Any]] = []
    for label, changes in VARIANTS:
        for damage in ([], ["leg=0,lift=frozen"]):
            use_variant(changes)
            measured = calibrate(legs, parse_damages(damage, legs))
            case = next(c for c in saved if c["label"] == label and c["damage"] == damage)
            _, row = _adapt(legs, damage, measured, seeds, unadapted, case, search)
            row.update(
                label=label,
                changes=changes,
                v2_search_best_mm_s=case["search_best_mm_s"],
            )
            rows.append(row)
            log(f"{label}, {damage or 'healthy'}: {rows[-1]}")
    use_variant({})
    return rows


# gaitd's own search on model version 3, 4, 5 or 6: `gaitd evolve` with its default CGA (2000
# generations of 64), seeds 1-4; the winner is the best model fitness over the runs (the first on
# a tie).
TRANSIT_MODEL_RUNS = 4


def _transit_evolve(
    bins: Binaries,
    legs: int,
    measured: list[Any] | None,
    seed: int = 1,
    runs: int = TRANSIT_MODEL_RUNS,
    model: str = "v3",
) -> tuple[float, Gait]:
    """gaitd's CGA on model version 3 (or `model`) for the nominal (None) or a measured robot."""
    args = [bins.gaitd, "evolve", "--legs", str(legs), "--model", model, "--json"]
    args += ["--seed", str(seed), "--runs", str(runs), "--jobs", "2"]
    if measured is not None:
        path = bins.work / "measured.toml"
        path.write_text(capability_toml(legs, measured))
        args += ["--capabilities", str(path)]
    winner = json.loads(bins.run(*args))["winner"]
    return float(winner["fitness"]), parse_json(json.dumps(winner["gait"]))


def transit_model(bins: Binaries, repo: Path, log: Log, model: str = "v3") -> dict[str, Any]:
    """gaitd's model version 3 (docs/model.md section 14; or, with `model` "v4", "v5" or "v6",
    version 4, 5 or 6, sections 15 to 17) against the physics robot: its fitness (`gaitd evaluate
    --model v3`) ranking section 1's gaits, and gaitd's CGA on it adapting to
    each damage of the catalogue and on each physics variant (healthy and with leg 0 disabled):
    the adapted gait (the CGA on the damaged robot's calibrated model) against the unadapted one
    (the CGA on the nominal healthy model), both walked on the damaged robot. Earlier figures
    (version 2's witnesses and direct physics search, the transit search) stand beside."""
    from .evaluate import Evaluator

    ranking_rows: dict[str, Any] = {}
    for legs in (6, 8):
        rows = []
        for point, gait in section_one_gaits(repo, legs):
            result = _evaluate(bins, gait, model)
            rows.append(
                {
                    "model": float(result["fitness"]),
                    "turn": float(result["turn"]),
                    "mm_s": point["speed_m_s"] * 1000,
                    "heading_deg": point["heading_deg"],
                }
            )
        top = _top_tenth(rows)
        ranking_rows[str(legs)] = {
            "gaits": len(rows),
            "all": _rho(rows, "model", "mm_s"),
            "top": _rho(top, "model", "mm_s"),
            "heading": _rho(rows, "turn", "heading_deg"),
        }
        log(f"{legs} legs ranking: {ranking_rows[str(legs)]}")

    damages_saved = json.loads((repo / "docs/reality/judge-damages.json").read_text())
    transit_saved = json.loads((repo / "docs/reality/judge-transit-adaptation.json").read_text())
    robust_saved = json.loads((repo / "docs/reality/judge-robustness.json").read_text())
    transit_robust = json.loads((repo / "docs/reality/judge-transit-robustness.json").read_text())

    def walk(legs: int, damage: list[str], gaits: list[Gait]) -> list[Any]:
        robot = Evaluator(legs, parse_damages(damage, legs))
        return [robot.run(gait) for gait in gaits]

    def row(legs: int, damage: list[str], unadapted: Gait, measured: list[Any]) -> dict[str, Any]:
        fitness, adapted = _transit_evolve(bins, legs, measured, model=model)
        after, before = walk(legs, damage, [adapted, unadapted])
        return {
            "legs": legs,
            "damage": damage,
            model: fitness,
            "gait": json.loads(adapted.to_json()),
            "adapted_mm_s": after.speed_m_s * 1000,
            "adapted_heading_deg": after.heading_deg,
            "unadapted_mm_s": before.speed_m_s * 1000,
            "unadapted_heading_deg": before.heading_deg,
        }

    adaptation: list[dict[str, Any]] = []
    unadapted_by_legs: dict[int, Gait] = {}
    for legs in (6, 8):
        fitness, unadapted = _transit_evolve(bins, legs, None, model=model)
        unadapted_by_legs[legs] = unadapted
        (healthy,) = walk(legs, [], [unadapted])
        transit_healthy = next(
            r for r in transit_saved if r["legs"] == legs and r["label"] == "healthy"
        )
        adaptation.append(
            {
                "legs": legs,
                "label": "healthy",
                model: fitness,
                "gait": json.loads(unadapted.to_json()),
                "mm_s": healthy.speed_m_s * 1000,
                "heading_deg": healthy.heading_deg,
                "transit_search_mm_s": transit_healthy["mm_s"],
            }
        )
        log(f"{legs} legs healthy: {adaptation[-1]}")
        for plan, label, damage in CATALOGUE:
            if plan != legs:
                continue
            measured = calibrate(legs, parse_damages(damage, legs))
            case = next(c for c in damages_saved if c["label"] == label)
            transit_case = next(r for r in transit_saved if r.get("label") == label)
            entry = row(legs, damage, unadapted, measured)
            entry.update(
                label=label,
                v2_adapted_mm_s=max(w["mm_s"] for w in case["witnesses"]),
                v2_search_mm_s=case["search_best_mm_s"],
                transit_adapted_mm_s=transit_case["adapted_mm_s"],
            )
            adaptation.append(entry)
            log(f"{legs} legs, {label}: {entry}")

    # The winners of single seeds on the nominal healthy model: equal model fitness (the bound),
    # and what physics and the model's turning push say of them.
    ties: list[dict[str, Any]] = []
    for legs in (6, 8):
        for seed in range(1, 9):
            fitness, gait = _transit_evolve(bins, legs, None, seed, 1, model)
            (walked,) = walk(legs, [], [gait])
            ties.append(
                {
                    "legs": legs,
                    "seed": seed,
                    model: fitness,
                    "turn": float(_evaluate(bins, gait, model)["turn"]),
                    "mm_s": walked.speed_m_s * 1000,
                    "heading_deg": walked.heading_deg,
                    "gait": json.loads(gait.to_json()),
                }
            )
            log(f"tie {legs} legs seed {seed}: {ties[-1]}")

    robustness_rows: list[dict[str, Any]] = []
    for label, changes in VARIANTS:
        for damage in ([], ["leg=0,lift=frozen"]):
            use_variant(changes)
            measured = calibrate(6, parse_damages(damage, 6))
            case = next(c for c in robust_saved if c["label"] == label and c["damage"] == damage)
            transit_case = next(
                r for r in transit_robust if r["label"] == label and r["damage"] == damage
            )
            entry = row(6, damage, unadapted_by_legs[6], measured)
            entry.update(
                label=label,
                changes=changes,
                v2_search_mm_s=case["search_best_mm_s"],
                transit_adapted_mm_s=transit_case["adapted_mm_s"],
            )
            robustness_rows.append(entry)
            log(f"{label}, {damage or 'healthy'}: {entry}")
    use_variant({})
    return {
        "ranking": ranking_rows,
        "adaptation": adaptation,
        "ties": ties,
        "robustness": robustness_rows,
    }


def turning_forms(repo: Path, weight: float = 0.062) -> dict[str, Any]:
    """How a turning deduction on the transit plane's travel ranks section 1's gaits against
    physics distance (docs/reality.md, "Model version 3 in gaitd"): the travel alone, less
    `weight` x the sum of each move's |push difference|, and less `weight` x |the net push over
    the walk|; all gaits and the top tenth. No binary, no physics run: the saved speeds."""
    from fractions import Fraction

    from .contacts import transit_moves

    out: dict[str, Any] = {}
    for legs in (6, 8):
        caps = nominal_capabilities(legs)
        rows = []
        for point, gait in section_one_gaits(repo, legs):
            words = list(gait.activations(MOVES))
            travel, per_move, net = Fraction(0), Fraction(0), Fraction(0)
            for moved, push in transit_moves(words, caps):
                travel, per_move, net = travel + moved, per_move + abs(push), net + push
            averaged = sum(moved for moved, _ in transit_moves(words, caps, rule="avg"))
            rows.append(
                {
                    "travel": float(travel) / MOVES,
                    "avg_travel": float(averaged) / MOVES,
                    "per_move": float(travel - Fraction(weight) * per_move) / MOVES,
                    "net": float(travel - Fraction(weight) * abs(net)) / MOVES,
                    "mm_s": point["speed_m_s"] * 1000,
                }
            )
        figures: dict[str, Any] = {"gaits": len(rows)}
        for form in ("travel", "per_move", "net", "avg_travel"):
            top = sorted(rows, key=lambda r: -r[form])[: max(5, math.ceil(len(rows) / 10))]  # noqa: B023
            figures[form] = [_rho(rows, form, "mm_s"), _rho(top, form, "mm_s")]
        out[str(legs)] = figures
    # The `ties` of `--part v3` (docs/reality/judge-v3.json): each winner under both readings.
    saved = repo / "docs/reality/judge-v3.json"
    if saved.exists():
        out["ties"] = [
            {
                "legs": tie["legs"],
                "seed": tie["seed"],
                "mm_s": tie["mm_s"],
                # Physics speed in model units per 100 ms move.
                "u_per_move": tie["mm_s"] / 1000 * 0.1 / METRES_PER_UNIT,
                **{
                    rule: float(
                        sum(
                            moved
                            for moved, _ in transit_moves(
                                list(parse_json(json.dumps(tie["gait"])).activations(MOVES)),
                                nominal_capabilities(tie["legs"]),
                                rule=rule,
                            )
                        )
                    )
                    / MOVES
                    for rule in ("inter", "avg")
                },
            }
            for tie in json.loads(saved.read_text())["ties"]
        ]
    return out


def _rule_figures(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Spearman of each rule against physics, over all gaits and over each rule's own top tenth."""
    out: dict[str, Any] = {"gaits": len(rows)}
    for rule in ("model", "transit", "elastic", "moving"):
        if rule not in rows[0]:
            continue
        top = sorted(rows, key=lambda r: -r[rule])[: max(5, math.ceil(len(rows) / 10))]
        name = "v2" if rule == "model" else rule
        out[f"{name}_all"] = _rho(rows, rule, "mm_s")
        out[f"{name}_top"] = _rho(top, rule, "mm_s")
    # The turning pushes against the heading physics measured.
    out["v2_heading"] = _rho(rows, "turn", "heading_deg")
    out["transit_heading"] = _rho(rows, "transit_turn", "heading_deg")
    for rule in ("elastic", "moving"):
        if f"{rule}_turn" in rows[0]:
            out[f"{rule}_heading"] = _rho(rows, f"{rule}_turn", "heading_deg")
    return out


def _phase_rows(bins: Binaries, physics: Physics) -> list[list[float]]:
    rows = []
    for legs, group in ((6, [1, 2, 5]), (8, [0, 3, 4, 7])):
        base = alternating(legs, group)
        a, b = base.iterative[0], base.iterative[2]
        gaits = [Gait(legs, (), (a,) * k + (b,) * k) for k in (1, 2, 3, 4)]
        for k, gait, o in zip((1, 2, 3, 4), gaits, physics.run(legs, gaits), strict=True):
            rows.append(
                [
                    legs,
                    k,
                    float(_evaluate(bins, gait, "paper")["fitness"]),
                    float(_evaluate(bins, gait, "v2")["fitness"]),
                    mm_s(o),
                ]
            )
    return rows


def compliance_ranking(repo: Path, log: Log, jobs: int = 1) -> dict[str, Any]:
    """The `compliant` reading (contacts.COMPLIANCE_U) against `moving` (version 5's reading),
    both in Python: each ranked against physics on section 1's gaits (nominal capabilities) and
    on every held-out robot's `points` of docs/reality/judge-transit.json (each robot calibrated
    anew, as `--part rescore` does), over all gaits and the reading's own top tenth, and its
    turning push against the heading physics measured."""
    from concurrent.futures import ProcessPoolExecutor

    from .contacts import COMPLIANCE_U

    rows = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for row in pool.map(_compliance_robot, _reading_jobs(repo)):
            log(f"{row['legs']} legs, {row['robot']}: {row}")
            rows.append(row)
    return {"compliance_u": float(COMPLIANCE_U), "rows": rows}


def _reading_jobs(repo: Path) -> list[tuple[Any, ...]]:
    """The robots a Python reading is ranked on (`--part compliance`, `--part sprung`): section
    1's gaits on the nominal robot of each body plan, then every held-out robot's saved `points`
    of docs/reality/judge-transit.json, to be calibrated anew. Each job is `(legs, label, damage,
    changes, calibrated, points)`."""
    saved = json.loads((repo / "docs/reality/judge-transit.json").read_text())
    jobs: list[tuple[Any, ...]] = [
        (
            legs,
            "section 1",
            [],
            {},
            False,
            [_section_one_point(p, g) for p, g in section_one_gaits(repo, legs)],
        )
        for legs in (6, 8)
    ]
    jobs += [
        (r["legs"], r["robot"], r["damage"], r["changes"], True, r["points"])
        for r in saved["held_out"]
    ]
    return jobs


def _section_one_point(point: dict[str, Any], gait: Gait) -> dict[str, Any]:
    return {
        "gait": json.loads(gait.to_json()),
        "mm_s": point["speed_m_s"] * 1000,
        "heading_deg": point["heading_deg"],
    }


def _compliance_robot(job: tuple[Any, ...]) -> dict[str, Any]:
    from .contacts import transit_trace

    legs, label, damage, changes, calibrated, points = job
    use_variant(changes)
    caps = (
        calibrate(legs, parse_damages(damage, legs)) if calibrated else nominal_capabilities(legs)
    )
    out: dict[str, Any] = {"legs": legs, "robot": label, "gaits": len(points)}
    for rule in ("moving", "compliant"):
        rows = []
        for point in points:
            words = list(parse_json(json.dumps(point["gait"])).activations(MOVES))
            walk = transit_trace(words, caps, rule=rule)
            rows.append(
                {
                    "model": walk.forward,
                    "turn": walk.turn,
                    "mm_s": point["mm_s"],
                    "heading_deg": point["heading_deg"],
                }
            )
        out[rule] = {
            "all": _rho(rows, "model", "mm_s"),
            "top": _rho(_top_tenth(rows), "model", "mm_s"),
            "heading": _rho(rows, "turn", "heading_deg"),
        }
    use_variant({})
    return out


def sprung_ranking(repo: Path, log: Log, jobs: int = 1) -> dict[str, Any]:
    """The `sprung` reading against `moving` (version 5's reading), both in Python, as `--part
    compliance` ranks `compliant`: on section 1's gaits (nominal capabilities) and on every
    held-out robot's `points` of docs/reality/judge-transit.json (each robot calibrated anew),
    over all gaits, the reading's own top tenth, and its turning push against the heading; and
    both readings *straightened* (`moving_straight`, `sprung_straight`: the forward times version
    6's factor of the walk's turn, `_sprung_figures`), with no new parameter. Each
    robot's spring compliance is measured on that robot (`calibrate.measure_spring`, the variant
    and damage as walked), one bench reading, never chosen by the ranking; section 1's robots
    are also measured on a tripod (six legs) or a four-foot stance (eight), to show how linear
    the springs are. `summary` gathers the figures docs/reality.md tabulates."""
    from concurrent.futures import ProcessPoolExecutor

    rows = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for row in pool.map(_sprung_robot, _reading_jobs(repo)):
            log(f"{row['legs']} legs, {row['robot']}: s = {row['spring_u']} u, {row}")
            rows.append(row)
    return {"rows": rows, "summary": _sprung_summary(rows)}


# The stances section 1's robots are also measured on (`sprung_ranking`): the feet lifted.
SPRING_CHECK_LIFTED = {6: (1, 2, 5), 8: (1, 2, 5, 6)}


def _sprung_robot(job: tuple[Any, ...]) -> dict[str, Any]:
    from . import contacts
    from .calibrate import measure_spring

    legs, label, damage, changes, calibrated, points = job
    use_variant(changes)
    damages = parse_damages(damage, legs)
    spring = measure_spring(legs, damages)
    spring_u = contacts.quanta(spring.spring_u)
    caps = calibrate(legs, damages) if calibrated else nominal_capabilities(legs)
    out: dict[str, Any] = {
        "legs": legs,
        "robot": label,
        "gaits": len(points),
        "spring_u": float(spring_u),
        "spring": spring.as_dict(),
    }
    if not calibrated:
        out["spring_check"] = measure_spring(legs, damages, SPRING_CHECK_LIFTED[legs]).as_dict()
    unheld = len(contacts.UNHELD)
    track_u = track_width_u(legs)
    out["walks"] = {}
    for rule in ("moving", "sprung"):
        walks = [
            contacts.transit_trace(
                list(parse_json(json.dumps(point["gait"])).activations(MOVES)),
                caps,
                rule=rule,
                spring_u=spring_u if rule == "sprung" else None,
            )
            for point in points
        ]
        # Each gait's (forward, turn), so the figures can be recomputed offline.
        out["walks"][rule] = [[w.forward, w.turn] for w in walks]
        out.update(_sprung_figures(rule, walks, points, track_u))
    # Part states (distinct, this robot's new ones) where the springs held nothing and `sprung`
    # read the part as `moving` does.
    out["sprung_unheld_parts"] = len(contacts.UNHELD) - unheld
    use_variant({})
    return out


def _sprung_figures(
    rule: str, walks: list[Any], points: list[dict[str, Any]], track_u: float
) -> dict[str, dict[str, float]]:
    """One reading's figures on one robot's gaits (`walks`, its `TransitWalk`s, beside the
    physics `points`): the reading itself, and the reading *straightened* (`rule + "_straight"`:
    its forward times version 6's factor, `TransitWalk.straight_forward` over the track
    `track_u`, in exact `sin θ / θ`), each over all gaits, its own top tenth, and the turning
    push against the heading (the push is not changed by the factor)."""
    out = {}
    for name, fitness in (
        (rule, lambda w: w.forward),
        (f"{rule}_straight", lambda w: w.straight_forward(MOVES, track_u)),
    ):
        rows = [
            {
                "model": fitness(walk),
                "turn": walk.turn,
                "mm_s": point["mm_s"],
                "heading_deg": point["heading_deg"],
            }
            for walk, point in zip(walks, points, strict=True)
        ]
        out[name] = {
            "all": _rho(rows, "model", "mm_s"),
            "top": _rho(_top_tenth(rows), "model", "mm_s"),
            "heading": _rho(rows, "turn", "heading_deg"),
        }
    return out


# The readings `--part sprung` ranks, and the pairs it compares (first better or worse than second).
SPRUNG_RULES = ("moving", "sprung", "moving_straight", "sprung_straight")
SPRUNG_PAIRS = (
    ("sprung", "moving"),
    ("moving_straight", "moving"),
    ("sprung_straight", "moving"),
    ("sprung", "moving_straight"),
    ("sprung_straight", "moving_straight"),
    ("sprung_straight", "sprung"),
)


def _sprung_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of docs/reality.md's sprung table: section 1 per body plan; held out, per
    reading of `SPRUNG_RULES`, how many robots meet the goals (>= 0.8 over all gaits, >= 0.6 in
    the top tenth) and the medians; and for each pair of `SPRUNG_PAIRS`, on how many robots the
    first ranks better or worse than the second."""
    section = {str(r["legs"]): r for r in rows if r["robot"] == "section 1"}
    held = [r for r in rows if r["robot"] != "section 1"]
    out: dict[str, Any] = {
        "in_sample": {
            legs: {rule: r[rule] for rule in SPRUNG_RULES} for legs, r in section.items()
        },
        "held_out": {"robots": len(held)},
        "spring_u": {f"{r['legs']} legs, {r['robot']}": r["spring_u"] for r in rows},
    }
    goals = {"all": 0.8, "top": 0.6, "heading": None}
    for rule in SPRUNG_RULES:
        figures: dict[str, Any] = {}
        for key, goal in goals.items():
            values = [r[rule][key] for r in held]
            figures[f"{key}_median"] = float(np.median(values))
            if goal is not None:
                figures[f"{key}_meets"] = sum(v >= goal for v in values)
        out["held_out"][rule] = figures
    for first, second in SPRUNG_PAIRS:
        out["held_out"][f"{first}_against_{second}"] = {
            key: {
                "better": sum(r[first][key] > r[second][key] for r in held),
                "worse": sum(r[first][key] < r[second][key] for r in held),
            }
            for key in goals
        }
    return out


# `--part tenths`: how long the physics robot takes to move its weight onto the next feet, and
# where in a move it turns, for version 6's single-seed winners on every physics variant.
TENTH_PROFILE = 5


def move_tenths(repo: Path, log: Log) -> dict[str, Any]:
    """Version 6's single-seed winners (docs/reality/judge-v6.json's `ties`) walked in tenths on
    the healthy robot of every physics variant. Per robot: `leaving`, for tenths 0 to 4 of a
    move, the mean share of the load still on the feet the body has left by the move's middle
    (share below 0.05 at tenth 5; the statics of the transit plane put 0 on them from the move's
    start); `early_yaw`, the share of the moves' summed |yaw| that falls in their first three
    tenths (0.3 if turning were spread evenly); and the winners' headings."""
    from .evaluate import Evaluator

    winners = json.loads((repo / "docs/reality/judge-v6.json").read_text())["ties"]
    rows: list[dict[str, Any]] = []
    for label, changes in VARIANTS:
        use_variant(changes)
        for legs in (6, 8):
            robot = Evaluator(legs)
            leaving = [0.0] * TENTH_PROFILE
            moves_seen = 0
            early = late = 0.0
            headings = []
            for winner in (w for w in winners if w["legs"] == legs):
                outcome, moves = robot.run_in_tenths(parse_json(json.dumps(winner["gait"])))
                headings.append(outcome.heading_deg)
                for move in moves:
                    gone = [leg for leg, share in enumerate(move[5].shares) if share < 0.05]
                    for k in range(TENTH_PROFILE):
                        leaving[k] += sum(move[k].shares[leg] for leg in gone)
                    moves_seen += 1
                    early += abs(sum(tenth.yaw_deg for tenth in move[:3]))
                    late += abs(sum(tenth.yaw_deg for tenth in move[3:]))
            row = {
                "label": label,
                "changes": changes,
                "legs": legs,
                "leaving": [value / moves_seen for value in leaving],
                "early_yaw": early / (early + late) if early + late > 0 else 0.0,
                "headings_deg": headings,
            }
            log(f"{label}, {legs} legs: {row}")
            rows.append(row)
    use_variant({})
    return {"rows": rows}


def _to_stderr(message: str) -> None:
    """Every part's progress log."""
    print(message, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gaitd_physics.judge", description=__doc__)
    parser.add_argument(
        "--part",
        choices=[
            "ranking",
            "reference-ranking",
            "contacts",
            "transit",
            "transit-adaptation",
            "transit-adaptation-straight",
            "transit-robustness",
            "v3",
            "v4",
            "v5",
            "v6",
            "rescore",
            "v3-turning",
            "v3-ties",
            "damages",
            "robustness",
            "phases",
            "tenths",
            "compliance",
            "sprung",
        ],
        required=True,
    )
    parser.add_argument("--repo", default=".")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--winners", type=int, default=10)
    parser.add_argument("--random", type=int, default=30)
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--out", required=True)
    parser.add_argument("--model", default="v5", help="the model `--part rescore` scores")
    args = parser.parse_args(argv)
    repo = Path(args.repo).resolve()
    if args.part == "v3-turning":
        Path(args.out).write_text(json.dumps(turning_forms(repo), indent=1))
        return 0
    if args.part == "v3-ties":
        from .contacts import tie_loads

        Path(args.out).write_text(json.dumps(tie_loads(repo, _to_stderr), indent=1))
        return 0
    if args.part == "reference-ranking":
        Path(args.out).write_text(json.dumps(reference_ranking(repo), indent=1))
        return 0
    if args.part in ("transit-adaptation", "transit-adaptation-straight", "transit-robustness"):
        if args.part == "transit-robustness":
            rows = transit_robustness(repo, _to_stderr)
        else:
            rows = transit_adaptation(repo, _to_stderr, args.part.endswith("straight"))
        Path(args.out).write_text(json.dumps(rows, indent=1))
        return 0
    if args.part == "compliance":
        value = compliance_ranking(repo, _to_stderr, args.jobs)
        Path(args.out).write_text(json.dumps(value, indent=1))
        return 0
    if args.part == "sprung":
        value = sprung_ranking(repo, _to_stderr, args.jobs)
        Path(args.out).write_text(json.dumps(value, indent=1))
        return 0
    if args.part == "tenths":
        Path(args.out).write_text(json.dumps(move_tenths(repo, _to_stderr), indent=1))
        return 0
    if args.part == "contacts":
        from .contacts import report as contacts_report

        Path(args.out).write_text(json.dumps(contacts_report(repo), indent=1))
        return 0

    log = _to_stderr
    with tempfile.TemporaryDirectory(prefix="gaitd-judge-") as work:
        bins = Binaries(
            str(repo / "target/release/gaitd"), str(repo / "target/release/gaitctl"), Path(work)
        )
        physics = Physics(args.jobs)
        if args.part == "ranking":
            value: Any = ranking(bins, physics, repo, args.winners, log)
        elif args.part == "damages":
            value = damages(bins, physics, args.random, args.generations, log)
        elif args.part == "robustness":
            value = robustness(bins, physics, args.random, args.generations, log)
        elif args.part == "transit":
            value = transit(repo, physics, args.random, log, bins)
        elif args.part in ("v3", "v4", "v5", "v6"):
            value = transit_model(bins, repo, log, args.part)
        elif args.part == "rescore":
            value = rescore(bins, repo, log, args.model)
        else:
            value = _phase_rows(bins, physics)
        physics.close()
    Path(args.out).write_text(json.dumps(value, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
