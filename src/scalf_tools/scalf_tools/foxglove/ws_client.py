"""A small Foxglove WebSocket client (sync, `websockets`): for tests and for checking a
running bridge.

`python -m scalf_tools.foxglove.ws_client [ws://127.0.0.1:8765] [--topic /tf -n 5]` lists the
advertised channels and, with --topic, prints the messages received on it.

Protocol (foxglove-sdk 0.30.3 server, subprotocol `foxglove.sdk.v1`; it refuses the older
`foxglove.websocket.v1` with HTTP 400): JSON text frames `serverInfo`, `advertise`
({channels: [{id, topic, encoding, schemaName, schemaEncoding, schema}]}), `unadvertise`;
the client sends `subscribe` ({subscriptions: [{id, channelId}]}). Binary frames: opcode
0x01 message data (u32 LE subscription id, u64 LE log time [ns], payload), 0x02 time
(u64 LE [ns]).
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

from websockets.exceptions import WebSocketException
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02


@dataclass(frozen=True)
class ChannelInfo:
    """An advertised channel."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


class Received(NamedTuple):
    """One message of a subscribed channel."""

    schema_name: str
    schema_encoding: str
    payload: bytes
    log_time: int


class FoxgloveClient:
    """Connects, follows the advertised channels, subscribes and collects messages."""

    def __init__(self, url: str, timeout: float = 5.0) -> None:
        self.url = url
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout,
                          max_size=None, compression=None, proxy=None, legacy=True)
        self.server_info: dict[str, Any] | None = None
        self.server_time: int | None = None
        self._channels: dict[int, ChannelInfo] = {}
        self._subs: dict[str, int] = {}       # topic -> subscription id
        self._sub_topic: dict[int, str] = {}  # subscription id -> topic
        self._queues: dict[str, deque[Received]] = {}
        try:
            self._pump(timeout, lambda: self.server_info is not None)
        except TimeoutError:
            self.close()
            raise TimeoutError(f"{url}: no serverInfo within {timeout} s") from None

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self.ws.close()

    def channels(self, timeout: float = 0.0) -> dict[str, ChannelInfo]:
        """{topic: channel} advertised so far, after reading for up to `timeout` s."""
        try:
            self._pump(timeout, lambda: False)
        except TimeoutError:
            pass
        return {c.topic: c for c in self._channels.values()}

    def wait_channel(self, topic: str, timeout: float = 5.0) -> ChannelInfo:
        """The channel of `topic`, once advertised (TimeoutError after `timeout` s)."""
        try:
            self._pump(timeout, lambda: self._find(topic) is not None)
        except TimeoutError:
            raise TimeoutError(f"{self.url}: {topic} not advertised within {timeout} s "
                               f"(advertised: {sorted(self.channels())})") from None
        return self._find(topic)  # type: ignore[return-value]

    def subscribe(self, topic: str, timeout: float = 5.0) -> int:
        """Subscribe to `topic` (waits for its advertisement); return the subscription id."""
        if topic in self._subs:
            return self._subs[topic]
        channel = self.wait_channel(topic, timeout)
        sub_id = len(self._subs) + 1
        self._subs[topic] = sub_id
        self._sub_topic[sub_id] = topic
        self._queues[topic] = deque()
        self.ws.send(json.dumps({"op": "subscribe",
                                 "subscriptions": [{"id": sub_id, "channelId": channel.id}]}))
        return sub_id

    def receive(self, topic: str, n: int = 1, timeout: float = 5.0) -> list[Received]:
        """Up to `n` messages of `topic` (subscribing first if needed), waiting at most
        `timeout` s in all; fewer if the time ran out."""
        deadline = time.monotonic() + timeout
        self.subscribe(topic, timeout)
        queue = self._queues[topic]
        try:
            self._pump(max(0.0, deadline - time.monotonic()), lambda: len(queue) >= n)
        except TimeoutError:
            pass
        return [queue.popleft() for _ in range(min(n, len(queue)))]

    def _find(self, topic: str) -> ChannelInfo | None:
        return next((c for c in self._channels.values() if c.topic == topic), None)

    def _pump(self, timeout: float, done: Callable[[], bool]) -> None:
        """Handle frames until `done()` (TimeoutError when `timeout` s pass first)."""
        deadline = time.monotonic() + timeout
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                self._on_json(json.loads(frame))
            else:
                self._on_binary(frame)

    def _on_json(self, msg: dict[str, Any]) -> None:
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for c in msg.get("channels", []):
                self._channels[c["id"]] = ChannelInfo(
                    c["id"], c["topic"], c["encoding"], c.get("schemaName", ""),
                    c.get("schemaEncoding", ""), c.get("schema", ""))
        elif op == "unadvertise":
            for cid in msg.get("channelIds", []):
                self._channels.pop(cid, None)

    def _on_binary(self, frame: bytes) -> None:
        if frame[0] == OP_MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self._sub_topic.get(sub_id)
            channel = self._find(topic) if topic is not None else None
            if channel is not None:
                self._queues[topic].append(Received(channel.schema_name,
                                                    channel.schema_encoding,
                                                    bytes(frame[13:]), log_time))
        elif frame[0] == OP_TIME:
            self.server_time = struct.unpack_from("<Q", frame, 1)[0]


def main(argv: list[str] | None = None) -> int:
    """CLI: list the channels of a Foxglove server; with --topic, print its messages."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url", nargs="?", default="ws://127.0.0.1:8765")
    ap.add_argument("--topic", help="receive and print messages of this topic")
    ap.add_argument("-n", type=int, default=5, help="messages to receive (default 5)")
    ap.add_argument("--timeout", type=float, default=5.0, help="seconds to wait (default 5)")
    args = ap.parse_args(argv)
    try:
        with FoxgloveClient(args.url, args.timeout) as client:
            for topic, c in sorted(client.channels(min(args.timeout, 1.0)).items()):
                print(f"{topic}  [{c.schema_name}, {c.schema_encoding}/{c.encoding}]")
            if args.topic:
                got = client.receive(args.topic, args.n, args.timeout)
                for m in got:
                    print(f"{args.topic}  log_time {m.log_time * 1e-9:.6f} s  "
                          f"{len(m.payload)} bytes")
                if len(got) < args.n:
                    print(f"ws_client: {len(got)} of {args.n} messages of {args.topic} "
                          f"within {args.timeout} s", file=sys.stderr)
                    return 1
    except (OSError, TimeoutError, WebSocketException) as exc:
        print(f"ws_client: {args.url}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
