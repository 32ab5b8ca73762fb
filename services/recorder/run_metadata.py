"""What a recording must hold to reproduce its run: sessions, sites, settings, seeds,
injected-network rules and the anatomy model's id.

The state is fed from the recorded samples themselves (settings, network settings and model
keys), from the `latest` queries the recorder sends at start, and from liveliness. Each
change is returned as an MCAP metadata record to write at once, so a killed recording still
carries what it had seen; `inspect` merges records of the same name, later ones winning.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from typing import Any

from schemas import expected_schema, session_of
from schemas.codec import SCHEMA_FIELD, VERSION_FIELD
from services import __version__

RECORDING = "pleura.recording"
SITES = "pleura.sites"
SITE_SETTINGS = "pleura.site_settings"
NETWORK_SETTINGS = "pleura.network_settings"
SEEDS = "pleura.seeds"
ANATOMY = "pleura.anatomy"
SUMMARY = "pleura.summary"

_STAMP_FIELDS = ("epoch", "seq", "send_time_ns", SCHEMA_FIELD, VERSION_FIELD)
_METADATA_SCHEMAS = frozenset(
    ("pleura.SiteSettings", "pleura.NetworkSettings", "pleura.AnatomyModel")
)
"""The schemas whose messages feed the run's metadata."""


def _json(value: Any) -> str:
    def plain(v: Any) -> Any:
        if isinstance(v, (bytes, bytearray, memoryview)):
            return f"<{len(v)} bytes>"
        return str(v)

    return json.dumps(value, sort_keys=True, default=plain)


def _package_version(name: str) -> str:
    try:
        return importlib_metadata.version(name)
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def site_of(key: str) -> str | None:
    """`{session}/{site}` of a per-site key (settings, net, alive), else None."""
    parts = key.split("/")
    session = session_of(key)
    if session is None or len(parts) < 4:
        return None
    if parts[2] in ("settings", "alive", "net"):
        return f"{session}/{parts[3]}"
    return None


@dataclass
class RunMetadata:
    """The reproducibility record of one recording, updated as samples arrive."""

    keys: list[str]
    session: str | None = None
    argv: list[str] = field(default_factory=lambda: list(sys.argv))
    wall_start_ns: int = field(default_factory=time.time_ns)
    mono_start_ns: int = field(default_factory=time.monotonic_ns)
    sessions: set[str] = field(default_factory=set)
    sites: dict[str, dict[str, Any]] = field(default_factory=dict)
    site_settings: dict[str, str] = field(default_factory=dict)
    network_settings: dict[str, str] = field(default_factory=dict)
    seeds: dict[str, str] = field(default_factory=dict)
    anatomy: dict[str, str] = field(default_factory=dict)
    _keys_seen: set[str] = field(default_factory=set, repr=False)

    def __post_init__(self) -> None:
        if self.session:
            self.sessions.add(self.session)

    # -- records ------------------------------------------------------------------------
    def recording_record(self) -> dict[str, str]:
        return {
            "session": self.session or ",".join(sorted(self.sessions)) or "*",
            "sessions_seen": ",".join(sorted(self.sessions)),
            "keys": " ".join(self.keys),
            "software_version": __version__,
            "eclipse_zenoh_version": _package_version("eclipse-zenoh"),
            "mcap_version": _package_version("mcap"),
            "python": platform.python_version(),
            "host": platform.node(),
            "argv": _json(self.argv),
            "start_wall_ns": str(self.wall_start_ns),
            "start_monotonic_ns": str(self.mono_start_ns),
            "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(self.wall_start_ns / 1e9)),
            "log_time": "receive time at the recorder: wall-clock ns (UTC) of the recorder's"
            " monotonic clock, anchored at start_wall_ns/start_monotonic_ns",
            "publish_time": "send_time_ns from the payload: the sender's monotonic clock (ns),"
            " comparable only between messages of the same sender process",
            "message_encoding": "msgpack (raw bytes as received; the channel's zenoh_encoding"
            " metadata names the schema)",
        }

    def log_time(self, mono_ns: int) -> int:
        """Wall-clock log time of a monotonic receive time (immune to clock steps)."""
        return self.wall_start_ns + (mono_ns - self.mono_start_ns)

    # -- updates (each returns the metadata records to write now) ------------------------
    def on_sample(self, key: str, fields: dict[str, Any] | None) -> list[tuple[str, dict]]:
        """Account for a sample; `fields` is its unpacked msgpack map (None if not a map)."""
        out: list[tuple[str, dict]] = []
        if key not in self._keys_seen:  # a key's session is looked at once
            self._keys_seen.add(key)
            session = session_of(key)
            if session is not None and session not in self.sessions:
                self.sessions.add(session)
                out.append((RECORDING, {"sessions_seen": ",".join(sorted(self.sessions))}))
        if fields is None:
            return out
        name = fields.get(SCHEMA_FIELD)
        if name not in _METADATA_SCHEMAS:
            return out  # the common case (the 1 kHz streams): nothing more per sample
        schema = expected_schema(key)
        if schema is None or name != schema.SCHEMA:
            return out
        session, who = session_of(key), site_of(key)
        content = {k: v for k, v in fields.items() if k not in _STAMP_FIELDS}
        if name == "pleura.SiteSettings" and who is not None:
            out += self._set(self.site_settings, SITE_SETTINGS, who, _json(content))
            out += self._set(self.seeds, SEEDS, who, str(content.get("seed", "")))
        elif name == "pleura.NetworkSettings" and who is not None:
            out += self._set(self.network_settings, NETWORK_SETTINGS, who, _json(content))
            out += self._set(self.seeds, SEEDS, f"{who}/net", str(content.get("seed", "")))
        elif name == "pleura.AnatomyModel" and session is not None:
            summary = {
                "model_id": content.get("model_id"),
                "subject_id": content.get("subject_id"),
                "body_model": content.get("body_model"),
                "frame_id": content.get("frame_id"),
                "fit_metrics": content.get("fit_metrics", {}),
            }
            out += self._set(self.anatomy, ANATOMY, session, _json(summary))
        return out

    def on_liveliness(self, key: str, alive: bool) -> list[tuple[str, dict]]:
        who = site_of(key)
        if who is None:
            return []
        now = time.time_ns()
        entry = self.sites.setdefault(who, {"first_seen_ns": now})
        entry["alive"] = alive
        entry["last_change_ns"] = now
        out = self.on_sample(key, None)
        out.append((SITES, {who: _json(entry)}))
        return out

    def _set(
        self, table: dict[str, str], record: str, who: str, value: str
    ) -> list[tuple[str, dict]]:
        if table.get(who) == value:
            return []
        table[who] = value
        return [(record, {who: value})]

    def final_records(self, summary: dict[str, Any]) -> list[tuple[str, dict]]:
        """The consolidated records written when the recording is finished."""
        records: list[tuple[str, dict]] = [(RECORDING, self.recording_record())]
        records.append((SITES, {k: _json(v) for k, v in sorted(self.sites.items())}))
        for name, table in (
            (SITE_SETTINGS, self.site_settings),
            (NETWORK_SETTINGS, self.network_settings),
            (SEEDS, self.seeds),
            (ANATOMY, self.anatomy),
        ):
            if table:
                records.append((name, dict(sorted(table.items()))))
        records.append((SUMMARY, {k: str(v) for k, v in summary.items()}))
        return [(n, d) for n, d in records if d]
