"""`pleura bench wire` runs end to end, and splits each round trip into one-way legs."""

from __future__ import annotations

import json
import re

import pytest

from services.bench import wire


def test_one_way_legs_are_the_medians_of_the_round_trips_seen_whole() -> None:
    # ping sent, echo arrival, pong sent, pong arrival (ns): legs of 100/10/90 µs and 120/30/70
    sent = {1: 0, 2: 1_000_000, 3: 2_000_000, 4: 3_000_000}
    echoes = {
        1: (100_000, 110_000),
        2: (1_120_000, 1_150_000),
        3: (2_100_000, 2_110_000),
        4: (3_100_000, 3_110_000),  # its pong never came back: not a whole round trip
    }
    arrived = {1: 200_000, 2: 1_220_000, 3: 2_200_000}
    assert wire.one_way_legs(sent, echoes, arrived) == pytest.approx((100.0, 10.0, 90.0))
    assert wire.one_way_legs(sent, {}, arrived) is None


@pytest.mark.slow
def test_wire_bench_reports_the_added_latency_and_legs_that_add_up(capsys) -> None:
    result = wire.run(seconds=2.0, port=17497)
    out = capsys.readouterr().out.strip().splitlines()
    assert json.loads(out[-1]) == result
    assert result["lost"] < 50  # (DROP QoS: a starved queue on a loaded machine may drop)
    legs = re.search(
        r"one-way legs .*: forward ([\d.]+) / ([\d.]+), echo ([\d.]+) / ([\d.]+), "
        r"back ([\d.]+) / ([\d.]+)",
        "\n".join(out),
    )
    assert legs is not None, out
    values = [float(v) for v in legs.groups()]
    raw, pleura = values[0::2], values[1::2]
    assert all(v > 0 for v in values)
    # Medians of the legs need not add up to the median round trip exactly, but nearly.
    assert sum(raw) == pytest.approx(result["raw_rtt_us_p50"], rel=0.3)
    assert sum(pleura) == pytest.approx(result["pleura_rtt_us_p50"], rel=0.3)
