"""Relearning a recorded run offline: a bag's message stream back into the learner's memory.

The live learner pairs /ginko/configuration and /ginko/executed_action messages into experiences,
learns those it can, and publishes every relearn request with the number of experiences it
followed (/ginko/learner/relearns) and its parameters and initial model (latched
/ginko/learner/parameters). A bag of the run holds all of them, in receive order (the
recorder's log time). :func:`relearn_from_messages` rebuilds from them the memory the learner
had: same regions, behaviours, data counts and counters; ``overrides`` learn the same stream
with another strategy. :func:`relearn_bag` does it for a bag on disk (``scripts/ginko relearn``).

Pure (no rclpy, no ginko_msgs), so it runs on a laptop with only Python. Messages may be raw CDR
bytes or objects with the messages' fields (rclpy or rosbags messages, test doubles). Speed
(issue 9 asks for 50,000 experiences/s, reading included) comes from choices that are each
exact: the bag is read as columns through its MCAP indexes (``ginko_lab.bag_columns``), the
experiences are decoded and paired on whole columns (``ginko_lab.experiences``), and learning
goes through :meth:`RegionMemory.observe_many` in batches between relearn points, which gives
exactly the result of ``observe`` per experience.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional

from ginko_lab.bag_columns import (Decoder, OpenBag, TopicColumn, columns_from_messages,
                                   decode_message, read_bag_columns)
from ginko_lab.experiences import WINDOW, stream_experiences
from ginko_lab.run_parameters import (RelearnRequest, check_overrides, parse_parameters,
                                  parse_relearn)
from ginko_lab.topics import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC,
                              RELEARNS_TOPIC, STATUS_TOPIC, TOPICS, TYPES)
from ginko_learner.errors import GinkoError, InvalidParameterError
from ginko_learner.memory import RegionMemory
from ginko_learner.parameters import LearnerParameters
from ginko_learner.plausibility import REASONS, StepLedger, refusal_codes
from ginko_learner.replay import apply_relearn, check_relearn, memory_from_parameters

__all__ = ['BATCH', 'OnlineStatus', 'RelearnRequest', 'RelearnResult', 'relearn_bag',
           'relearn_from_columns', 'relearn_from_messages']

BATCH = 4096
"""Experiences per ``observe_many`` call: large enough to be fast, small enough for progress."""

@dataclass(frozen=True)
class OnlineStatus:
    """A /ginko/learner/status: what the live learner had acknowledged when it was sent."""

    experiences: int
    misclassifications: int
    repartitions: int
    regions: int


@dataclass(frozen=True)
class RelearnResult:
    """What relearning a stream produced, and how much of the stream it used.

    Attributes:
        memory: The relearned memory.
        parameters: The learner parameters learned with (recorded or given, then overrides).
        parameters_source: ``'bag'`` (recorded) or ``'given'`` (the caller's).
        overrides: The strategy parameters replaced.
        experiences: Experiences learned.
        relearns_applied: Recorded relearn requests applied at their place in the stream.
        relearns_skipped: Requests recorded after more experiences than the stream holds
            (a truncated bag) or invalid for this memory.
        dropped: Unpaired configurations or actions the builder dropped (its window was full).
        rejected: Experiences refused (duplicates, earlier steps, implausible values, unknown
            action: ``ginko_learner.plausibility``), as the live learner refuses them.
        refusals: Of those, how many for each reason (only reasons that occurred).
        steps_unseen: Steps of the executor that never formed an experience in the stream
            (gaps in its step numbers: lost by the recorder, or never published).
        gaps: How many such gaps (runs of missing steps).
        ignored_configurations: Configurations whose sensor names differ from the model's.
        failed_actions: ExecutedAction messages with ``success=false`` (nothing moved).
        messages: Messages read of the relearning topics.
        online: The last recorded learner status, if the stream has one.
        seconds: Wall time of decoding, pairing and learning (reading included when the
            messages come from a lazy reader).
        vectorised: Whether pairing took the vectorised path and no raw message had to be
            decoded one by one.
    """

    memory: RegionMemory
    parameters: Mapping[str, Any]
    parameters_source: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    experiences: int = 0
    relearns_applied: int = 0
    relearns_skipped: int = 0
    dropped: int = 0
    rejected: int = 0
    refusals: Mapping[str, int] = field(default_factory=dict)
    steps_unseen: int = 0
    gaps: int = 0
    ignored_configurations: int = 0
    failed_actions: int = 0
    messages: int = 0
    online: Optional[OnlineStatus] = None
    seconds: float = 0.0
    vectorised: bool = True

    @property
    def experiences_per_s(self) -> float:
        """Learning rate over :attr:`seconds`."""
        return self.experiences / self.seconds if self.seconds > 0 else 0.0

    @property
    def strategy(self) -> str:
        """``repartitioning-consistency-boundary`` of the memory at the end."""
        m = self.memory
        return f'{m.repartitioning}-{m.consistency}-{m.boundary}'


def _online(message: Any) -> OnlineStatus:
    if isinstance(message, OnlineStatus):
        return message
    return OnlineStatus(int(message.experiences), int(message.misclassifications),
                        int(message.repartitions), int(message.regions))


def _pin(request: Mapping[str, str], overrides: Mapping[str, Any]) -> dict[str, str]:
    """A recorded request without the overridden strategies: the user's choice stays."""
    return {k: v for k, v in request.items() if k not in overrides}


def relearn_from_messages(
    messages: Iterable[Any],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    params: Optional[Mapping[str, Any]] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    decode: Optional[Decoder] = None,
    window: int = WINDOW,
) -> RelearnResult:
    """Learn a recorded message stream again, as the live learner learned it.

    Args:
        messages: ``(topic, message, log_time)`` of a bag (or objects with those attributes
            and ``data``), in any order; a message is raw CDR bytes or an object with the
            message's fields. Topics outside :data:`TOPICS` are skipped.
        overrides: Strategy parameters (:data:`OVERRIDES`) that replace the recorded ones for
            the whole stream; recorded relearn requests are still applied at their place, but
            without the strategies overridden here.
        params: Learner parameters (as /ginko/learner/parameters carries them, or a learner's
            ROS parameters with ``initial_model``) for a stream that records none.
        progress: Called with (experiences learned, experiences in all) after each batch.
        decode: Decoder of raw bytes, for bags whose schemas differ from the raw codec's
            layouts (``ginko_ros.layouts``); by default the raw codec (vectorised).
        window: The live learner's ExperienceBuilder window.

    Raises:
        InvalidParameterError: No parameters recorded or given, or bad parameters/overrides.
        InvalidDataError: A malformed relearn record.
        CdrError: Raw bytes that are no message of their topic's type.
    """
    start = time.perf_counter()
    return _relearn(columns_from_messages(messages), start, overrides=overrides, params=params,
                    progress=progress, decode=decode, window=window)


def relearn_from_columns(
    columns: Mapping[str, TopicColumn],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    params: Optional[Mapping[str, Any]] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    decode: Optional[Decoder] = None,
    window: int = WINDOW,
) -> RelearnResult:
    """:func:`relearn_from_messages` for a stream already split into topic columns."""
    return _relearn(columns, time.perf_counter(), overrides=overrides, params=params,
                    progress=progress, decode=decode, window=window)


def _relearn(columns: Mapping[str, TopicColumn], start: float, *,
             overrides: Optional[Mapping[str, Any]], params: Optional[Mapping[str, Any]],
             progress: Optional[Callable[[int, int], None]], decode: Optional[Decoder],
             window: int) -> RelearnResult:
    pinned = check_overrides(overrides or {})
    recorded_params = columns.get(PARAMETERS_TOPIC, TopicColumn.empty()).in_stream_order()
    if recorded_params:  # the first is the learner's start; later ones follow relearns
        recorded = parse_parameters(
            decode_message(PARAMETERS_TOPIC, recorded_params[0], decode).data)
        source = 'bag'
    elif params is not None:
        recorded = dict(params)
        source = 'given'
    else:
        raise InvalidParameterError(
            f'the stream records no learner parameters ({PARAMETERS_TOPIC}) and none were '
            'given: pass the learner\'s parameters (e.g. --params FILE)')
    used = {**recorded, **pinned}
    try:
        memory = memory_from_parameters(used)
    except (GinkoError, TypeError, ValueError, AttributeError) as err:
        raise InvalidParameterError(f'unusable learner parameters ({source}): {err}') from err
    relearns = [parse_relearn(decode_message(RELEARNS_TOPIC, m, decode).data)
                for m in columns.get(RELEARNS_TOPIC, TopicColumn.empty()).in_stream_order()]
    statuses = columns.get(STATUS_TOPIC, TopicColumn.empty()).in_stream_order()
    online = _online(decode_message(STATUS_TOPIC, statuses[-1], decode)) if statuses else None

    paired = stream_experiences(columns.get(CONFIGURATION_TOPIC, TopicColumn.empty()),
                                columns.get(EXECUTED_ACTION_TOPIC, TopicColumn.empty()),
                                memory.sensor_names, decode=decode, window=window)
    ledger = StepLedger(window=max(2, len(paired)))
    codes = refusal_codes(paired.before, paired.after, paired.episode, paired.step,
                          LearnerParameters.from_mapping(used).limits(), ledger)
    known = paired.valid(memory.actions)  # known action and finite values
    refusals = {reason: int((codes == i + 1).sum()) for i, reason in enumerate(REASONS)}
    refusals['unknown action'] = int(((codes == 0) & ~known).sum())
    valid = (codes == 0) & known
    before, after = paired.before[valid], paired.after[valid]
    action_names = [paired.action_names[c] for c in paired.codes[valid].tolist()]

    total = int(valid.sum())
    done = applied = skipped = 0

    def learn_until(stop: int) -> None:
        nonlocal done
        for a in range(done, stop, BATCH):
            b = min(a + BATCH, stop)
            memory.observe_many(before[a:b], action_names[a:b], after[a:b])
            done = b
            if progress is not None:
                progress(done, total)

    for relearn in sorted(relearns, key=lambda r: r.experiences):  # stable: recorded order
        if relearn.experiences > total:
            skipped += 1
            continue
        learn_until(relearn.experiences)
        request = _pin(relearn.request, pinned)
        try:
            check_relearn(request, memory)
        except GinkoError:
            skipped += 1  # the live learner refused it too
            continue
        apply_relearn(memory, request)
        applied += 1
    learn_until(total)
    messages = sum(len(c.messages) for t, c in columns.items() if t in TYPES)
    return RelearnResult(
        memory=memory, parameters=used, parameters_source=source, overrides=pinned,
        experiences=done, relearns_applied=applied, relearns_skipped=skipped,
        dropped=paired.dropped,
        rejected=int(valid.size - total),
        refusals={k: n for k, n in refusals.items() if n}, steps_unseen=ledger.unseen,
        gaps=ledger.gaps, ignored_configurations=paired.ignored_configurations,
        failed_actions=paired.failed_actions, messages=messages, online=online,
        seconds=time.perf_counter() - start, vectorised=paired.vectorised)


def relearn_bag(bag: Path, *, salvage: bool = False, overrides: Optional[Mapping[str, Any]] = None,
                params: Optional[Mapping[str, Any]] = None,
                progress: Optional[Callable[[int, int], None]] = None
                ) -> tuple[RelearnResult, OpenBag, bool]:
    """Relearn a bag; the result, the open bag and whether the bulk column read was used.

    Timed from opening the bag (reading included), not from the first column.

    Raises:
        BagError: a bag that cannot be read (missing, empty, not MCAP, truncated unless
            ``salvage``).
        LabError: a topic of another message type, an unreadable MCAP summary.
        GinkoError: no or unusable learner parameters, undecodable messages.
    """
    start, cpu = time.perf_counter(), time.process_time()
    opened, columns, bulk, decode = read_bag_columns(bag, TOPICS, salvage=salvage)
    result = relearn_from_columns(columns, overrides=overrides, params=params,
                                  progress=progress, decode=decode)
    opened.cpu_seconds = time.process_time() - cpu
    return dataclasses.replace(result, seconds=time.perf_counter() - start), opened, bulk
