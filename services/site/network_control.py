"""Run-time control of a site's injected network model through a queryable.

A get with no payload returns the site's NetworkSettings; a get whose payload is an encoded
NetworkSettings (or a JSON list of LatencyRule objects) replaces the rules, republishes the
settings and returns them, so a delay sweep needs no restart.
"""

from __future__ import annotations

import json
import logging
from typing import TYPE_CHECKING

import zenoh
from pydantic import TypeAdapter, ValidationError

from schemas import LatencyRule, NetworkSettings, PayloadError, decode, encode, encoding_for

if TYPE_CHECKING:
    from services.site.site import Site

log = logging.getLogger("pleura.net")

_RULES = TypeAdapter(list[LatencyRule])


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


def answer_network_query(site: Site, query: zenoh.Query) -> None:
    payload = query.payload.to_bytes() if query.payload is not None else b""
    if payload:
        try:
            rules = parse_rules(payload)
            site.injector.set_rules(rules)
        except (PayloadError, ValidationError, ValueError) as exc:
            query.reply_err(f"bad network settings: {exc}")
            return
        log.info("network rules of %s set to %s", site.name, rules)
        site.publish_network_settings()
    query.reply(
        query.key_expr,
        encode(site.network_settings()),
        encoding=zenoh.Encoding(encoding_for(NetworkSettings)),
    )
