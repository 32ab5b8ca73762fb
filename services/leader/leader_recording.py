"""The leader's command stream read back from an MCAP recording, for `ReplayDevice`.

Reads the `pleura/{session}/leader/cmd` channel (any session when none is named; a file
holding several is an error then), decodes each LeaderCommand through the schemas (what does
not validate is skipped, as the live edge would), and stamps each with the lockstep sim time
when every command has one, else with the sender's send time. A leader restart inside the
recording (a new sender epoch) continues the timeline one command period after the previous
epoch's last command, so the stream plays straight through.
"""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader

from schemas import LeaderCommand, PayloadError, decode
from services.leader.replay_device import RecordedCommand

SUFFIX = "/leader/cmd"
RESTART_GAP_NS = 1_000_000


def leader_topics(path: Path) -> list[str]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        return []
    return sorted({c.topic for c in summary.channels.values() if c.topic.endswith(SUFFIX)})


def read_leader_commands(path: Path | str, session: str | None = None) -> list[RecordedCommand]:
    path = Path(path)
    if session is not None:
        topics = [f"pleura/{session}{SUFFIX}"]
    else:
        topics = leader_topics(path)
        if len(topics) > 1:
            raise ValueError(f"{path} holds several leader streams, name a session: {topics}")
    messages: list[LeaderCommand] = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(
            topics=topics or None, log_time_order=True
        ):
            if not channel.topic.endswith(SUFFIX):
                continue
            try:
                messages.append(decode(message.data, LeaderCommand))  # type: ignore[arg-type]
            except PayloadError:
                continue
    if not messages:
        raise ValueError(f"{path} holds no leader commands for {topics or 'any session'}")
    use_sim = all(m.sim_time_ns is not None for m in messages)
    commands: list[RecordedCommand] = []
    offset, epoch, last = 0, messages[0].epoch, None
    for m in messages:
        t = int(m.sim_time_ns) if use_sim else int(m.send_time_ns)  # type: ignore[arg-type]
        if m.epoch != epoch and last is not None:
            offset = last + RESTART_GAP_NS - t
            epoch = m.epoch
        stamped = t + offset
        last = stamped
        commands.append(
            RecordedCommand(stamped, tuple(m.position), tuple(m.orientation), m.engaged, m.buttons)  # type: ignore[arg-type]
        )
    return commands
