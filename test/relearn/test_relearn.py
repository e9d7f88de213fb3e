"""relearn_from_messages rebuilds exactly the memory the live learner had, and other strategies."""
from __future__ import annotations

import json

import numpy as np
import pytest

from ginko_lab.bag_columns import TopicColumn
from ginko_lab.relearn import relearn_from_columns, relearn_from_messages
from ginko_lab.topics import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC,
                              RELEARNS_TOPIC)
from ginko_learner.errors import InvalidDataError, InvalidParameterError
from ginko_learner.replay import apply_relearn, memory_from_parameters
from helpers import streams

NAMES = ('x', 'y')


def test_relearned_memory_equals_a_memory_fed_the_same_experiences_directly():
    recording = streams.record(streams.wander_events(2500, 1))
    result = relearn_from_messages(recording.stream)
    direct = streams.direct_memory(recording.experiences)
    assert result.experiences == 2500 == len(recording.experiences)
    assert result.memory.to_dict() == direct.to_dict()
    assert result.parameters_source == 'bag' and result.vectorised
    assert (result.dropped, result.rejected, result.relearns_applied) == (0, 0, 0)


def test_raw_cdr_stream_relearns_exactly_like_the_deserialised_stream(typestore, recording):
    from_objects = relearn_from_messages(recording.stream)
    from_bytes = relearn_from_messages(streams.raw_stream(typestore, recording.stream))
    assert from_bytes.memory.to_dict() == from_objects.memory.to_dict() == \
        recording.memory.to_dict()
    assert from_bytes.vectorised


def test_recorded_relearn_requests_are_applied_after_their_experience_count(recording):
    result = relearn_from_messages(recording.stream)
    assert result.relearns_applied == 2 and result.relearns_skipped == 0
    assert result.memory.to_dict() == recording.memory.to_dict()
    # The place matters: the same requests applied 200 experiences later give another memory.
    requests = [json.loads(m.data) for t, m, _ in recording.stream if t == RELEARNS_TOPIC]
    memory = memory_from_parameters(streams.learner_parameters())
    counts = {r['experiences'] + 200: r['relearn'] for r in requests}
    for i, (before, action, after) in enumerate(recording.experiences):
        if i in counts:
            apply_relearn(memory, counts[i])
        memory.observe(before, action, after)
    assert memory.to_dict() != result.memory.to_dict()


def test_a_relearn_record_received_late_is_still_applied_at_its_experience_count(recording):
    stream = list(recording.stream)
    late = [item for item in stream if item[0] == RELEARNS_TOPIC]
    rest = [item for item in stream if item[0] != RELEARNS_TOPIC]
    end = rest[-1][2]
    stream = rest + [(topic, message, end + 10 + i) for i, (topic, message, _) in enumerate(late)]
    assert relearn_from_messages(stream).memory.to_dict() == recording.memory.to_dict()


def test_overrides_learn_the_same_stream_with_another_strategy():
    recording = streams.record(streams.wander_events(2000, 3))
    overrides = {'repartitioning': 'complete', 'consistency': 'passive', 'boundary': 'liberal',
                 'passive_interval': 50}
    result = relearn_from_messages(recording.stream, overrides=overrides)
    assert (result.memory.repartitioning, result.memory.consistency, result.memory.boundary,
            result.memory.passive_interval) == ('complete', 'passive', 'liberal', 50)
    assert result.overrides == overrides
    assert result.memory.to_dict() == streams.direct_memory(
        recording.experiences, streams.learner_parameters(**overrides)).to_dict()
    assert result.memory.to_dict() != recording.memory.to_dict()


def test_overrides_keep_the_users_strategy_through_recorded_relearn_requests(recording):
    result = relearn_from_messages(recording.stream, overrides={'boundary': 'conservative'})
    assert result.relearns_applied == 2
    assert result.memory.boundary == 'conservative'  # a recorded request switched to liberal
    assert result.memory.repartitioning == 'incremental'  # the requests' own switches stay


def test_bad_overrides_are_refused_with_the_allowed_values():
    recording = streams.record(streams.wander_events(50, 1))
    with pytest.raises(InvalidParameterError, match='overridable'):
        relearn_from_messages(recording.stream, overrides={'dead_band': 0.1})
    with pytest.raises(InvalidParameterError, match='passive_interval'):
        relearn_from_messages(recording.stream, overrides={'passive_interval': 0})
    with pytest.raises(InvalidParameterError, match='repartitioning'):
        relearn_from_messages(recording.stream, overrides={'repartitioning': 'sometimes'})


def test_the_callers_parameters_are_used_when_the_stream_records_none():
    recording = streams.record(streams.wander_events(800, 2))
    stream = [item for item in recording.stream if item[0] != PARAMETERS_TOPIC]
    with pytest.raises(InvalidParameterError, match='records no learner parameters'):
        relearn_from_messages(stream)
    result = relearn_from_messages(stream, params=streams.learner_parameters())
    assert result.parameters_source == 'given'
    assert result.memory.to_dict() == recording.memory.to_dict()


def test_recorded_parameters_win_over_the_callers():
    recording = streams.record(streams.wander_events(300, 2))
    result = relearn_from_messages(recording.stream,
                                   params=streams.learner_parameters(boundary='liberal'))
    assert result.parameters_source == 'bag' and result.memory.boundary == 'conservative'


def test_unusable_recorded_parameters_give_a_clear_error():
    stream = [(PARAMETERS_TOPIC, streams.String('{"repartitioning": "incremental"}'), 1)]
    with pytest.raises(InvalidParameterError, match='initial_model'):
        relearn_from_messages(stream)
    with pytest.raises(InvalidParameterError, match='not JSON'):
        relearn_from_messages([(PARAMETERS_TOPIC, streams.String('{nope'), 1)])


