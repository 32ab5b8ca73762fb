"""`pleura bench latency` runs end to end and measures the delay it asked for."""

from __future__ import annotations

import json

import pytest

from services.bench import latency


@pytest.mark.slow
def test_latency_bench_measures_the_requested_delays(capsys):
    result = latency.run(delays_ms=(0.0, 30.0), seconds_per_delay=1.0)
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(last)["max_abs_err_ms_p99"] == result["max_abs_err_ms_p99"]
    zero, thirty = result["per_delay"]
    assert zero["samples"] > 900 and thirty["samples"] > 900
    # (a loaded machine may starve Zenoh's REAL_TIME queue, which then drops: DROP QoS)
    assert zero["lost"] < 100 and thirty["lost"] < 100
    # Medians are robust on a shared machine; the strict p99 target is the benchmark's job.
    assert zero["measured_ms_p50"] < 1.0
    assert thirty["measured_ms_p50"] == pytest.approx(30.0, abs=0.5)
    assert result["delay_line"]["released"] > 900
