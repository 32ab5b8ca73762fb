"""Run-time control of a site's injected network model through a queryable.

Server side (`answer_network_query`: every site answers it on
`pleura/{session}/net/{site}/control`, see settings_and_statistics): a get with no payload
returns the site's NetworkSettings; a get whose payload is an encoded NetworkSettings, a
JSON list of LatencyRule objects or a JSON object `{"rules": [...]}` replaces the rules (the
next sample sees them), republishes the settings on `.../net/{site}/settings` (so
recordings carry every change) and returns them. A delay sweep therefore needs no restart.

Client side (`get_network_settings`, `set_network_rules`): what `pleura net get|set`, tests
and benchmarks call.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable

import zenoh
from pydantic import TypeAdapter, ValidationError

from schemas import (
    LatencyRule,
    NetworkSettings,
    PayloadError,
    SessionKeys,
    decode,
    encode,
    encoding_for,
)
from services.site.network_injector import NetworkInjector

log = logging.getLogger("pleura.net")

_RULES = TypeAdapter(list[LatencyRule])


class NetworkControlError(RuntimeError):
    """A site refused the rules, or no site answered."""


def parse_rules(payload: bytes) -> list[LatencyRule]:
    """Rules from an encoded NetworkSettings or a JSON list of rules."""
    text = payload.lstrip()
    if text[:1] in (b"[", b"{"):
        data = json.loads(payload)
        if isinstance(data, dict):
            data = data.get("rules", [])
        return _RULES.validate_python(data)
    settings = decode(payload, NetworkSettings)
    return list(settings.rules)  # type: ignore[attr-defined]


def rules_payload(rules: list[LatencyRule]) -> bytes:
    return json.dumps({"rules": [r.model_dump(mode="json") for r in rules]}).encode()


def answer_network_query(
    query: zenoh.Query,
    reply_key: str,
    injector: NetworkInjector,
    *,
    check_rules: Callable[[list[LatencyRule]], None],
    settings: Callable[[], NetworkSettings],
    changed: Callable[[], None],
) -> None:
    """Answer one control query on `reply_key` for `injector`: set the rules it carries, if
    any, once `check_rules` let them pass (ValueError: refused), and call `changed` (which
    republishes the settings); reply with `settings()`."""
    payload = query.payload.to_bytes() if query.payload is not None else b""
    if payload:
        try:
            rules = parse_rules(payload)
            check_rules(rules)
            injector.set_rules(rules)
        except (PayloadError, ValidationError, ValueError) as exc:
            query.reply_err(f"bad network settings: {exc}")
            return
        log.info("network rules on %s set to %s", reply_key, rules)
        changed()
    query.reply(
        reply_key, encode(settings()), encoding=zenoh.Encoding(encoding_for(NetworkSettings))
    )


def _ask(
    session: zenoh.Session,
    session_name: str,
    site: str,
    payload: bytes | None,
    timeout_s: float,
) -> NetworkSettings:
    """Query the site's control queryable, retrying until it answers or time runs out
    (a fresh peer may need a moment before gossip connects it to the site)."""
    key = SessionKeys(session_name).net_control(site)
    deadline = time.monotonic() + timeout_s
    while True:
        remaining = max(0.05, min(1.0, deadline - time.monotonic()))
        kwargs = {"payload": payload} if payload is not None else {}
        for reply in session.get(key, timeout=remaining, **kwargs):
            if reply.ok is not None:
                try:
                    return decode(reply.ok.payload.to_bytes(), NetworkSettings)  # type: ignore[return-value]
                except PayloadError as exc:
                    raise NetworkControlError(f"{key}: unreadable reply: {exc}") from None
            error = reply.err.payload.to_string() if reply.err is not None else "error"
            raise NetworkControlError(f"{site} refused: {error}")
        if time.monotonic() >= deadline:
            raise NetworkControlError(
                f"no site {site!r} of session {session_name!r} answered on {key} within "
                f"{timeout_s:g} s (is it running? reachable through --connect?)"
            )
        time.sleep(0.1)


def get_network_settings(
    session: zenoh.Session, session_name: str, site: str, timeout_s: float = 3.0
) -> NetworkSettings:
    """The rules in force at `site`."""
    return _ask(session, session_name, site, None, timeout_s)


def set_network_rules(
    session: zenoh.Session,
    session_name: str,
    site: str,
    rules: list[LatencyRule],
    timeout_s: float = 3.0,
) -> NetworkSettings:
    """Replace the rules of `site`; returns the settings it now has (in force on return)."""
    return _ask(session, session_name, site, rules_payload(rules), timeout_s)
