"""A live view (issue #21 item 6): `up --foxglove PORT` serves the graph over the Foxglove
WebSocket protocol; a client subscribes to /ginko/configuration and decodes what it gets."""
from __future__ import annotations

import asyncio
import json
import socket
import struct

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
MESSAGE_DATA = 0x01  # the protocol's binary opcode of a message


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


async def _receive_configurations(port: int, count: int, timeout: float
                                  ) -> tuple[dict, list[dict], list[bytes]]:
    """(serverInfo, channels advertised, the first ``count`` payloads of
    /ginko/configuration) as a Foxglove client sees them."""
    import websockets
    channels: dict[str, dict] = {}
    payloads: list[bytes] = []
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS,
                                  max_size=None) as ws:
        info = json.loads(await asyncio.wait_for(ws.recv(), timeout))
        subscribed = False
        while len(payloads) < count:
            frame = await asyncio.wait_for(ws.recv(), timeout)
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get('op') == 'advertise':
                    channels.update({c['topic']: c for c in msg['channels']})
                if not subscribed and '/ginko/configuration' in channels:
                    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': 7, 'channelId': channels['/ginko/configuration']['id']}]}))
                    subscribed = True
                continue
            assert frame[0] == MESSAGE_DATA
            subscription, _log_time = struct.unpack_from('<IQ', frame, 1)
            assert subscription == 7
            payloads.append(bytes(frame[13:]))
        return info, list(channels.values()), payloads


def test_a_foxglove_client_receives_and_decodes_live_configurations(ginko_up):
    from ginko_bag.schemas import message_definition
    from ginko_ros.cdr import decode_configuration

    port = _free_port()
    up = ginko_up('--no-record', '--foxglove', str(port),
                  '--set', 'ginko_sim.idle_republish_period=0.2')
    assert any(f'ws://localhost:{port}' in line for line in up.lines), up.lines
    node = up.session()['nodes']['ginko_foxglove']
    assert node['parameters'] == {'port': port, 'host': '127.0.0.1'}  # localhost only
    info, channels, payloads = asyncio.run(_receive_configurations(port, 3, 30.0))
    assert info['op'] == 'serverInfo'
    config = next(c for c in channels if c['topic'] == '/ginko/configuration')
    assert config['encoding'] == 'cdr'
    assert config['schemaName'] == 'ginko_msgs/msg/Configuration'
    assert config['schemaEncoding'] == 'ros2msg'
    assert config['schema'] == message_definition('ginko_msgs/msg/Configuration').text
    for payload in payloads:
        msg = decode_configuration(payload)
        assert list(msg.names) == ['x', 'y']
        assert list(msg.values) == pytest.approx([1.0, 1.0], abs=0.2)
    topics = {c['topic'] for c in channels}
    assert {'/ginko/world_markers', '/ginko/model'} <= topics, topics
    assert up.stop() == 0