def test_a_malformed_relearn_record_is_an_error_not_a_silent_skip():
    recording = streams.record(streams.wander_events(100, 2))
    stream = recording.stream + [
        (RELEARNS_TOPIC, streams.String('{"experiences": -1}'), 2 * 10**18)]
    with pytest.raises(InvalidDataError, match='relearn record'):
        relearn_from_messages(stream)


def test_what_the_live_learner_skips_is_skipped_and_counted():
    events = streams.wander_events(600, 4, fail_every=50)
    odd = [('config', streams.Configuration(601, ('a', 'b', 'c'), (1.0, 2.0, 3.0), 0)),
           ('config', streams.Configuration(601, NAMES, (float('nan'), 1.0), 0)),
           ('action', streams.ExecutedAction(601, 0, 'move_up')),
           ('config', streams.Configuration(602, NAMES, (1.0, 1.0), 0)),
           ('action', streams.ExecutedAction(602, 0, 'teleport')),
           ('config', streams.Configuration(603, NAMES, (1.0, 1.0, 5.0), 0)),
           ('action', streams.ExecutedAction(603, 0, 'move_up'))]
    recording = streams.record(events + odd)
    result = relearn_from_messages(recording.stream)
    assert result.memory.to_dict() == recording.memory.to_dict()
    assert result.ignored_configurations == 1
    assert result.failed_actions == sum(1 for k, e in events if k == 'action' and not e.success)
    assert result.failed_actions > 0
    assert result.rejected == 3  # NaN before/after (601, 602), unknown action, wrong size
    assert result.experiences == len(recording.experiences)


def test_the_stream_is_learned_in_log_time_order_whatever_order_it_comes_in(recording):
    rng = np.random.default_rng(5)
    shuffled = [recording.stream[i] for i in rng.permutation(len(recording.stream))]
    assert relearn_from_messages(shuffled).memory.to_dict() == recording.memory.to_dict()


def test_messages_may_be_bag_messages_with_topic_data_and_log_time(typestore, recording):
    from ginko_bag.reader import BagMessage

    messages = [BagMessage(t, '', d, lt, lt, 0) for t, d, lt in
                streams.raw_stream(typestore, recording.stream)]
    assert relearn_from_messages(iter(messages)).memory.to_dict() == recording.memory.to_dict()


def test_columns_and_messages_give_the_same_result(recording):
    by_topic = {}
    for place, (topic, message, log_time) in enumerate(recording.stream):
        by_topic.setdefault(topic, ([], [], []))
        for column, value in zip(by_topic[topic], (message, log_time, place)):
            column.append(value)
    columns = {t: TopicColumn(m, np.array(lt), np.array(p)) for t, (m, lt, p) in by_topic.items()}
    assert relearn_from_columns(columns).memory.to_dict() == recording.memory.to_dict()
    with pytest.raises(InvalidDataError, match='as many'):
        TopicColumn([1, 2], np.zeros(1), np.zeros(2))


def test_progress_reports_every_batch_up_to_the_total():
    recording = streams.record(streams.wander_events(9000, 6))
    calls = []
    result = relearn_from_messages(recording.stream, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (result.experiences, result.experiences)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls) and len(calls) >= 3


def test_relearn_requests_past_the_end_of_a_cut_stream_are_skipped(recording):
    stream = [item for item in recording.stream
              if item[0] != CONFIGURATION_TOPIC or item[1].step < 1500 or item[1].episode > 9]
    result = relearn_from_messages(stream)
    assert result.relearns_applied == 1 and result.relearns_skipped == 1


def test_online_status_is_the_last_recorded_learner_status(typestore):
    from ginko_lab.topics import STATUS_TOPIC

    recording = streams.record(streams.wander_events(100, 1))
    status = typestore.types['ginko_msgs/msg/LearnerStatus']
    header = typestore.types['std_msgs/msg/Header'](
        stamp=typestore.types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='')
    raws = [bytes(typestore.serialize_cdr(status(
        header=header, experiences=n, last_step=n, last_episode=0, misclassifications=n // 10,
        repartitions=n // 20, regions=4 + n // 50, model_version=n, refused=0, duplicates=0,
        steps_unseen=0), 'ginko_msgs/msg/LearnerStatus')) for n in (10, 99)]
    stream = recording.stream + [(STATUS_TOPIC, raws[1], 3 * 10**18),
                                 (STATUS_TOPIC, raws[0], 2 * 10**18)]
    online = relearn_from_messages(stream).online
    assert (online.experiences, online.misclassifications, online.repartitions,
            online.regions) == (99, 9, 4, 5)



def test_an_empty_stream_has_no_experiences_and_no_parameters():
    with pytest.raises(InvalidParameterError):
        relearn_from_messages([])
    result = relearn_from_messages([], params=streams.learner_parameters())
    assert result.experiences == 0 and result.memory.experiences == 0


def test_relearning_an_action_topic_alone_pairs_nothing():
    stream = [(PARAMETERS_TOPIC, streams.String(json.dumps(streams.learner_parameters())), 0),
              (EXECUTED_ACTION_TOPIC, streams.ExecutedAction(1, 0, 'move_up'), 1)]
    assert relearn_from_messages(stream).experiences == 0


def test_docstring_examples_of_relearn_hold():
    import doctest

    import ginko_ros.layouts  # the schema parsing relearning checks bags with

    result = doctest.testmod(ginko_ros.layouts)
    assert result.failed == 0 and result.attempted > 0
