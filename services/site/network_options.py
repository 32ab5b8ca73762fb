"""Command-line flags and rules files for the injected network model.

`--delay 50ms --jitter 5ms --jitter-dist normal --loss 1% --burst 0.01,0.25 --reorder` make
one rule for the keys of `--net-keys` (default every pleura key) in `--net-direction`
(default `in`: what this site receives). `--net-config FILE.json5` adds per-key rules; its
rules come first, the flags' rule last, and the first rule matching a key wins.

Units: durations take us, ms or s (a bare number is ms); `--loss` is a percentage (`1%` or
`1`); burst probabilities are per message, fractions (`0.01`) or percentages (`1%`).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

import json5
import zenoh
from pydantic import ValidationError

from schemas.link_statistics import GilbertElliott, LatencyRule

_NUMBER = r"([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)"
_DURATION = re.compile(rf"^\s*{_NUMBER}\s*(us|µs|ms|s)?\s*$")
_PERCENT = re.compile(rf"^\s*{_NUMBER}\s*(%)?\s*$")
_UNIT_MS = {None: 1.0, "ms": 1.0, "s": 1000.0, "us": 1e-3, "µs": 1e-3}

NETWORK_FLAGS = ("delay", "jitter", "loss", "burst")


def parse_duration_ms(text: str | float, flag: str) -> float:
    """'50ms', '0.05s', '500us' or '50' (ms) -> milliseconds."""
    if isinstance(text, int | float):
        value = float(text)
    else:
        match = _DURATION.match(str(text))
        if match is None:
            raise ValueError(f"{flag}: {text!r} is not a duration (give e.g. 50ms, 0.05s, 500us)")
        value = float(match.group(1)) * _UNIT_MS[match.group(2)]
    if not value >= 0.0 or value == float("inf"):
        raise ValueError(f"{flag}: {text!r} must be a finite duration >= 0")
    return value


def parse_percent(text: str | float, flag: str) -> float:
    """'1%' or '1' -> 1.0 (percent), within 0-100."""
    if isinstance(text, int | float):
        value = float(text)
    else:
        match = _PERCENT.match(str(text))
        if match is None:
            raise ValueError(f"{flag}: {text!r} is not a percentage (give e.g. 1% or 0.5)")
        value = float(match.group(1))
    if not 0.0 <= value <= 100.0:
        raise ValueError(f"{flag}: {text!r} must lie between 0% and 100%")
    return value


def parse_probability(text: str | float, flag: str) -> float:
    """'0.01' or '1%' -> 0.01, within 0-1."""
    if isinstance(text, int | float):
        value = float(text)
    else:
        match = _PERCENT.match(str(text))
        if match is None:
            raise ValueError(f"{flag}: {text!r} is not a probability (give e.g. 0.01 or 1%)")
        value = float(match.group(1)) / (100.0 if match.group(2) else 1.0)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{flag}: {text!r} must lie between 0 and 1 (or 0% and 100%)")
    return value


def parse_burst(text: str | dict[str, Any], flag: str) -> GilbertElliott:
    """'P_GB,P_BG[,LOSS_GOOD,LOSS_BAD]' (or a mapping of those fields) -> GilbertElliott."""
    if isinstance(text, dict):
        try:
            return GilbertElliott(**text)
        except (ValidationError, TypeError) as exc:
            raise ValueError(f"{flag}: {exc}") from None
    parts = [p for p in str(text).split(",")]
    if len(parts) not in (2, 4):
        raise ValueError(
            f"{flag}: {text!r} must be P_GB,P_BG or P_GB,P_BG,LOSS_GOOD,LOSS_BAD "
            "(per-message probabilities, e.g. 0.01,0.25)"
        )
    names = ("p_good_bad", "p_bad_good", "loss_good", "loss_bad")
    values = {n: parse_probability(p, f"{flag} ({n})") for n, p in zip(names, parts, strict=False)}
    return GilbertElliott(**values)


def check_key_expr(key_expr: str, where: str) -> str:
    try:
        zenoh.KeyExpr(key_expr)
    except zenoh.ZError as exc:
        raise ValueError(f"{where}: {key_expr!r} is not a valid key expression ({exc})") from None
    return key_expr


def add_network_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group(
        "injected network", "delay, jitter and loss applied in pleura's transport layer"
    )
    group.add_argument("--delay", metavar="T", help="constant one-way delay, e.g. 50ms")
    group.add_argument(
        "--jitter", metavar="T", help="uniform: +-T around --delay; normal: sigma T (e.g. 5ms)"
    )
    group.add_argument(
        "--jitter-dist", choices=["uniform", "normal"], default=None, help="default uniform"
    )
    group.add_argument("--loss", metavar="P", help="Bernoulli loss, e.g. 1%%")
    group.add_argument(
        "--burst",
        metavar="P_GB,P_BG",
        help="Gilbert-Elliott burst loss: per-message good->bad and bad->good probabilities "
        "(optionally ,LOSS_GOOD,LOSS_BAD; default 0,1)",
    )
    group.add_argument(
        "--reorder",
        action="store_true",
        help="let jittered samples overtake each other (default: keep order, FIFO link)",
    )
    group.add_argument(
        "--net-keys", metavar="KEY_EXPR", default="pleura/**", help="keys the flags apply to"
    )
    group.add_argument(
        "--net-direction",
        choices=["in", "out", "both"],
        default="in",
        help="apply the flags to received (in), sent (out) or both",
    )
    group.add_argument(
        "--net-config", metavar="FILE.json5", type=Path, help="per-key rules (see deploy/)"
    )


def flags_given(args: argparse.Namespace) -> bool:
    return any(getattr(args, name, None) is not None for name in NETWORK_FLAGS) or bool(
        getattr(args, "reorder", False) or getattr(args, "jitter_dist", None)
    )


def rule_from_values(values: dict[str, Any], where: str) -> LatencyRule:
    """A rule from a mapping with unit strings (delay, jitter, loss, burst, reorder) and/or
    the schema's own fields (delay_ms, jitter_ms, loss_pct, ...)."""
    data = dict(values)
    aliases = {
        "delay": ("delay_ms", parse_duration_ms),
        "jitter": ("jitter_ms", parse_duration_ms),
        "loss": ("loss_pct", parse_percent),
    }
    for alias, (field, parse) in aliases.items():
        if alias in data:
            if field in data:
                raise ValueError(f"{where}: give {alias} or {field}, not both")
            data[field] = parse(data.pop(alias), f"{where}: {alias}")
    if "jitter_dist" in data:
        data["jitter_distribution"] = data.pop("jitter_dist")
    if "reorder" in data:
        data["preserve_order"] = not bool(data.pop("reorder"))
    if data.get("burst") is not None:
        data["burst"] = parse_burst(data["burst"], f"{where}: burst")
    try:
        rule = LatencyRule(**data)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()
        )
        raise ValueError(f"{where}: {problems}") from None
    check_key_expr(rule.key_expr, f"{where}: key_expr")
    return rule


