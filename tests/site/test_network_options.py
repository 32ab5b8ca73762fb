"""Flags and rules files of the injected network model: units, errors naming the flag."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from services.site.network_options import (
    add_network_arguments,
    parse_duration_ms,
    parse_percent,
    parse_probability,
    rules_from_args,
    rules_from_file,
)

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_network_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize(
    ("text", "ms"),
    [
        ("50ms", 50.0),
        ("0.25s", 250.0),
        ("500us", 0.5),
        ("7", 7.0),
        (" 1.5 ms ", 1.5),
        ("1e2ms", 100.0),
        ("0", 0.0),
    ],
)
def test_durations(text, ms):
    assert parse_duration_ms(text, "--delay") == pytest.approx(ms)


@pytest.mark.parametrize("text", ["-5ms", "fast", "5 min", "", "inf"])
def test_bad_duration_names_the_flag(text):
    with pytest.raises(ValueError, match="--jitter"):
        parse_duration_ms(text, "--jitter")


def test_percent_and_probability():
    assert parse_percent("1%", "--loss") == 1.0
    assert parse_percent("0.5", "--loss") == 0.5
    assert parse_probability("0.01", "--burst") == 0.01
    assert parse_probability("25%", "--burst") == 0.25
    with pytest.raises(ValueError, match="--loss"):
        parse_percent("150%", "--loss")
    with pytest.raises(ValueError, match="--burst"):
        parse_probability("1.5", "--burst")


def test_no_flags_no_rules():
    assert rules_from_args(parse()) == []


def test_flags_make_one_rule():
    (rule,) = rules_from_args(
        parse(
            "--delay",
            "50ms",
            "--jitter",
            "5ms",
            "--jitter-dist",
            "normal",
            "--loss",
            "1%",
            "--burst",
            "0.01,0.25",
            "--reorder",
        )
    )
    assert rule.key_expr == "pleura/**" and rule.direction == "in"
    assert rule.delay_ms == 50.0 and rule.jitter_ms == 5.0
    assert rule.jitter_distribution == "normal" and rule.preserve_order is False
    assert rule.loss_pct == 1.0
    assert rule.burst.p_good_bad == 0.01 and rule.burst.p_bad_good == 0.25
    assert rule.burst.loss_good == 0.0 and rule.burst.loss_bad == 1.0


def test_both_directions_and_keys():
    rules = rules_from_args(
        parse("--delay", "10", "--net-direction", "both", "--net-keys", "pleura/*/leader/cmd")
    )
    assert [(r.direction, r.key_expr) for r in rules] == [
        ("in", "pleura/*/leader/cmd"),
        ("out", "pleura/*/leader/cmd"),
    ]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--delay", "soon"], "--delay"),
        (["--loss", "x%"], "--loss"),
        (["--burst", "0.1"], "--burst"),
        (["--burst", "0.1,2"], "--burst"),
        (["--delay", "1ms", "--net-keys", "bad//key"], "--net-keys"),
    ],
)
def test_bad_flags_name_the_flag(argv, flag):
    with pytest.raises(ValueError, match=flag):
        rules_from_args(parse(*argv))


def test_example_rules_file_parses_and_flags_come_last():
    rules = rules_from_args(
        parse("--net-config", str(DEPLOY / "net-example.json5"), "--delay", "5ms")
    )
    assert len(rules) == 4
    cmd, us, rest, flags = rules
    assert cmd.key_expr == "pleura/*/leader/cmd" and cmd.jitter_distribution == "normal"
    assert cmd.loss_pct == 0.5 and cmd.preserve_order
    assert us.direction == "out" and us.burst.p_bad_good == 0.25
    assert rest.delay_ms == 50.0
    assert flags.delay_ms == 5.0 and flags.key_expr == "pleura/**"


def test_rules_file_errors_name_file_and_rule(tmp_path):
    bad = tmp_path / "bad.json5"
    bad.write_text('{rules: [{delay: "5ms"}, {delay: "5ms", colour: "red"}]}')
    with pytest.raises(ValueError, match=r"--net-config: .*bad.json5: rule 2: colour"):
        rules_from_file(bad)
    bad.write_text('[{delay: "5ms", delay_ms: 5}]')
    with pytest.raises(ValueError, match="rule 1: give delay or delay_ms"):
        rules_from_file(bad)
    bad.write_text("{rules: [")
    with pytest.raises(ValueError, match="not valid JSON5"):
        rules_from_file(bad)
    with pytest.raises(FileNotFoundError, match="--net-config"):
        rules_from_file(tmp_path / "missing.json5")


def test_rules_file_accepts_schema_fields_and_a_plain_list(tmp_path):
    path = tmp_path / "rules.json5"
    path.write_text(
        '[{key_expr: "pleura/**", direction: "out", delay_ms: 20, jitter_ms: 2,'
        ' preserve_order: false, burst: "1%,30%,0,0.8"}]'
    )
    (rule,) = rules_from_file(path)
    assert rule.direction == "out" and rule.delay_ms == 20 and not rule.preserve_order
    assert rule.burst.p_good_bad == 0.01 and rule.burst.loss_bad == 0.8
