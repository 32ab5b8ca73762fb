"""`pleura net get|set`: read or change a running site's injected network model.

Talks to the site's `pleura/{session}/net/{site}/control` queryable, so a delay sweep needs
no restart: `pleura net set --site follower --delay 100ms --jitter 5ms`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from schemas import LatencyRule, NetworkSettings
from services.site.network_options import add_network_arguments, flags_given, rules_from_args
from services.site.zenoh_config import DEFAULT_HUB, TransportOptions, open_session


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "net",
        help="get or set a running site's injected delay, jitter and loss",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    actions = parser.add_subparsers(dest="net_action", metavar="ACTION")
    actions.required = True
    get = actions.add_parser("get", help="print the rules in force at a site")
    _add_common(get)
    get.set_defaults(run=run_get)
    put = actions.add_parser("set", help="replace the rules of a site (in force on return)")
    _add_common(put)
    add_network_arguments(put)
    put.add_argument("--clear", action="store_true", help="remove every rule (no effects)")
    put.set_defaults(run=run_set)


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--session", default="default", help="session name")
    parser.add_argument("--site", required=True, help="site name, e.g. follower or leader")
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"where to join the session (default {DEFAULT_HUB})",
    )
    parser.add_argument("--mode", choices=["peer", "client"], default="peer")
    parser.add_argument("--zenoh-config", type=Path, default=None)
    parser.add_argument("--timeout", type=float, default=3.0, help="seconds to wait for the site")
    parser.add_argument("--json", action="store_true", help="print the settings as JSON")


def _transport(args: argparse.Namespace) -> TransportOptions:
    return TransportOptions(
        config_file=args.zenoh_config,
        mode=args.mode,
        connect=list(args.connect) or ([] if args.zenoh_config else [DEFAULT_HUB]),
        listen=["tcp/127.0.0.1:0"] if args.mode == "peer" and not args.zenoh_config else [],
    )


def format_settings(settings: NetworkSettings) -> str:
    """A readable table of a site's rules."""
    lines = [f"site {settings.site} (seed {settings.seed}): {len(settings.rules)} rule(s)"]
    for i, rule in enumerate(settings.rules):
        lines.append(f"  {i + 1}. {describe_rule(rule)}")
    if not settings.rules:
        lines.append("  (none: samples pass untouched)")
    return "\n".join(lines)


def describe_rule(rule: LatencyRule) -> str:
    parts = [f"{rule.direction:<3} {rule.key_expr}: delay {rule.delay_ms:g} ms"]
    if rule.jitter_ms:
        kind = "+-" if rule.jitter_distribution == "uniform" else "sigma "
        parts.append(f"jitter {rule.jitter_distribution} {kind}{rule.jitter_ms:g} ms")
        parts.append("in order" if rule.preserve_order else "reordering")
    if rule.loss_pct:
        parts.append(f"loss {rule.loss_pct:g} %")
    if rule.burst is not None:
        b = rule.burst
        parts.append(
            f"burst p_gb {b.p_good_bad:g} p_bg {b.p_bad_good:g} "
            f"loss good/bad {b.loss_good:g}/{b.loss_bad:g}"
        )
    return ", ".join(parts)


def _print(args: argparse.Namespace, settings: NetworkSettings) -> None:
    if args.json:
        print(
            json.dumps(
                {
                    "site": settings.site,
                    "seed": settings.seed,
                    "rules": [r.model_dump(mode="json") for r in settings.rules],
                }
            )
        )
    else:
        print(format_settings(settings))


def run_get(args: argparse.Namespace) -> int:
    from services.site.network_control import NetworkControlError, get_network_settings

    with open_session(_transport(args)) as session:
        try:
            settings = get_network_settings(session, args.session, args.site, args.timeout)
        except NetworkControlError as exc:
            print(f"pleura net get: error: {exc}", file=sys.stderr)
            return 1
    _print(args, settings)
    return 0


def run_set(args: argparse.Namespace) -> int:
    from services.site.network_control import NetworkControlError, set_network_rules

    rules = rules_from_args(args)  # ValueError naming the flag: reported by `pleura`
    if args.clear and (rules or flags_given(args)):
        raise ValueError("--clear: give either --clear or rules, not both")
    if not rules and not args.clear:
        raise ValueError(
            "give the new rules (--delay, --jitter, --loss, --burst, --net-config) or --clear"
        )
    with open_session(_transport(args)) as session:
        try:
            settings = set_network_rules(session, args.session, args.site, rules, args.timeout)
        except NetworkControlError as exc:
            print(f"pleura net set: error: {exc}", file=sys.stderr)
            return 1
    _print(args, settings)
    return 0
