"""Calibration: nominal on the healthy robot, the damaged leg flagged on a damaged one."""

import subprocess
import sys

import pytest

from gaitd_physics.calibrate import FIELDS, calibrate, capability_toml
from gaitd_physics.damage import parse_damages
from gaitd_physics.params import NOMINAL_CAPABILITIES


def test_healthy_robot_is_within_ten_percent_of_nominal():
    measured = calibrate(6)
    for caps in measured:
        for field in FIELDS:
            nominal = NOMINAL_CAPABILITIES[field]
            value = getattr(caps, field)
            if nominal == 0:
                assert abs(value) <= 0.1 * NOMINAL_CAPABILITIES["max_up"], (field, value)
            else:
                assert abs(value - nominal) <= 0.1 * nominal, (field, value)
        assert not caps.flagged()


@pytest.mark.parametrize(
    ("spec", "leg", "field", "expected"),
    [
        ("leg=3,lift=frozen", 3, "max_down", 10.0),
        ("leg=4,stroke=0.5", 4, "max_back", 10.0),
        ("leg=1,swing=dead", 1, "horizontal_rate", 0.0),
    ],
)
def test_damaged_leg_is_flagged_and_only_it(spec, leg, field, expected):
    measured = calibrate(6, parse_damages([spec], 6))
    assert [i for i, caps in enumerate(measured) if caps.flagged()] == [leg]
    assert getattr(measured[leg], field) == pytest.approx(expected, abs=1.0)


def test_calibration_is_deterministic_and_the_file_names_every_leg(tmp_path):
    damages = parse_damages(["leg=5,rate=0.5"], 8)
    first = calibrate(8, damages)
    assert calibrate(8, damages) == first
    text = capability_toml(8, first)
    assert text.count("[leg.") == 8 and "legs = 8" in text


def test_cli_writes_the_file(tmp_path):
    out = tmp_path / "caps.toml"
    result = subprocess.run(
        [sys.executable, "-m", "gaitd_physics", "calibrate", "--damage", "leg=0,lift=frozen"]
        + ["--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert '"flagged": [0]' in result.stdout
    text = out.read_text()
    assert "legs = 6" in text and "[leg.0]" in text and "max_down = 10.3" in text


def test_the_spring_compliance_is_the_robots_summed_sink():
    from gaitd_physics.calibrate import measure_spring

    healthy = measure_spring(6)
    # Standing still on all six feet, each pushed on and sunk, the contact's penetration most
    # of each sink and the lift servo's give the rest; s is the summed sink (0.1 u).
    assert healthy.carrying == 6 and healthy.speed < 1e-6
    assert sum(healthy.shares) == pytest.approx(1.0)
    assert all(
        sink > penetration > 0
        for sink, penetration in zip(healthy.sink_u, healthy.penetration_u, strict=True)
    )
    assert healthy.spring_u == pytest.approx(sum(healthy.sink_u), abs=0.05)
    # A disabled leg's foot hangs in the air: it carries and sinks nothing.
    disabled = measure_spring(6, parse_damages(["leg=0,lift=frozen"], 6))
    assert disabled.carrying == 5 and disabled.sink_u[0] == 0 and disabled.shares[0] == 0
    # On a tripod each foot sinks about twice as far, so the sum stays near s (linear springs):
    # within a fifth.
    tripod = measure_spring(6, lifted=(1, 2, 5))
    assert tripod.carrying == 3
    assert tripod.spring_u == pytest.approx(healthy.spring_u, rel=0.2)


def test_the_spring_compliance_is_measured_on_each_variant():
    from gaitd_physics.calibrate import measure_spring
    from gaitd_physics.report import use_variant

    # The physics variants are other robots: friction changes how far MuJoCo's contacts give
    # under the weight (the friction pyramid's regularisation), so its bench reading changes.
    try:
        use_variant({"friction": 1.2})
        grippy = measure_spring(6).spring_u
        use_variant({"friction": 0.4})
        slippy = measure_spring(6).spring_u
    finally:
        use_variant({})
    assert slippy < measure_spring(6).spring_u < grippy