def rules_from_file(path: Path) -> list[LatencyRule]:
    """Rules from a JSON5 file: a list of rules, or {rules: [...]}."""
    path = Path(path)
    try:
        data = json5.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"--net-config: {path} does not exist") from None
    except ValueError as exc:
        raise ValueError(f"--net-config: {path} is not valid JSON5: {exc}") from None
    if isinstance(data, dict):
        unknown = set(data) - {"rules"}
        if unknown:
            raise ValueError(f"--net-config: {path}: unknown top-level keys {sorted(unknown)}")
        data = data.get("rules", [])
    if not isinstance(data, list):
        raise ValueError(f"--net-config: {path}: expected a list of rules or {{rules: [...]}}")
    rules = []
    for i, item in enumerate(data):
        if not isinstance(item, dict):
            raise ValueError(f"--net-config: {path}: rule {i + 1} is not an object")
        rules.append(rule_from_values(item, f"--net-config: {path}: rule {i + 1}"))
    return rules


def rules_from_args(args: argparse.Namespace) -> list[LatencyRule]:
    """The rules the flags and the rules file describe (empty: no injected effects)."""
    rules = []
    if getattr(args, "net_config", None) is not None:
        rules.extend(rules_from_file(args.net_config))
    if not flags_given(args):
        return rules
    fields: dict[str, Any] = {"key_expr": check_key_expr(args.net_keys, "--net-keys")}
    if args.delay is not None:
        fields["delay_ms"] = parse_duration_ms(args.delay, "--delay")
    if args.jitter is not None:
        fields["jitter_ms"] = parse_duration_ms(args.jitter, "--jitter")
    if args.jitter_dist is not None:
        fields["jitter_distribution"] = args.jitter_dist
    if args.loss is not None:
        fields["loss_pct"] = parse_percent(args.loss, "--loss")
    if args.burst is not None:
        fields["burst"] = parse_burst(args.burst, "--burst")
    fields["preserve_order"] = not args.reorder
    directions = ["in", "out"] if args.net_direction == "both" else [args.net_direction]
    for direction in directions:
        try:
            rules.append(LatencyRule(direction=direction, **fields))
        except ValidationError as exc:
            raise ValueError(f"--net-keys/--net-direction: {exc}") from None
    return rules
