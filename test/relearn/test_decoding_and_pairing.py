"""The fast paths of relearning give exactly what the slow, obvious ones give.

Raw CDR decoders against rosbags' deserialiser; vectorised decoding of message groups against
decoding one by one; vectorised pairing against the live learner's ExperienceBuilder.
"""
from __future__ import annotations

import numpy as np
import pytest

from ginko_lab import experiences as rl
from ginko_lab.relearn import relearn_from_messages
from ginko_learner.experience import ExperienceBuilder
from ginko_ros.cdr import CdrError, decode_configuration
from ginko_ros.cdr import decode_executed as decode_executed_action
from ginko_ros.cdr import decode_learner_status, decode_string
from ginko_ros.layouts import LAYOUTS, raw_layout_matches, schema_fields
from helpers import streams

CONFIGURATION = 'ginko_msgs/msg/Configuration'
EXECUTED_ACTION = 'ginko_msgs/msg/ExecutedAction'


def _header(store, sec: int, frame: str):
    t = store.types
    return t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=7),
                                    frame_id=frame)


def _configuration(store, rng, little_endian=True):
    names = [''.join(rng.choice(list('abcxyzé'), size=int(rng.integers(1, 9))))
             for _ in range(int(rng.integers(0, 4)))]
    values = rng.normal(size=int(rng.integers(0, 4))) * 10.0 ** rng.integers(-3, 6)
    frame = 'w' * int(rng.integers(0, 12))
    msg = store.types[CONFIGURATION](
        header=_header(store, int(rng.integers(0, 2**31)), frame),
        step=int(rng.integers(0, 2**62)), names=names, values=values,
        episode=int(rng.integers(0, 2**32)))
    return msg, bytes(store.serialize_cdr(msg, CONFIGURATION, little_endian=little_endian))


def _executed(store, rng, little_endian=True):
    def text(n):
        return ''.join(rng.choice(list('move_uplft'), size=n))
    msg = store.types[EXECUTED_ACTION](
        header=_header(store, int(rng.integers(0, 2**31)), text(int(rng.integers(0, 9)))),
        step=int(rng.integers(0, 2**62)), episode=int(rng.integers(0, 2**32)),
        action=text(int(rng.integers(0, 12))), command_id=int(rng.integers(0, 2**62)),
        source=text(int(rng.integers(0, 10))), success=bool(rng.integers(0, 2)),
        message=text(int(rng.integers(0, 30))))
    return msg, bytes(store.serialize_cdr(msg, EXECUTED_ACTION, little_endian=little_endian))


@pytest.mark.parametrize('little_endian', [True, False])
def test_configuration_decoder_agrees_with_rosbags_on_random_messages(typestore, little_endian):
    rng = np.random.default_rng(11)
    for _ in range(300):
        msg, data = _configuration(typestore, rng, little_endian)
        got = decode_configuration(data)
        assert (got.step, got.names, got.episode) == (msg.step, tuple(msg.names), msg.episode)
        assert got.values == tuple(msg.values.tolist())


@pytest.mark.parametrize('little_endian', [True, False])
def test_executed_action_decoder_agrees_with_rosbags_on_random_messages(typestore,
                                                                        little_endian):
    rng = np.random.default_rng(12)
    for _ in range(300):
        msg, data = _executed(typestore, rng, little_endian)
        got = decode_executed_action(data)
        assert (got.step, got.episode, got.action, got.success) == (
            msg.step, msg.episode, msg.action, msg.success)


def test_string_and_learner_status_decoders_agree_with_rosbags(typestore):
    data = bytes(typestore.serialize_cdr(typestore.types['std_msgs/msg/String'](data='{"a": 1}'),
                                         'std_msgs/msg/String'))
    assert decode_string(data).data == '{"a": 1}'
    status = typestore.types['ginko_msgs/msg/LearnerStatus'](
        header=_header(typestore, 5, 'abc'), experiences=123456789012, last_step=7,
        last_episode=3, misclassifications=42, repartitions=17, regions=9, model_version=99,
        refused=6, duplicates=2, steps_unseen=31)
    got = decode_learner_status(bytes(typestore.serialize_cdr(
        status, 'ginko_msgs/msg/LearnerStatus')))
    assert (got.experiences, got.misclassifications, got.repartitions, got.regions,
            got.refused, got.duplicates, got.steps_unseen) == (123456789012, 42, 17, 9, 6, 2, 31)


@pytest.mark.parametrize('data', [b'', b'\x00', b'\x01\x00\x00\x00', b'\x00\x07\x00\x00abcd',
                                  b'\x00\x01\x00\x00' + b'\xff' * 40])
def test_decoders_raise_cdr_errors_on_garbage(data):
    for decode in (decode_configuration, decode_executed_action, decode_string,
                   decode_learner_status):
        with pytest.raises(CdrError):
            decode(data)


def test_vectorised_group_decoding_equals_decoding_one_by_one(typestore):
    rng = np.random.default_rng(13)
    configs = [_configuration(typestore, rng)[1] for _ in range(200)]
    # Many messages of a few shared layouts (the real case) among random ones.
    names = ('x', 'y')
    for k in range(600):
        msg = typestore.types[CONFIGURATION](
            header=_header(typestore, k, 'world'), step=k, names=list(names),
            values=rng.normal(size=2 if k % 7 else 3), episode=k // 100)
        configs.append(bytes(typestore.serialize_cdr(msg, CONFIGURATION)))
    configs = [configs[i] for i in rng.permutation(len(configs))]
    fast, _ = rl._decode_configurations(configs, names, None)
    slow, _ = rl._decode_configurations(configs, names, lambda t, d: decode_configuration(d))
    for field in ('episode', 'step', 'named'):
        assert np.array_equal(getattr(fast, field), getattr(slow, field)), field
    assert np.array_equal(fast.values, slow.values, equal_nan=True)
    assert fast.named.sum() == 600  # the sensors' names; three values make a NaN row
    assert np.isfinite(fast.values).all(axis=1).sum() == 600 - sum(
        1 for k in range(600) if k % 7 == 0)

    actions = [_executed(typestore, rng)[1] for _ in range(300)]
    for k in range(900):
        msg = typestore.types[EXECUTED_ACTION](
            header=_header(typestore, k, 'world'), step=k, episode=k // 50,
            action=('move_up', 'move_left', 'move_right', 'move_down')[k % 4],
            command_id=k, source='explorer', success=k % 13 != 0,
            message='' if k % 13 else 'rejected')
        actions.append(bytes(typestore.serialize_cdr(msg, EXECUTED_ACTION)))
    actions = [actions[i] for i in rng.permutation(len(actions))]
    fast_a, _ = rl._decode_actions(actions, None)
    slow_a, _ = rl._decode_actions(actions, lambda t, d: decode_executed_action(d))
    for field in ('episode', 'step', 'success'):
        assert np.array_equal(getattr(fast_a, field), getattr(slow_a, field)), field
    assert [fast_a.names[c] for c in fast_a.action] == [slow_a.names[c] for c in slow_a.action]


def test_the_installed_message_definitions_fit_the_raw_decoders():
    from ginko_bag.schemas import message_definition

    for name in LAYOUTS:
        assert raw_layout_matches(name, message_definition(name).text), name
    changed = message_definition(CONFIGURATION).text.replace('uint32 episode', 'uint64 episode')
    assert not raw_layout_matches(CONFIGURATION, changed)
    assert schema_fields('int32 A=1\nint32 B = 2\nstring s "x=y"\n') == (('string', 's'),)


# -- pairing ---------------------------------------------------------------------------------


def _messy_events(rng, n: int, *, within: bool) -> list[tuple[str, tuple[int, int]]]:
    """(kind, (episode, step)) events: steps of a few episodes with resets and lost messages.

    The two topics are interleaved with random lags, as two subscriptions receive them; with
    ``within`` messages of one topic are reordered too (no recorder does that).
    """
    events = []
    episode = 0
    step = 0
    events.append(('config', (episode, step)))
    for _ in range(n):
        if rng.random() < 0.05:
            episode += 1
            events.append(('config', (episode, step)))
            continue
        step += 1
        if rng.random() > 0.03:
            events.append(('config', (episode, step)))
        if rng.random() > 0.03:
            events.append(('action', (episode, step)))
    keys = np.arange(len(events)) + rng.integers(0, 6, size=len(events))
    if not within:
        for kind in ('config', 'action'):
            rows = np.array([i for i, (k, _) in enumerate(events) if k == kind])
            keys[rows] = np.maximum.accumulate(keys[rows])
    return [events[i] for i in np.argsort(keys, kind='stable')]


def _builder_pairs(events, window):
    builder = ExperienceBuilder(window=window)
    out = []
    for i, (kind, (episode, step)) in enumerate(events):
        made = builder.add_configuration(episode, step, (float(i),)) if kind == 'config' else \
            builder.add_action(episode, step, str(i))
        out += [(int(e.before[0]), int(e.after[0]), int(e.action)) for e in made]
    return out, builder.dropped


def _columns(events):
    configs = [(i, key) for i, (kind, key) in enumerate(events) if kind == 'config']
    actions = [(i, key) for i, (kind, key) in enumerate(events) if kind == 'action']

    def arrays(items):
        return (np.array([k[0] for _, k in items], dtype=np.int64),
                np.array([k[1] for _, k in items], dtype=np.int64),
                np.array([i for i, _ in items], dtype=np.int64))
    return configs, actions, arrays(configs) + arrays(actions)


@pytest.mark.parametrize('seed', range(8))
@pytest.mark.parametrize('window', [4096, 8])
@pytest.mark.parametrize('mess', ['across topics', 'within topics', 'duplicated keys'])
def test_vectorised_pairing_equals_the_experience_builder_or_declines(seed, window, mess):
    rng = np.random.default_rng(seed)
    events = _messy_events(rng, 400, within=mess == 'within topics')
    if mess == 'duplicated keys':  # a restarted simulator counts from 0 again
        events = events + events[: len(events) // 3]
    configs, actions, keys = _columns(events)
    expected, dropped = _builder_pairs(events, window)
    fast = rl._pair_vectorised(*keys, window)
    slow = rl._pair_with_builder(*keys, window)
    as_positions = [(configs[b][0], configs[a][0], actions[c][0]) for b, a, c in zip(*slow[:3])]
    assert as_positions == expected and slow[3] == dropped
    if fast is not None:
        assert [tuple(map(int, t)) for t in zip(*fast)] == [tuple(map(int, t))
                                                            for t in zip(*slow[:3])]
    if mess == 'across topics' and window == 4096:
        assert fast is not None  # what recorders write takes the vectorised path
    if mess == 'duplicated keys' or dropped:
        assert fast is None


def test_a_full_builder_window_is_reproduced_through_the_builder():
    """Thousands of one-step episodes leave stale configurations: the window overflows."""
    events = streams.wander_events(1500, 9, reset_every=1)
    for window in (16, 4096):
        recording = streams.record(events, window=window)
        result = relearn_from_messages(recording.stream, window=window)
        assert result.memory.to_dict() == recording.memory.to_dict()
        assert (result.dropped > 0) == (window == 16)
        assert result.vectorised == (window == 4096)


def _formed_by_the_builder(messages, names):
    """What replay counted message by message before: the learner's ExperienceBuilder."""
    builder = ExperienceBuilder()
    formed, out = 0, []
    for m in messages:
        if m.topic == '/ginko/configuration':
            c = decode_configuration(m.data)
            if names is None or c.names == tuple(names):
                formed += len(builder.add_configuration(c.episode, c.step, c.values))
        elif m.topic == '/ginko/executed_action':
            a = decode_executed_action(m.data)
            if a.success:
                formed += len(builder.add_action(a.episode, a.step, a.action))
        out.append(formed)
    return out


@pytest.mark.parametrize('names', [None, ('x', 'y'), ('x', 'z')])
@pytest.mark.parametrize('duplicated', [False, True])
def test_experiences_formed_after_each_message_are_the_builders(typestore, recording,
                                                                 names, duplicated):
    """The count replay paces by comes from the one bag-to-experience path."""
    from ginko_bag.reader import BagMessage

    stream = streams.raw_stream(typestore, recording.stream)
    if duplicated:  # a restarted simulator counts from 0 again: the builder itself pairs
        stream = stream + stream[:len(stream) // 3]
    messages = [BagMessage(t, '', d, lt, lt, 0) for t, d, lt in stream]
    counts = rl.formed_counts(messages, names)
    assert counts == _formed_by_the_builder(messages, names)
    assert counts[-1] > 0 or names == ('x', 'z')
